"""Seeded terrain generators for planning and testing.

Every generator is a pure function of its arguments: the same ``seed`` gives the same
terrain on every machine (numpy's PCG64 ``default_rng``). Courses start with a flat
run-up of ``run_up`` metres before x = 0 ends, so a walker started at x = 0 has room.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Any

import numpy as np

from gaitcore.terrain.profiles import Blocks, Flat, Slope, SteppingStones, Terrain

#: Upper bound on the pieces one generated course may have.
MAX_PIECES = 10_000


def _range(name: str, value: Any, low: float, high: float) -> tuple[float, float]:
    try:
        lo, hi = (float(v) for v in value)
    except (TypeError, ValueError) as exc:
        raise ValueError(f"{name} must be a pair (min, max), got {value!r}") from exc
    if not (math.isfinite(lo) and math.isfinite(hi) and low <= lo <= hi <= high):
        raise ValueError(f"{name} must satisfy {low} ≤ min ≤ max ≤ {high}, got ({lo}, {hi})")
    return lo, hi


def _number(name: str, value: Any, low: float, high: float) -> float:
    try:
        out = float(value)
    except (TypeError, ValueError) as exc:
        raise ValueError(f"{name} must be a number, got {value!r}") from exc
    if not (math.isfinite(out) and low <= out <= high):
        raise ValueError(f"{name} must lie in [{low}, {high}], got {out}")
    return out


def _pieces(length: float, piece: tuple[float, float], rng: np.random.Generator) -> np.ndarray:
    """Lengths of consecutive pieces covering ``length``."""
    expected = math.ceil(length / max(piece[0], 1e-9)) + 1
    if expected > MAX_PIECES:
        raise ValueError(f"the course would need more than {MAX_PIECES} pieces: shorten it "
                         "or lengthen the pieces")
    sizes = rng.uniform(piece[0], piece[1], expected)
    keep = int(np.searchsorted(np.cumsum(sizes), length)) + 1
    return sizes[:keep]


def random_blocks(seed: int = 0, length: float = 10.0,
                  block_length: tuple[float, float] = (0.4, 1.0),
                  height_change: tuple[float, float] = (-0.05, 0.05),
                  run_up: float = 1.0, height_step: float | None = None,
                  max_height: float | None = None) -> Blocks:
    """Blocks of random length, each a random height change from the previous one.

    Args:
        seed: random seed (any integer ≥ 0).
        length: course length after x = 0 [m], (0, 1000].
        block_length: (min, max) block length [m], within [0.05, 100].
        height_change: (min, max) change of height from one block to the next [m],
            within [−1, 1].
        run_up: flat ground before x = 0 [m], [0, 100].
        height_step: if given [m], every height change is a whole multiple of it (drawn
            uniformly among the multiples in ``height_change``), so that a motion-primitive
            library with that height grid can step between any two neighbouring blocks.
        max_height: if given [m], block heights stay within ``±max_height`` of the run-up:
            a change that would leave the band is reflected back into it.
    """
    length = _number("length", length, 1e-3, 1000.0)
    piece = _range("block_length", block_length, 0.05, 100.0)
    dh = _range("height_change", height_change, -1.0, 1.0)
    run_up = _number("run_up", run_up, 0.0, 100.0)
    rng = np.random.default_rng(_seed(seed))
    sizes = _pieces(length, piece, rng)
    if height_step is None:
        changes = rng.uniform(dh[0], dh[1], sizes.size)
    else:
        quantum = _number("height_step", height_step, 1e-4, 1.0)
        steps = np.arange(math.ceil(dh[0] / quantum - 1e-9), math.floor(dh[1] / quantum + 1e-9) + 1)
        if steps.size == 0:
            raise ValueError(f"no multiple of height_step = {quantum} lies in height_change {dh}")
        changes = quantum * rng.choice(steps, sizes.size)
    heights = _walk(changes, None if max_height is None
                    else _number("max_height", max_height, 0.0, 100.0))
    edges = np.concatenate([[-run_up - 1.0, 0.0], np.cumsum(sizes)])
    return Blocks(edges, heights)


def stairs(step_length: float = 0.5, step_height: float = 0.03, steps: int = 10,
           up: bool = True, run_up: float = 1.0) -> Blocks:
    """A flight of equal stairs starting at x = 0, up or down, then level ground.

    Args:
        step_length: tread [m], [0.05, 10]. step_height: riser [m], [0, 1].
        steps: number of risers, 1 … 10 000. up: climb (True) or descend.
    """
    tread = _number("step_length", step_length, 0.05, 10.0)
    rise = _number("step_height", step_height, 0.0, 1.0)
    if isinstance(steps, bool) or not isinstance(steps, (int, np.integer)) or not (
            1 <= steps <= MAX_PIECES):
        raise ValueError(f"steps must be an integer in [1, {MAX_PIECES}], got {steps!r}")
    run_up = _number("run_up", run_up, 0.0, 100.0)
    sign = 1.0 if up else -1.0
    heights = sign * rise * np.arange(steps + 1)
    edges = np.concatenate([[-run_up - 1.0], tread * np.arange(steps + 1), [tread * steps + 10.0]])
    return Blocks(edges, np.append(heights, heights[-1]))


def random_stones(seed: int = 0, length: float = 10.0,
                  stone_length: tuple[float, float] = (0.2, 0.5),
                  gap: tuple[float, float] = (0.05, 0.25),
                  height_change: tuple[float, float] = (-0.03, 0.03),
                  run_up: float = 1.0, pit_depth: float = 1.0) -> SteppingStones:
    """Stepping stones of random length and height with random gaps between them.

    The first stone spans the run-up and ends at x = 0. Arguments as in
    :func:`random_blocks`; ``gap`` is the (min, max) gap length [m] within [0.01, 10].
    """
    length = _number("length", length, 1e-3, 1000.0)
    piece = _range("stone_length", stone_length, 0.05, 100.0)
    gaps = _range("gap", gap, 0.01, 10.0)
    dh = _range("height_change", height_change, -1.0, 1.0)
    run_up = _number("run_up", run_up, 0.0, 100.0)
    rng = np.random.default_rng(_seed(seed))
    mean = 0.5 * (piece[0] + piece[1] + gaps[0] + gaps[1])
    n = math.ceil(length / mean * 2) + 2
    if n > MAX_PIECES:
        raise ValueError(f"the course would need more than {MAX_PIECES} stones")
    stone, hole = rng.uniform(*piece, n), rng.uniform(*gaps, n)
    starts = np.cumsum(hole) + np.concatenate([[0.0], np.cumsum(stone)[:-1]])
    ends = starts + stone
    keep = int(np.searchsorted(starts, length)) + 1
    starts, ends = starts[:keep], ends[:keep]
    heights = np.concatenate([[0.0], np.cumsum(rng.uniform(*dh, keep))])
    return SteppingStones(np.concatenate([[-run_up - 0.5], starts]),
                          np.concatenate([[0.0], ends]), heights, pit_depth=pit_depth)


def _walk(changes: np.ndarray, band: float | None) -> np.ndarray:
    """Heights from 0 by ``changes``, each reflected back into ``[−band, band]``."""
    if band is None:
        return np.concatenate([[0.0], np.cumsum(changes)])
    heights = [0.0]
    for dh in changes:
        h = heights[-1] + dh
        if abs(h) > band + 1e-12:
            h = heights[-1] - dh
        heights.append(min(band, max(-band, h)))
    return np.array(heights)


def _seed(seed: Any) -> int:
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0:
        raise ValueError(f"seed must be an integer ≥ 0, got {seed!r}")
    return int(seed)


GENERATORS: dict[str, Callable[..., Terrain]] = {
    "flat": Flat,
    "slope": Slope,
    "random_blocks": random_blocks,
    "stairs": stairs,
    "random_stones": random_stones,
}


def generate_terrain(kind: str, **params: Any) -> Terrain:
    """Call the generator named ``kind`` (a key of :data:`GENERATORS`) with ``params``."""
    if kind not in GENERATORS:
        raise ValueError(f"terrain generator must be one of {sorted(GENERATORS)}, got {kind!r}")
    try:
        return GENERATORS[kind](**params)
    except TypeError as exc:
        raise ValueError(f"bad parameters for terrain generator {kind!r}: {exc}") from exc
