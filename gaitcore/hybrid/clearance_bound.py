"""A rigorous lower bound of the swing foot's clearance over one integrator step.

A foot strike can hide inside one DOP853 step: the guard is positive at both ends of the
step but dips below zero in between. The event locator finds such a dip by probing the
step's 7th-order interpolant (``kernel._ahead_minimum``). Most steps of the late swing
are far from any dip, and this module proves it cheaply, so that the probes run only
where they might find something (docs/theory.md, "Hidden foot strikes").

On the step, ``s = (t − t_old)/h ∈ [0, 1]``, the clearance along the interpolant is
``c(s) = C(q(s))``: the interpolant's coordinates ``q(s)`` (polynomials of degree 7 in
``s``) through the swing foot's kinematics and the ground. Its values ``c₀, c₁`` and
slopes ``c′₀ = h ċ(t_old), c′₁ = h ċ(t_new)`` at the ends are the state's own (the
interpolant matches the state and its rate at both ends), and ``M`` bounds ``|c″|`` on
the whole step. Taylor's theorem with that bound puts ``c`` above both parabolas
``c₀ + c′₀ s − M s²/2`` and ``c₁ + c′₁ (s − 1) − M (s − 1)²/2``; their upper envelope's
least value on ``[0, 1]`` (:func:`lower_bound`) is therefore a lower bound of the
clearance on the step. Where it exceeds a rounding margin, no probe of the interpolant
can see the foot below the ground, and the probes are skipped: what the locator returns
is unchanged, only its cost.

``M`` (:func:`curvature_bound`): the swing foot of the compass gait is
``p = p₀ + l (−cos θ₁ − cos θ₂, sin θ₁ + sin θ₂)`` with the absolute leg angles
``θ₁ = q₁, θ₂ = q₁ + q₂``, so ``|p″| ≤ l Σ (|θᵢ″| + θᵢ′²)``; on a plane of slope ``tan α``
the clearance is ``(n · p − const) / cos α`` (``n`` the unit normal), so
``|c″| ≤ |p″| / cos α``. ``|θ′|`` and ``|θ″|`` are bounded on ``[0, 1]`` by the interpolant's
coefficients in powers of ``s``: ``Σ k |a_k|`` and ``Σ k (k − 1) |a_k|``. Piecewise
terrain (blocks, stones, polylines: the clearance has corners and jumps) and the general
walker get no bound (``inf``): their steps are always probed.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit
from numba.extending import overload

from gaitcore.hybrid import walker_kernel as wk
from gaitcore.hybrid.compass_kernel import LEG
from gaitcore.hybrid.integrator import N_POWER
from gaitcore.hybrid.terrain_kernel import FLAT, SLOPE

#: Rounding allowance of the clearance, relative to the lengths it is computed from (the
#: leg and the stance foot's world coordinates): the probes evaluate ``c`` in floating
#: point, to ~1e-16 of those; the bound must clear their errors by far.
MARGIN = 1e-10


@njit(cache=True, inline="always", error_model="numpy")
def power_basis(F, i: int, a) -> None:
    """Coefficients ``a[0 … N_POWER]`` in powers of ``s`` of component ``i`` of the
    interpolant minus its start (``integrator.evaluate``'s nested form
    ``s (F₀ + (1 − s)(F₁ + s (F₂ + …)))`` multiplied out)."""
    for j in range(N_POWER + 1):
        a[j] = 0.0
    for k in range(N_POWER):
        a[0] += F[N_POWER - 1 - k, i]
        if k % 2 == 0:  # times s
            for j in range(N_POWER, 0, -1):
                a[j] = a[j - 1]
            a[0] = 0.0
        else:  # times (1 − s)
            for j in range(N_POWER, 0, -1):
                a[j] -= a[j - 1]


@njit(cache=True, inline="always", error_model="numpy")
def slope_bounds(a) -> tuple[float, float]:
    """``(sup |p′|, sup |p″|)`` on ``[0, 1]`` of the polynomial ``Σ a_k s^k``."""
    d1 = d2 = 0.0
    for k in range(1, N_POWER + 1):
        d1 += k * abs(a[k])
        d2 += k * (k - 1) * abs(a[k])
    return d1, d2


@njit(cache=True, error_model="numpy")
def _compass_curvature(mp, tr, F) -> float:
    kind = tr[0]
    if kind != FLAT and kind != SLOPE:
        return math.inf
    a1, a2 = np.empty(N_POWER + 1), np.empty(N_POWER + 1)
    power_basis(F, 0, a1)
    power_basis(F, 1, a2)
    w1, k1 = slope_bounds(a1)
    for j in range(N_POWER + 1):
        a2[j] += a1[j]  # θ₂ = q₁ + q₂
    w2, k2 = slope_bounds(a2)
    tan = tr[2] if kind == SLOPE else 0.0
    return mp[LEG] * (k1 + w1 * w1 + k2 + w2 * w2) * math.sqrt(1.0 + tan * tan)


def curvature_bound(mp, tr, F) -> float:
    """A bound of ``|c″(s)|`` on the step ``s ∈ [0, 1]`` of the interpolant ``F``
    (``integrator.dense``), or ``inf`` where none is derived (module docstring)."""
    if mp[wk.KIND] == wk.COMPASS:
        return _compass_curvature(mp, tr, F)
    return math.inf


@overload(curvature_bound, inline="always")
def _curvature_bound(mp, tr, F):
    if wk.is_compass(mp):
        return lambda mp, tr, F: _compass_curvature(mp, tr, F)
    return lambda mp, tr, F: math.inf


@njit(cache=True, inline="always", error_model="numpy")
def lower_bound(c0: float, d0: float, c1: float, d1: float, m: float) -> float:
    """A lower bound on ``[0, 1]`` of every ``c`` with ``c(0) = c0, c′(0) = d0,
    c(1) = c1, c′(1) = d1`` and ``|c″| ≤ m``: the least value of the upper envelope of
    the two Taylor parabolas (module docstring). Their difference is linear in ``s``, so
    on each side of its zero ``s*`` one concave parabola is the envelope, and the least
    value is at an end or at ``s*``. No finite ``m`` (inf, NaN): ``-inf``."""
    if not m < math.inf:
        return -math.inf
    low = min(c0, c1)
    den = d0 - d1 - m
    if den != 0.0:
        s = -(c0 - c1 + d1 + 0.5 * m) / den
        if 0.0 < s < 1.0:
            low = min(low, c0 + s * (d0 - 0.5 * m * s))
    return low


@njit(cache=True, inline="always", error_model="numpy")
def clear_of_ground(mp, tr, F, h: float, fx0: float, fy0: float, c_old: float,
                    r_old: float, c_new: float, r_new: float) -> bool:
    """Whether the clearance is provably positive on the whole step of length ``h``
    (``c_old, r_old`` and ``c_new, r_new``: the clearance and its time rate at the
    ends), by more than the rounding margin. False whenever unsure (NaN included)."""
    if not (c_old > 0.0 and c_new > 0.0):
        return False
    m = curvature_bound(mp, tr, F) * (1.0 + 1e-9)
    low = lower_bound(c_old, h * r_old, c_new, h * r_new, m)
    return low > MARGIN * (mp[LEG] + abs(fx0) + abs(fy0))
