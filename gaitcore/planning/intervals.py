"""Which primitives are feasible from a speed, and from which speeds a sequence is.

Two exact tools of [MU13] (docs/theory.md §11.2–11.3):

- :class:`IntervalIndex`, a static centred interval tree over the primitives' admissible
  entry-speed intervals ``[Z_lo, Z_hi]``. A stabbing query ("which intervals contain
  Z?") costs ``O(log K + k)`` for ``K`` intervals and ``k`` answers.
- :func:`sequence_interval`, the backward recursion. Each step map
  ``Z⁺_{k+1} = δ_k² (Γ_k Z⁺_k + Ψ_k)`` is affine and increasing, so the set of entry
  speeds from which a whole sequence stays feasible is one interval, computed from the
  last step back to the first.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class _Node:
    center: float
    by_low: np.ndarray     # indices of the intervals containing center, by ascending low
    by_high: np.ndarray    # the same, by descending high
    left: _Node | None
    right: _Node | None


class IntervalIndex:
    """Stabbing queries over closed intervals ``[low[i], high[i]]``.

    Empty intervals (``low > high``) and NaN bounds are never returned.
    """

    def __init__(self, low: np.ndarray, high: np.ndarray):
        self.low = np.asarray(low, dtype=float).copy()
        self.high = np.asarray(high, dtype=float).copy()
        if self.low.shape != self.high.shape or self.low.ndim != 1:
            raise ValueError(f"low and high must be 1-D arrays of one length, got "
                             f"{self.low.shape} and {self.high.shape}")
        valid = np.flatnonzero(~np.isnan(self.low) & ~np.isnan(self.high)
                               & (self.low <= self.high))
        self._root = self._build(valid)

    def __len__(self) -> int:
        return self.low.size

    def _build(self, idx: np.ndarray) -> _Node | None:
        if idx.size == 0:
            return None
        ends = np.concatenate([self.low[idx], self.high[idx]])
        finite = ends[np.isfinite(ends)]
        center = float(np.median(finite)) if finite.size else 0.0
        here = (self.low[idx] <= center) & (self.high[idx] >= center)
        mid = idx[here]
        left = idx[~here & (self.high[idx] < center)]
        right = idx[~here & (self.low[idx] > center)]
        return _Node(center=center,
                     by_low=mid[np.argsort(self.low[mid], kind="stable")],
                     by_high=mid[np.argsort(-self.high[mid], kind="stable")],
                     left=self._build(left), right=self._build(right))

    def stab(self, z: float) -> np.ndarray:
        """Indices of the intervals that contain ``z``, ascending (none for NaN)."""
        out: list[int] = []
        if math.isnan(z):
            return np.array(out, dtype=int)
        node = self._root
        while node is not None:
            if z < node.center:
                for i in node.by_low:  # ascending low: stop at the first that starts above z
                    if self.low[i] > z:
                        break
                    out.append(int(i))
                node = node.left
            elif z > node.center:
                for i in node.by_high:  # descending high: stop at the first that ends below z
                    if self.high[i] < z:
                        break
                    out.append(int(i))
                node = node.right
            else:
                out.extend(int(i) for i in node.by_low)
                break
        return np.sort(np.array(out, dtype=int))


@dataclass(frozen=True)
class StepMap:
    """One step: admissible ``[z_lo, z_hi]`` and the restricted map ``Z⁺' = δ²(Γ Z⁺ + Ψ)``.

    The one place the step map is written (docs/theory.md §11.2): the planners, the
    viability recursions and :func:`sequence_interval` all evaluate it here. The fields
    may be floats (one step) or arrays of one shape (many primitives at once, see
    :meth:`gaitcore.planning.library.PrimitiveLibrary.step_map`); every method then
    broadcasts. ``delta`` is the impact factor *into the next* step (use 1 for the last
    step when only its own interval matters).
    """

    z_lo: float | np.ndarray
    z_hi: float | np.ndarray
    big_gamma: float | np.ndarray
    psi: float | np.ndarray
    delta: float | np.ndarray

    def pre_impact(self, z: float | np.ndarray) -> float | np.ndarray:
        """``Z⁻ = Γ Z⁺ + Ψ``: ``θ̇²`` just before the impact."""
        return self.big_gamma * z + self.psi

    def __call__(self, z: float | np.ndarray) -> float | np.ndarray:
        """``Z⁺' = δ² Z⁻``: the next step's entry speed."""
        return self.delta**2 * self.pre_impact(z)

    def preimage(self, z_next: float | np.ndarray) -> float | np.ndarray:
        """The entry speed whose image is ``z_next`` (the map is affine and increasing)."""
        return (z_next / self.delta**2 - self.psi) / self.big_gamma

    def multiplier(self) -> float | np.ndarray:
        """``δ²Γ``: the derivative of the map; the fixed point is stable below 1."""
        return self.delta**2 * self.big_gamma

    def fixed_point(self) -> float | np.ndarray:
        """``Z* = δ²Ψ / (1 − δ²Γ)`` of the step repeated (a periodic primitive)."""
        d2 = self.delta**2
        return d2 * self.psi / (1 - d2 * self.big_gamma)


def sequence_interval(steps: Sequence[StepMap], final: tuple[float, float] = (0.0, math.inf)
                      ) -> tuple[float, float]:
    """Entry speeds ``Z⁺`` of the first step from which every step stays admissible.

    Args:
        steps: the sequence's step maps, first to last.
        final: the interval the speed after the last impact must land in (default:
            anything positive, i.e. the walker just keeps moving).
    Returns:
        ``(lo, hi)``; empty when ``lo > hi``.
    """
    lo, hi = float(final[0]), float(final[1])
    for s in reversed(steps):
        if not (s.big_gamma > 0 and s.delta != 0):
            raise ValueError(f"a step map needs Γ > 0 and δ ≠ 0, got Γ = {s.big_gamma}, "
                             f"δ = {s.delta}")
        # Preimage of [lo, hi] under the increasing affine map, then intersect.
        lo = max(float(s.z_lo), float(s.preimage(lo)))
        hi = min(float(s.z_hi), float(s.preimage(hi))) if math.isfinite(hi) else float(s.z_hi)
    return lo, hi


def forward_speeds(steps: Sequence[StepMap], z0: float) -> np.ndarray:
    """Entry speeds ``Z⁺_k`` of each step from ``z0``, and the speed after the last."""
    out = [float(z0)]
    for s in steps:
        out.append(float(s(out[-1])))
    return np.array(out)
