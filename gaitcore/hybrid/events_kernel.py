"""The swing phase's event functions, compiled, and Brent's method on the interpolant.

The same functions as :class:`gaitcore.hybrid.swing.SwingEvents` (each a falling zero):
the guard ``max(clearance, stance_x + min_step_length − swing_x)``, the fall of the hip,
the stance leg turning back, the swing foot inside terrain that rises above the
stance foot's ground (:func:`scuff`) and the stance foot lifting off (:func:`lift`); plus
the guard's rate, whose rising zeros are the guard's local minima. ``mp, cf, row, tr,
rule``: the walker's, the controller's (and its constraint) and the terrain's arrays
and ``(min_step_length, min_hip_height, check_swing_path, check_lift_off)``.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit
from numba.extending import overload

from gaitcore.hybrid import walker_kernel as wk
from gaitcore.hybrid.compass_kernel import LEG
from gaitcore.hybrid.controllers import general_torques
from gaitcore.hybrid.integrator import EPS, evaluate
from gaitcore.hybrid.terrain_kernel import contact_height, height, normal, slope
from gaitcore.hybrid.walker_kernel import hip, swing_foot
from gaitcore.model.kernels import MASS, stance_force

GUARD, FALL, BACKWARDS, SCUFF, LIFT = range(5)
N_EVENTS = 5
#: Event slot of the guard's rate (its rising zeros); and two parts of the guard, its
#: distance behind the guard line and the clearance's rate (codes for :func:`event`).
RATE, BEHIND, CLEARANCE_RATE, CLEARANCE = 5, 6, 7, 8
#: Slots :func:`all_events` fills: the events, the guard's rate, the distance behind, the
#: clearance's rate and the clearance.
N_SLOTS = 9
#: Scuff tolerance as a fraction of the leg: the landing check's (``tripped`` beyond it).
SCUFF_TOL = 1e-7


@njit(cache=True, inline="always", error_model="numpy")
def guard_and_rate(mp, tr, rule, fx0: float, fy0: float, x) -> tuple[float, float]:
    """The guard and its time derivative (of whichever branch of the ``max`` it takes)."""
    fx, fy, vx, vy = swing_foot(mp, fx0, fy0, x)
    clearance = fy - contact_height(tr, fx)
    behind = fx0 + rule[0] - fx
    if clearance >= behind:
        return clearance, vy - slope(tr, fx) * vx
    return behind, -vx


@njit(cache=True, error_model="numpy")
def scuff(mp, tr, rule, fx0: float, fy0: float, x) -> float:
    """Negative when the swing foot is inside terrain that rises above the stance
    foot's ground (its tangent line at the stance foot): ``max(clearance, ref − h) + tol``.

    On a plane (flat or a slope) this never fires: there the compass gait's swing foot
    passes the stance foot at ground level, the scuff the guard rule forgives. On blocks
    it catches a swing foot driven into a higher block behind the stance foot, or into
    the riser ahead of it before the guard line.
    """
    if rule[2] == 0.0:
        return 1.0
    fx, fy, _vx, _vy = swing_foot(mp, fx0, fy0, x)
    ground = height(tr, fx)
    ref = fy0 + slope(tr, fx0) * (fx - fx0)
    return max(fy - ground, ref - ground) + SCUFF_TOL * mp[LEG]


@njit(cache=True, error_model="numpy")
def _general_lift(mp, cf, row: int, tr, rule, fx0: float, x) -> float:
    if rule[3] == 0.0:
        return 1.0
    n = int(mp[wk.N])
    parent, geom, act, bmat = wk.links(mp)
    u = np.empty(act.size)
    general_torques(mp, cf, row, x, parent, geom, act, u)
    fx, fy = stance_force(parent, geom, mp[wk.GRAVITY], bmat, x[:n], x[n:], u)
    weight = mp[wk.GRAVITY] * geom[:, MASS].sum()
    nx, ny = normal(tr, fx0)
    return (-fx * nx + fy * ny) / weight  # the model frame's x mirrored (world)


def lift(mp, cf, row: int, tr, rule, fx0: float, x) -> float:
    """The ground's normal force on the stance foot over the walker's weight,
    ``F · n / (m g)``, ``n`` the terrain's normal under the foot: negative once the
    stance foot would have to be pulled down, i.e. it lifts off (a fall). ``F`` is the
    model kernel's ``stance_force`` under the law's torques (docs/theory.md §16).
    A compass gait is simulated as a general walker when this check is on; for the
    compass gait's own walker this is the constant 1 (never evaluated)."""
    if mp[wk.KIND] == wk.COMPASS:
        return 1.0
    return _general_lift(mp, cf, row, tr, rule, fx0, x)


@overload(lift, inline="always")
def _lift(mp, cf, row, tr, rule, fx0, x):
    if wk.is_compass(mp):
        return lambda mp, cf, row, tr, rule, fx0, x: 1.0
    return lambda mp, cf, row, tr, rule, fx0, x: _general_lift(mp, cf, row, tr, rule, fx0, x)


@njit(cache=True, error_model="numpy")
def event(mp, cf, row: int, tr, rule, which: int, fx0: float, fy0: float, x) -> float:
    """Event ``which`` at state ``x`` (GUARD, FALL, BACKWARDS, SCUFF, RATE, BEHIND,
    CLEARANCE_RATE or CLEARANCE)."""
    if which == GUARD:
        return guard_and_rate(mp, tr, rule, fx0, fy0, x)[0]
    if which == RATE:
        return guard_and_rate(mp, tr, rule, fx0, fy0, x)[1]
    if which == FALL:
        hx, hy = hip(mp, fx0, fy0, x)
        above = min(hy - height(tr, hx), hy - fy0)
        return above - rule[1]
    if which == BACKWARDS:
        return x[x.size // 2]  # the stance link's rate q̇[0]
    if which == BEHIND:
        return fx0 + rule[0] - swing_foot(mp, fx0, fy0, x)[0]
    if which == CLEARANCE:
        fx, fy, _vx, _vy = swing_foot(mp, fx0, fy0, x)
        return fy - contact_height(tr, fx)
    if which == CLEARANCE_RATE:
        fx, _fy, vx, vy = swing_foot(mp, fx0, fy0, x)
        return vy - slope(tr, fx) * vx
    if which == LIFT:
        return lift(mp, cf, row, tr, rule, fx0, x)
    return scuff(mp, tr, rule, fx0, fy0, x)


@njit(cache=True, error_model="numpy")
def _at(mp, cf, row: int, tr, rule, which: int, fx0: float, fy0: float, F, y_old,
        t_old: float, h: float,
        t: float, buf) -> float:
    evaluate(F, y_old, t_old, h, t, buf)
    return event(mp, cf, row, tr, rule, which, fx0, fy0, buf)


@njit(cache=True, error_model="numpy")
def brent(mp, cf, row: int, tr, rule, which: int, fx0: float, fy0: float, F, y_old,
          t_old: float, h: float,
          xa: float, xb: float) -> float:
    """The zero of event ``which`` on the interpolant in ``[xa, xb]`` by Brent's method
    (scipy's ``brentq``, tolerances ``4 ε`` absolute and relative, as ``solve_ivp``'s
    event location); NaN when the ends have the same sign."""
    buf = np.empty(y_old.size)
    xtol = rtol = 4.0 * EPS
    xpre, xcur = xa, xb
    fpre = _at(mp, cf, row, tr, rule, which, fx0, fy0, F, y_old, t_old, h, xpre, buf)
    fcur = _at(mp, cf, row, tr, rule, which, fx0, fy0, F, y_old, t_old, h, xcur, buf)
    if fpre == 0.0:
        return xpre
    if fcur == 0.0:
        return xcur
    if not (fpre * fcur < 0.0):
        return np.nan
    xblk = fblk = spre = scur = 0.0
    for _ in range(200):
        if fpre != 0.0 and fcur != 0.0 and (fpre < 0.0) != (fcur < 0.0):
            xblk, fblk = xpre, fpre
            spre = scur = xcur - xpre
        if abs(fblk) < abs(fcur):
            xpre, xcur, xblk = xcur, xblk, xcur
            fpre, fcur, fblk = fcur, fblk, fcur
        delta = (xtol + rtol * abs(xcur)) / 2.0
        sbis = (xblk - xcur) / 2.0
        if fcur == 0.0 or abs(sbis) < delta:
            return xcur
        if abs(spre) > delta and abs(fcur) < abs(fpre):
            if xpre == xblk:
                stry = -fcur * (xcur - xpre) / (fcur - fpre)
            else:
                dpre = (fpre - fcur) / (xpre - xcur)
                dblk = (fblk - fcur) / (xblk - xcur)
                stry = -fcur * (fblk * dblk - fpre * dpre) / (dblk * dpre * (fblk - fpre))
            if 2.0 * abs(stry) < min(abs(spre), 3.0 * abs(sbis) - delta):
                spre, scur = scur, stry
            else:
                spre = scur = sbis
        else:
            spre = scur = sbis
        xpre, fpre = xcur, fcur
        xcur += scur if abs(scur) > delta else (delta if sbis > 0.0 else -delta)
        fcur = _at(mp, cf, row, tr, rule, which, fx0, fy0, F, y_old, t_old, h, xcur, buf)
    return xcur


@njit(cache=True, inline="always", error_model="numpy")
def all_events(mp, cf, row: int, tr, rule, fx0: float, fy0: float, x, out) -> None:
    """Every event, the guard's rate in slot RATE, the distance behind the guard line in
    slot BEHIND and the clearance and its rate in slots CLEARANCE and CLEARANCE_RATE, at
    state ``x`` (:data:`N_SLOTS` numbers, each as :func:`event` computes it). Inlined
    into the integration loop, with the swing foot's position and velocity computed once
    for the six that read them: it runs after every step."""
    fx, fy, vx, vy = swing_foot(mp, fx0, fy0, x)
    clearance = fy - contact_height(tr, fx)
    rate = vy - slope(tr, fx) * vx
    behind = fx0 + rule[0] - fx
    if clearance >= behind:
        out[GUARD], out[RATE] = clearance, rate
    else:
        out[GUARD], out[RATE] = behind, -vx
    out[BEHIND], out[CLEARANCE], out[CLEARANCE_RATE] = behind, clearance, rate
    hx, hy = hip(mp, fx0, fy0, x)
    out[FALL] = min(hy - height(tr, hx), hy - fy0) - rule[1]
    out[BACKWARDS] = x[x.size // 2]
    out[SCUFF] = scuff(mp, tr, rule, fx0, fy0, x)
    out[LIFT] = lift(mp, cf, row, tr, rule, fx0, x)


@njit(cache=True, inline="always", error_model="numpy")
def guard_and_clearance_rate(mp, tr, rule, fx0: float, fy0: float, x) -> tuple[float, float]:
    """``(event GUARD, event CLEARANCE_RATE)`` at ``x``, the swing foot computed once."""
    fx, fy, vx, vy = swing_foot(mp, fx0, fy0, x)
    clearance = fy - contact_height(tr, fx)
    behind = fx0 + rule[0] - fx
    return clearance if clearance >= behind else behind, vy - slope(tr, fx) * vx


@njit(cache=True, error_model="numpy")
def nan_to_inf(v: float) -> float:
    return math.inf if math.isnan(v) else v
