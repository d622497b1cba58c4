"""Terrain-aware viability: from which entry speeds the goal can still be reached.

The backward recursion of :func:`gaitcore.planning.intervals.sequence_interval`, run over every
primitive sequence a terrain allows at once (docs/theory.md §11.3). Footholds reachable from the
start lie on a lattice (sums of the library's step lengths); a node is a foothold ``x``
and a configuration ``a``. Its viable set ``V(x, a)`` is the set of entry speeds ``Z⁺``
from which some sequence of valid steps (speed interval, foothold, clearance: the same
checks as the planner) reaches the goal:

    V(x, a) = ∪_k [Z_lo, Z_hi]_k ∩ f_k⁻¹(V(x + L_c, c)),   f_k(Z) = δ_c² (Γ_k Z + Ψ_k),

over the primitives ``k = (a → c)`` with a valid foothold from ``x`` (``f_k`` is the
primitive's :class:`~gaitcore.planning.intervals.StepMap`); ``V = [0, ∞)`` at
the goal. Each ``f_k`` is affine and increasing, so every ``V`` is a finite union of
intervals, kept sorted and disjoint. At most :data:`MAX_INTERVALS` are kept per node: past
that the two closest are joined, which only enlarges ``V`` (every viable speed stays
viable), so a node with an empty set is a proof that no plan through it exists.

A planner that keeps its speeds inside ``V`` never meets a dead end (up to that
enlargement), and an empty ``V`` at the start proves that no plan exists in the library.
The map depends only on the library, terrain, rules and goal, so receding-horizon
execution computes it once and reuses it for every replan.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from gaitcore.planning.footholds import FootholdRules, Footholds
from gaitcore.planning.kernels import backward_into, union_into
from gaitcore.planning.library import PrimitiveLibrary
from gaitcore.terrain.profiles import Terrain

#: Intervals kept per node; beyond it the closest two are joined (an enlargement).
MAX_INTERVALS = 4
#: Most lattice footholds one map may hold.
MAX_POSITIONS = 20_000
_QUANTUM = 1e-6  # positions are compared on a 1 µm grid


@dataclass(frozen=True, eq=False)
class ViabilityMap:
    """Viable entry-speed sets over the foothold lattice of one start and goal.

    Attributes:
        positions: (P,) lattice footholds, ascending [m].
        sets: (P, C, MAX_INTERVALS, 2) intervals ``[lo, hi]`` of ``V(x, a)``, NaN-padded.
        target: a foothold at or beyond it is the goal [m].
        exact: False if some node's set was enlarged by joining intervals.
        moves: per position, the primitives with a valid foothold and swing from it that
            land on a node with a non-empty set (ascending ids; the planner's children
            are these, cut to the entry speed), or None beyond the target.
        memo: what planners derive from the map and keep with it (the moves of a
            foothold by configuration, with the sets they land in), so that the replans
            of one walk do not derive it again.
    """

    positions: np.ndarray
    sets: np.ndarray
    target: float
    exact: bool
    moves: tuple[np.ndarray | None, ...]
    memo: dict = field(default_factory=dict, repr=False, compare=False)

    def index(self, x: float) -> int | None:
        """Lattice index of foothold ``x``, or None if ``x`` is not on the lattice."""
        i = int(np.searchsorted(self.positions, x - _QUANTUM))
        if i < self.positions.size and abs(self.positions[i] - x) <= _QUANTUM:
            return i
        return None

    def intervals(self, x: float, configuration: int) -> np.ndarray:
        """``V(x, a)`` as an ``(m, 2)`` array (empty if ``x`` is off the lattice)."""
        i = self.index(x)
        if i is None:
            return np.empty((0, 2))
        s = self.sets[i, configuration]
        return s[~np.isnan(s[:, 0])]

    def contains(self, x: float | np.ndarray, configuration: int | np.ndarray,
                 z: float | np.ndarray) -> np.ndarray:
        """Whether each ``z`` lies in ``V(x, a)``: True at or beyond the target, False
        off the lattice."""
        x, a, z = np.broadcast_arrays(np.asarray(x, float), np.asarray(configuration, int),
                                      np.asarray(z, float))
        i, on, beyond = self.lookup(x)
        s = self.sets[i, a]                                   # (..., M, 2)
        return (on & in_sets(s[..., 0], s[..., 1], z)) | beyond

    def lookup(self, x: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """For footholds ``x``: the nearest lattice index at or above, whether ``x`` is on
        the lattice there, and whether it is at or beyond the target."""
        i = np.searchsorted(self.positions, x - _QUANTUM)
        on = i < self.positions.size
        i = np.minimum(i, self.positions.size - 1)
        on &= np.abs(self.positions[i] - x) <= _QUANTUM
        return i, on, x >= self.target - 1e-9


def in_sets(lows: np.ndarray, highs: np.ndarray, z: np.ndarray) -> np.ndarray:
    """Whether each ``z`` lies in one of its viable intervals ``[lows, highs]`` (shape
    ``z.shape + (M,)``, empty ones NaN), with a relative slack of 1e-12."""
    zz = z[..., None]
    slack = 1e-12 * np.abs(zz)
    return np.any((lows <= zz + slack) & (zz <= highs + slack), axis=-1)


def _lattice(start: float, target: float, lengths: np.ndarray) -> np.ndarray:
    """Footholds reachable from ``start`` by sums of ``lengths``, up to the first beyond
    ``target``."""
    seen = {round(start / _QUANTUM)}
    frontier = [start]
    while frontier:
        nxt = []
        for x in frontier:
            if x >= target - 1e-9:
                continue
            for step in lengths:
                key = round((x + step) / _QUANTUM)
                if key not in seen:
                    seen.add(key)
                    nxt.append(key * _QUANTUM)
                    if len(seen) > MAX_POSITIONS:
                        raise ValueError(
                            f"the foothold lattice from x = {start} to {target} m exceeds "
                            f"{MAX_POSITIONS} positions; use step lengths on a coarser grid "
                            f"or a nearer goal")
        frontier = nxt
    return np.array(sorted(seen), dtype=float) * _QUANTUM


def _merge(owner: np.ndarray, lo: np.ndarray, hi: np.ndarray, out: np.ndarray) -> bool:
    """Write into ``out[a]`` the sorted disjoint union of the intervals ``[lo, hi]`` of
    each owner ``a`` (at most MAX_INTERVALS each); return False if that needed an
    enlargement. All owners at once: sorted by owner then ``lo``, with a running maximum
    of ``hi`` that restarts at each owner (taken over integer ranks shifted per owner, so
    that it is exact)."""
    order = np.lexsort((lo, owner))
    lo, hi, own = lo[order], hi[order], owner[order]
    ranked = np.sort(hi)
    band = ranked.size + 1
    key = np.searchsorted(ranked, hi) + own.astype(np.int64) * band
    top = ranked[np.maximum.accumulate(key) - own.astype(np.int64) * band]
    starts = np.ones(lo.size, dtype=bool)
    starts[1:] = (own[1:] != own[:-1]) | (lo[1:] > top[:-1])
    group = np.cumsum(starts) - 1
    g_lo, g_own = lo[starts], own[starts]
    g_hi = np.full(g_lo.size, -math.inf)
    np.maximum.at(g_hi, group, hi)
    rank = np.arange(g_own.size) - np.searchsorted(g_own, g_own, side="left")
    exact = True
    fits = np.ones(g_own.size, dtype=bool)
    for a in np.unique(g_own[rank >= MAX_INTERVALS]):   # rare: join the closest gaps
        mine = np.flatnonzero(g_own == a)
        a_lo, a_hi = g_lo[mine], g_hi[mine]
        while a_lo.size > MAX_INTERVALS:
            j = int(np.argmin(a_lo[1:] - a_hi[:-1]))
            a_hi = np.delete(a_hi, j)
            a_lo = np.delete(a_lo, j + 1)
        out[a] = np.column_stack([a_lo, a_hi])
        fits[mine] = False
        exact = False
    out[g_own[fits], rank[fits]] = np.column_stack([g_lo[fits], g_hi[fits]])
    return exact


def viability_map(library: PrimitiveLibrary, terrain: Terrain, start_x: float,
                  target: float, rules: FootholdRules = FootholdRules(), *,
                  deadline: float | None = None, compiled: bool = True) -> ViabilityMap:
    """The viable sets of every lattice foothold between ``start_x`` and ``target``.

    ``deadline`` (a ``time.perf_counter()`` value): past it, raise :class:`TimeoutError`.
    ``compiled``: check the swings and join the intervals with the compiled kernels
    (:mod:`gaitcore.planning.kernels`: the same booleans and the same intervals) instead
    of :meth:`~gaitcore.planning.footholds.Footholds.swing` and numpy.
    """
    if not (math.isfinite(start_x) and math.isfinite(target)):
        raise ValueError(f"start_x and target must be finite, got {start_x!r}, {target!r}")
    lib = library
    lengths = lib.configurations[:, 0]
    heights = lib.configurations[:, 1]
    positions = _lattice(float(start_x), float(target), np.unique(lengths))
    n_pos, n_cfg = positions.size, len(lib.configurations)
    sets = np.full((n_pos, n_cfg, MAX_INTERVALS, 2), np.nan)
    configs = np.arange(n_cfg)
    ks = np.flatnonzero(lib.feasible)
    starts, ends = lib.start[ks].astype(np.int64), lib.end[ks]
    z_lo, z_hi = lib.z_lo[ks], lib.z_hi[ks]
    footholds = Footholds(lib, terrain, rules)
    ground = np.ascontiguousarray(terrain.height(positions), dtype=float)
    # Valid landings of every configuration from every foothold, in one call.
    landing = footholds.landing((positions[:, None] + lengths).ravel(),
                                (ground[:, None] + heights).ravel()).reshape(n_pos, n_cfg)
    if compiled and footholds.piecewise_flat:
        return _compiled_map(lib, footholds, positions, float(target), ground, landing,
                             deadline)
    exact = True
    moves: list[np.ndarray | None] = [np.empty(0, dtype=int)] * n_pos
    for i in range(n_pos - 1, -1, -1):
        if deadline is not None and i % 16 == 0 and time.perf_counter() > deadline:
            raise TimeoutError(f"the viability map was not done by the deadline "
                               f"({n_pos - 1 - i} of {n_pos} footholds)")
        x = float(positions[i])
        if x >= target - 1e-9:
            sets[i, :, 0] = (0.0, math.inf)
            moves[i] = None
            continue
        # Per configuration: is the foothold on the lattice, viable, and a valid landing?
        x_new = x + lengths
        j = np.clip(np.searchsorted(positions, x_new - _QUANTUM), 0, n_pos - 1)
        ok = np.abs(positions[j] - x_new) <= _QUANTUM
        ok &= ~np.isnan(sets[j, configs, 0, 0])
        if not ok.any():
            continue
        h = float(ground[i])
        ok &= landing[i]
        sel = np.flatnonzero(ok[ends])
        swing = footholds.swing_compiled if compiled else footholds.swing
        e = ends[sel]
        sel = sel[swing(ks[sel], x, h, x_new[e], h + heights[e])]
        if sel.size == 0:
            continue
        nxt = sets[j[ends[sel]], ends[sel]]                       # (k, M, 2)
        moves[i] = ks[sel]
        # Preimage of every successor interval under the step map, cut to the interval.
        step = lib.step_map(ks[sel, None])
        lo, hi = step.preimage(nxt[:, :, 0]), step.preimage(nxt[:, :, 1])
        if compiled:
            exact &= union_into(starts[sel], lo, hi, z_lo[sel], z_hi[sel], sets[i],
                                MAX_INTERVALS)
            continue
        lo = np.maximum(lo, z_lo[sel, None])
        hi = np.minimum(hi, z_hi[sel, None])
        keep = ~np.isnan(lo) & (lo <= hi)
        owner = np.broadcast_to(starts[sel, None], lo.shape)[keep]
        if owner.size:
            exact &= _merge(owner, lo[keep], hi[keep], sets[i])
    return ViabilityMap(positions=positions, sets=sets, target=float(target), exact=exact,
                        moves=tuple(moves))


_backward: Any = backward_into  # a numba dispatcher: its signature is the kernel's

#: Footholds per call of the compiled recursion (the deadline is checked between calls).
_CHUNK = 32


def _compiled_map(lib: PrimitiveLibrary, footholds: Footholds, positions: np.ndarray,
                  target: float, ground: np.ndarray, landing: np.ndarray,
                  deadline: float | None) -> ViabilityMap:
    """The recursion of :func:`viability_map` by :func:`~gaitcore.planning.kernels.
    backward_into`, a chunk of footholds per call: the same sets, moves and flag."""
    n_pos, n_cfg = positions.size, len(lib.configurations)
    sets = np.full((n_pos, n_cfg, MAX_INTERVALS, 2), np.nan)
    ks = np.flatnonzero(lib.feasible).astype(np.int64)
    ends = lib.end[ks].astype(np.int64)
    delta = lib.delta[ends]
    table = (ks, lib.start[ks].astype(np.int64), ends, lib.z_lo[ks], lib.z_hi[ks],
             lib.gamma_f[ks], lib.psi_f[ks], delta**2)
    swing = footholds.kernel_arguments()
    beyond = positions >= target - 1e-9
    sets[beyond, :, 0] = (0.0, math.inf)
    moves: list[np.ndarray | None] = [None] * n_pos
    top = int(np.argmax(beyond)) if beyond.any() else n_pos   # first foothold at the goal
    buffer = np.empty((_CHUNK, ks.size), dtype=np.int64)
    counts = np.empty(_CHUNK, dtype=np.int64)
    exact = True
    lengths = np.ascontiguousarray(lib.configurations[:, 0])
    heights = np.ascontiguousarray(lib.configurations[:, 1])
    for hi in range(top - 1, -1, -_CHUNK):
        if deadline is not None and time.perf_counter() > deadline:
            raise TimeoutError(f"the viability map was not done by the deadline "
                               f"({top - 1 - hi} of {n_pos} footholds)")
        lo = max(0, hi - _CHUNK + 1)
        exact &= _backward(hi, lo, positions, _QUANTUM, lengths, heights, ground,
                               landing, *table, *swing, sets, buffer, counts)
        for i in range(lo, hi + 1):
            moves[i] = ks[buffer[i - lo, :counts[i - lo]]]
    return ViabilityMap(positions=positions, sets=sets, target=target, exact=bool(exact),
                        moves=tuple(moves))


__all__ = ["MAX_INTERVALS", "MAX_POSITIONS", "ViabilityMap", "viability_map"]
