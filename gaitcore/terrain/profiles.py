"""Terrain: a height profile ``y = h(x)`` in the world frame (x forward, y up).

Every terrain answers three questions, vectorised over ``x``: how high is the surface
(:meth:`Terrain.height`), which way does it face (:meth:`Terrain.normal`) and may a foot
land there (:meth:`Terrain.landable`). A constant slope's positive angle descends in the
walking direction, as in Drake (docs/theory.md §5.1). Step edges are vertical risers: the height
is right-continuous, so a foot exactly on an edge stands on the block that starts there.
"""

from __future__ import annotations

import abc
import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import numpy.typing as npt

from gaitcore.validation import finite as _finite


def _finite_array(name: str, values: Any, ndim: int = 1) -> np.ndarray:
    try:
        arr = np.array(values, dtype=float)  # a copy: frozen below
    except (TypeError, ValueError) as exc:
        raise ValueError(f"{name} must be an array of numbers, got {values!r}") from exc
    if arr.ndim != ndim:
        raise ValueError(f"{name} must be a {ndim}-D array, got shape {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"{name} must contain only finite numbers")
    return arr


def _increasing(name: str, x: np.ndarray) -> None:
    if x.size and np.any(np.diff(x) <= 0.0):
        i = int(np.argmax(np.diff(x) <= 0.0))
        raise ValueError(f"{name} must be strictly increasing, but {name}[{i + 1}] = "
                         f"{x[i + 1]} follows {x[i]}")


class Terrain(abc.ABC):
    """Base class: subclasses define :meth:`height`, :meth:`slope` and :meth:`to_dict`."""

    kind: str = "terrain"

    @abc.abstractmethod
    def height(self, x: npt.ArrayLike) -> np.ndarray:
        """Surface height ``h(x)`` [m]."""

    @abc.abstractmethod
    def slope(self, x: npt.ArrayLike) -> np.ndarray:
        """``dh/dx`` (zero on the flat tops of blocks and stones)."""

    def landable(self, x: npt.ArrayLike) -> np.ndarray:
        """True where a foot may land (everywhere but the gaps between stepping stones)."""
        return np.ones(np.shape(x), dtype=bool)

    def contact_height(self, x: npt.ArrayLike) -> np.ndarray:
        """Height at which a descending foot over ``x`` is taken to touch down.

        The surface itself, except over a gap between stepping stones, where it is the
        rim of the lower neighbouring stone: a foot that comes down there has stepped
        into the gap (a forbidden foothold), which is the outcome worth reporting.
        """
        return self.height(x)

    def normal(self, x: npt.ArrayLike) -> np.ndarray:
        """Unit upward surface normal ``(..., 2)``."""
        s = np.asarray(self.slope(x), dtype=float)
        n = np.stack([-s, np.ones_like(s)], axis=-1)
        return n / np.sqrt(1.0 + s * s)[..., None]

    def risers(self) -> np.ndarray:
        """x of the vertical risers (height discontinuities); empty when continuous."""
        return np.empty(0)

    def profile(self, x_min: float, x_max: float, n: int = 400) -> tuple[np.ndarray, np.ndarray]:
        """Points ``(x, y)`` tracing the surface on ``[x_min, x_max]`` for drawing,
        with both ends of every riser included so steps are drawn vertical."""
        xs = np.linspace(x_min, x_max, n)
        e = self.risers()
        e = e[(e > x_min) & (e < x_max)]
        xs = np.sort(np.concatenate([xs, e, np.nextafter(e, -np.inf)]))
        return xs, self.height(xs)

    @abc.abstractmethod
    def to_dict(self) -> dict[str, Any]:
        """A JSON-ready description that :func:`terrain_from_dict` reads back."""


@dataclass(frozen=True)
class Flat(Terrain):
    """Level ground at a constant height [m]."""

    ground_height: float = 0.0
    kind = "flat"

    def __post_init__(self) -> None:
        object.__setattr__(self, "ground_height", _finite("ground_height", self.ground_height))

    def height(self, x: npt.ArrayLike) -> np.ndarray:
        return np.full(np.shape(x), self.ground_height)

    def slope(self, x: npt.ArrayLike) -> np.ndarray:
        return np.zeros(np.shape(x))

    def to_dict(self) -> dict[str, Any]:
        return {"kind": self.kind, "ground_height": self.ground_height}


@dataclass(frozen=True)
class Slope(Terrain):
    """A constant slope: ``h(x) = ground_height − tan(angle) · x``.

    ``angle`` [rad] in (−π/4, π/4); positive descends in the walking direction.
    """

    angle: float = 0.0525
    ground_height: float = 0.0
    kind = "slope"

    def __post_init__(self) -> None:
        angle = _finite("angle", self.angle)
        if not -math.pi / 4 < angle < math.pi / 4:
            raise ValueError(f"angle must lie in (−π/4, π/4) rad, got {angle}")
        object.__setattr__(self, "angle", angle)
        object.__setattr__(self, "ground_height", _finite("ground_height", self.ground_height))

    def height(self, x: npt.ArrayLike) -> np.ndarray:
        return self.ground_height - math.tan(self.angle) * np.asarray(x, dtype=float)

    def slope(self, x: npt.ArrayLike) -> np.ndarray:
        return np.full(np.shape(x), -math.tan(self.angle))

    def to_dict(self) -> dict[str, Any]:
        return {"kind": self.kind, "angle": self.angle, "ground_height": self.ground_height}


@dataclass(frozen=True, eq=False)
class Blocks(Terrain):
    """Piecewise-flat ground: block ``i`` spans ``[edges[i], edges[i+1])`` at ``heights[i]``.

    Before the first edge the ground continues at ``heights[0]``, after the last at
    ``heights[-1]``. ``edges`` has one entry more than ``heights``.
    """

    edges: np.ndarray = field(default_factory=lambda: np.array([0.0, 1.0]))
    heights: np.ndarray = field(default_factory=lambda: np.array([0.0]))
    kind = "blocks"

    def __post_init__(self) -> None:
        edges = _finite_array("edges", self.edges)
        heights = _finite_array("heights", self.heights)
        if heights.size < 1:
            raise ValueError("heights must hold at least one block")
        if edges.size != heights.size + 1:
            raise ValueError(f"edges must have one entry more than heights: got "
                             f"{edges.size} edges for {heights.size} heights")
        _increasing("edges", edges)
        edges.flags.writeable = heights.flags.writeable = False
        object.__setattr__(self, "edges", edges)
        object.__setattr__(self, "heights", heights)

    def _index(self, x: npt.ArrayLike) -> np.ndarray:
        i = np.searchsorted(self.edges, np.asarray(x, dtype=float), side="right") - 1
        return np.clip(i, 0, self.heights.size - 1)

    def height(self, x: npt.ArrayLike) -> np.ndarray:
        return self.heights[self._index(x)]

    def slope(self, x: npt.ArrayLike) -> np.ndarray:
        return np.zeros(np.shape(x))

    def risers(self) -> np.ndarray:
        inner = self.edges[1:-1]
        return inner[np.diff(self.heights) != 0.0]

    def to_dict(self) -> dict[str, Any]:
        return {"kind": self.kind, "edges": self.edges.tolist(), "heights": self.heights.tolist()}


@dataclass(frozen=True, eq=False)
class SteppingStones(Terrain):
    """Flat stones ``[starts[i], ends[i]]`` at ``heights[i]``; a foot may land only on a stone.

    Between stones (and beyond the first and last) the surface is a pit floor
    ``pit_depth`` below the lowest stone, so a foot that misses falls into it.
    """

    starts: np.ndarray = field(default_factory=lambda: np.array([-1.0]))
    ends: np.ndarray = field(default_factory=lambda: np.array([1.0]))
    heights: np.ndarray = field(default_factory=lambda: np.array([0.0]))
    pit_depth: float = 1.0
    kind = "stepping_stones"

    def __post_init__(self) -> None:
        starts = _finite_array("starts", self.starts)
        ends = _finite_array("ends", self.ends)
        heights = _finite_array("heights", self.heights)
        if not starts.size == ends.size == heights.size >= 1:
            raise ValueError(f"starts, ends and heights must have the same length ≥ 1, got "
                             f"{starts.size}, {ends.size}, {heights.size}")
        if np.any(ends <= starts):
            i = int(np.argmax(ends <= starts))
            raise ValueError(f"stone {i} must have ends > starts, got [{starts[i]}, {ends[i]}]")
        _increasing("stone boundaries", np.column_stack([starts, ends]).ravel())
        depth = _finite("pit_depth", self.pit_depth)
        if depth <= 0.0:
            raise ValueError(f"pit_depth must be > 0, got {depth}")
        for arr in (starts, ends, heights):
            arr.flags.writeable = False
        object.__setattr__(self, "starts", starts)
        object.__setattr__(self, "ends", ends)
        object.__setattr__(self, "heights", heights)
        object.__setattr__(self, "pit_depth", depth)

    @property
    def floor(self) -> float:
        return float(self.heights.min()) - self.pit_depth

    def _stone(self, x: npt.ArrayLike) -> np.ndarray:
        """Index of the stone under ``x``, −1 over a gap."""
        x = np.asarray(x, dtype=float)
        i = np.searchsorted(self.starts, x, side="right") - 1
        ic = np.clip(i, 0, self.starts.size - 1)
        return np.where((i >= 0) & (x <= self.ends[ic]), ic, -1)

    def height(self, x: npt.ArrayLike) -> np.ndarray:
        i = self._stone(x)
        return np.where(i >= 0, self.heights[np.maximum(i, 0)], self.floor)

    def slope(self, x: npt.ArrayLike) -> np.ndarray:
        return np.zeros(np.shape(x))

    def contact_height(self, x: npt.ArrayLike) -> np.ndarray:
        x = np.asarray(x, dtype=float)
        last = self.starts.size - 1
        before = np.clip(np.searchsorted(self.ends, x, side="left") - 1, 0, last)
        after = np.clip(np.searchsorted(self.starts, x, side="right"), 0, last)
        rim = np.minimum(self.heights[before], self.heights[after])
        i = self._stone(x)
        return np.where(i >= 0, self.heights[np.maximum(i, 0)], rim)

    def landable(self, x: npt.ArrayLike) -> np.ndarray:
        return self._stone(x) >= 0

    def risers(self) -> np.ndarray:
        return np.column_stack([self.starts, self.ends]).ravel()

    def to_dict(self) -> dict[str, Any]:
        return {"kind": self.kind, "starts": self.starts.tolist(), "ends": self.ends.tolist(),
                "heights": self.heights.tolist(), "pit_depth": self.pit_depth}


@dataclass(frozen=True, eq=False)
class Polyline(Terrain):
    """An arbitrary continuous profile through points ``(x[i], y[i])``, linear in between
    and level beyond the first and last point."""

    x: np.ndarray = field(default_factory=lambda: np.array([0.0, 1.0]))
    y: np.ndarray = field(default_factory=lambda: np.array([0.0, 0.0]))
    kind = "polyline"

    def __post_init__(self) -> None:
        x = _finite_array("x", self.x)
        y = _finite_array("y", self.y)
        if x.size < 2 or x.size != y.size:
            raise ValueError(f"x and y must have the same length ≥ 2, got {x.size} and {y.size}")
        _increasing("x", x)
        x.flags.writeable = y.flags.writeable = False
        object.__setattr__(self, "x", x)
        object.__setattr__(self, "y", y)

    def height(self, x: npt.ArrayLike) -> np.ndarray:
        return np.interp(np.asarray(x, dtype=float), self.x, self.y)

    def slope(self, x: npt.ArrayLike) -> np.ndarray:
        x = np.asarray(x, dtype=float)
        seg = np.diff(self.y) / np.diff(self.x)
        i = np.searchsorted(self.x, x, side="right") - 1
        inside = (i >= 0) & (i < seg.size)
        return np.where(inside, seg[np.clip(i, 0, seg.size - 1)], 0.0)

    def to_dict(self) -> dict[str, Any]:
        return {"kind": self.kind, "x": self.x.tolist(), "y": self.y.tolist()}


_KINDS: dict[str, type[Terrain]] = {
    "flat": Flat, "slope": Slope, "blocks": Blocks,
    "stepping_stones": SteppingStones, "polyline": Polyline,
}


def terrain_from_dict(spec: dict[str, Any]) -> Terrain:
    """Build a terrain from the dictionary :meth:`Terrain.to_dict` writes."""
    if not isinstance(spec, dict) or "kind" not in spec:
        raise ValueError("a terrain spec must be a dict with a 'kind' key, one of "
                         f"{sorted(_KINDS)}")
    spec = dict(spec)
    kind = spec.pop("kind")
    if kind not in _KINDS:
        raise ValueError(f"terrain kind must be one of {sorted(_KINDS)}, got {kind!r}")
    try:
        return _KINDS[kind](**spec)
    except TypeError as exc:
        raise ValueError(f"bad fields for terrain {kind!r}: {exc}") from exc
