"""Where a primitive may put the foot: valid footholds and a clear swing [MU13].

A foothold is valid only on a landable surface at the primitive's height change, a margin
away from every riser and gap; the swing foot must clear the terrain ahead of the stance
foot (above every riser it passes) and must not meet the landing surface before its
planned touchdown. All checks are vectorised over the candidate primitives of a node.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from gaitcore.planning.kernels import swing_ok
from gaitcore.planning.library import PrimitiveLibrary
from gaitcore.terrain.profiles import Blocks, Flat, SteppingStones, Terrain


@dataclass(frozen=True)
class FootholdRules:
    """What makes a foothold valid.

    Attributes:
        edge_margin: the landing point keeps this far from every riser and gap [m].
        clearance: the swing foot stays this far above the terrain ahead of the stance
            foot until it reaches the landing block [m].
        min_step_length: the swing foot is checked only this far ahead of the stance
            foot, as in the simulator's guard [m].
        height_tolerance: the landing height must match the primitive's [m].
    """

    edge_margin: float = 0.03
    clearance: float = 0.005
    min_step_length: float = 0.05
    height_tolerance: float = 1e-6


class Footholds:
    """The foothold and clearance checks of one terrain for one library."""

    def __init__(self, library: PrimitiveLibrary, terrain: Terrain, rules: FootholdRules):
        self.lib, self.terrain, self.rules = library, terrain, rules
        self.risers = np.sort(terrain.risers())
        # Edges where the contact surface really jumps: the swing foot must pass above them.
        eps = 1e-9
        jump = np.abs(terrain.contact_height(self.risers + eps)
                      - terrain.contact_height(self.risers - eps)) > rules.height_tolerance
        self.steps = self.risers[jump]
        self.piecewise_flat = isinstance(terrain, (Flat, Blocks, SteppingStones))
        self._steps_fn: tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray] | None = None

    def valid(self, ks: np.ndarray, x: float, h: float, x_new: np.ndarray,
              h_new: np.ndarray) -> np.ndarray:
        """Which primitives ``ks`` from stance ``(x, h)`` land validly at ``(x_new, h_new)``:
        :meth:`landing` and :meth:`swing`."""
        ok = self.landing(x_new, h_new)
        idx = np.flatnonzero(ok)
        if idx.size:
            ok[idx] = self.swing(ks[idx], x, h, x_new[idx], h_new[idx])
        return ok

    def swing(self, ks: np.ndarray, x: float, h: float, x_new: np.ndarray,
              h_new: np.ndarray) -> np.ndarray:
        """The swing checks alone (touchdown, then clearance on what passes it)."""
        ok = self._touchdown(ks, x, x_new)
        idx = np.flatnonzero(ok)
        if idx.size:
            ok[idx] = self._clearance(ks[idx], x, h, h_new[idx])
        return ok

    def swing_compiled(self, ks: np.ndarray, x: float, h: float, x_new: np.ndarray,
                       h_new: np.ndarray) -> np.ndarray:
        """:meth:`swing` by the compiled kernel (:mod:`gaitcore.planning.kernels`): the
        same booleans, many times faster; piecewise-flat terrain only (else :meth:`swing`)."""
        if not self.piecewise_flat:
            return self.swing(ks, x, h, x_new, h_new)
        return swing_ok(np.ascontiguousarray(ks, dtype=np.int64), float(x), float(h),
                        np.ascontiguousarray(x_new, dtype=float),
                        np.ascontiguousarray(h_new, dtype=float), *self.kernel_arguments())

    def kernel_arguments(self) -> tuple:
        """What the compiled swing check takes after the candidates and stances: the
        library's paths and per-primitive tables, the rules, and the terrain as a step
        function (:func:`~gaitcore.planning.kernels.swing_ok`)."""
        lib, r = self.lib, self.rules
        breaks, at_break, between, tops = self._step_function()
        return (*self._paths(), lib.touchdown_from, self._reach(), self._clears_flat(),
                float(r.min_step_length), float(r.clearance), float(r.height_tolerance),
                float(lib.spec.min_step_length), breaks, at_break, between, self.risers,
                self.steps, tops)

    def _paths(self) -> tuple[np.ndarray, np.ndarray]:
        cache = self.lib._cache
        if "foot_path_xy" not in cache:
            path = self.lib.foot_path
            cache["foot_path_xy"] = (np.ascontiguousarray(path[..., 0]),
                                     np.ascontiguousarray(path[..., 1]))
        return cache["foot_path_xy"]

    def _step_function(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """The contact height as a step function (breaks, value at each, value on each
        open interval between them) and the top of every riser the swing must pass."""
        if self._steps_fn is None:
            t = self.terrain
            if isinstance(t, Blocks):
                breaks = np.array(t.edges, dtype=float)
            elif isinstance(t, SteppingStones):
                breaks = np.sort(t.risers())
            else:
                breaks = np.empty(0)
            if breaks.size:
                probes = np.concatenate([[breaks[0] - 1.0], 0.5 * (breaks[1:] + breaks[:-1]),
                                         [breaks[-1] + 1.0]])
            else:
                probes = np.zeros(1)
            tops = np.maximum(np.asarray(t.contact_height(self.steps - 1e-9), dtype=float),
                              np.asarray(t.contact_height(self.steps + 1e-9), dtype=float))
            self._steps_fn = (breaks, np.asarray(t.contact_height(breaks), dtype=float),
                              np.asarray(t.contact_height(probes), dtype=float), tops)
        return self._steps_fn

    def landing(self, x: np.ndarray, h: np.ndarray) -> np.ndarray:
        """Whether each ``(x, h)`` is a valid foothold (surface, height, edge margins)."""
        r, t = self.rules, self.terrain
        m = r.edge_margin
        ok = np.abs(t.height(x) - h) <= r.height_tolerance
        ok &= t.landable(x) & t.landable(x - m) & t.landable(x + m)
        if self.risers.size:
            i = np.searchsorted(self.risers, x)
            left = self.risers[np.clip(i - 1, 0, self.risers.size - 1)]
            right = self.risers[np.clip(i, 0, self.risers.size - 1)]
            ok &= (np.abs(x - left) >= m) & (np.abs(right - x) >= m)
        return ok

    def _clearance(self, ks: np.ndarray, x: float, h: float, h_new: np.ndarray) -> np.ndarray:
        """The swing foot stays above the terrain ahead of the stance foot until it lands:
        ``clearance`` above every other block, strictly above the landing block (which it
        descends onto), and touching down only at the end of the step. Sampled on the
        path table, and exactly (by interpolation along the path) at every riser."""
        if self.piecewise_flat:
            # A swing that ends before the next edge ahead passes over the stance block
            # only, the landing block of the primitives that keep the height (only those
            # can land there): a property of the primitive alone.
            ahead = self.steps[self.steps > x]
            room = float(ahead[0]) - x if ahead.size else math.inf
            short = self._reach()[ks] < room
            if short.any():
                out = np.empty(ks.size, dtype=bool)
                out[short] = self._clears_flat()[ks[short]]
                if not short.all():
                    out[~short] = self._clearance_over_edges(ks[~short], x, h, h_new[~short])
                return out
        return self._clearance_over_edges(ks, x, h, h_new)

    def _clearance_over_edges(self, ks: np.ndarray, x: float, h: float, h_new: np.ndarray
                              ) -> np.ndarray:
        r = self.rules
        path = self.lib.foot_path[ks]                      # (k, T, 2) relative to stance
        xs, ys = x + path[..., 0], h + path[..., 1]
        ground = self.terrain.contact_height(xs)
        landing = np.abs(ground - h_new[:, None]) <= r.height_tolerance
        need = ground + np.where(landing, 1e-9, r.clearance)
        check = path[..., 0] >= r.min_step_length
        check[:, -1] = False                               # the touchdown itself
        ok = np.all(~check | (ys >= need), axis=1)
        lo, hi = x + r.min_step_length - 1e-9, float(xs.max())
        for edge in self.steps[(self.steps > lo) & (self.steps < hi)]:
            ok &= self._over_riser(xs, ys, float(edge)) >= self._riser_top(edge) + r.clearance
        return ok

    def _reach(self) -> np.ndarray:
        """Per primitive, how far ahead of the stance foot its swing goes [m]."""
        cache = self.lib._cache
        if "reach" not in cache:
            with np.errstate(invalid="ignore"):
                reach = np.nanmax(self.lib.foot_path[..., 0], axis=1, initial=-np.inf)
            cache["reach"] = reach + 1e-9
        return cache["reach"]

    def _clears_flat(self) -> np.ndarray:
        """Per primitive: the swing foot stays above flat ground at the stance foot's
        height from ``min_step_length`` ahead until it lands (the check below over one
        block)."""
        key = ("clears_flat", self.rules.min_step_length)
        cache = self.lib._cache
        if key not in cache:
            path = self.lib.foot_path
            check = path[..., 0] >= self.rules.min_step_length
            check[:, -1] = False
            cache[key] = np.all(~check | (path[..., 1] >= 1e-9), axis=1)
        return cache[key]

    def _over_riser(self, xs: np.ndarray, ys: np.ndarray, edge: float) -> np.ndarray:
        """Lowest height of each path where it crosses ``x = edge`` (``inf`` if it does not)."""
        x0, x1, y0, y1 = xs[:, :-1], xs[:, 1:], ys[:, :-1], ys[:, 1:]
        crosses = (x0 - edge) * (x1 - edge) <= 0.0
        with np.errstate(divide="ignore", invalid="ignore"):
            t = np.where(x1 != x0, (edge - x0) / (x1 - x0), 0.0)
        y = np.where(crosses, y0 + np.clip(t, 0.0, 1.0) * (y1 - y0), np.inf)
        return y.min(axis=1)

    def _riser_top(self, edge: float) -> float:
        return float(np.max(self.terrain.contact_height(np.array([edge - 1e-9, edge + 1e-9]))))

    def _touchdown(self, ks: np.ndarray, x: float, x_new: np.ndarray) -> np.ndarray:
        """The landing surface must begin beyond the point from which the swing foot
        stays above it (else the foot strikes it early, off the planned foothold)."""
        if self.risers.size:
            i = np.searchsorted(self.risers, x_new) - 1
            left = np.where(i >= 0, self.risers[np.maximum(i, 0)], -np.inf)
        else:
            left = np.full(x_new.shape, -np.inf)
        reach = self.lib.touchdown_from[ks]
        clear = reach <= self.lib.spec.min_step_length + 1e-12  # never low: nothing to strike
        return clear | (left >= x + reach - 1e-12)
