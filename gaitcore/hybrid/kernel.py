"""The compiled walk: swing phases integrated by DOP853, events on the interpolant,
foot strikes, step after step, in one call.

It reproduces :func:`gaitcore.hybrid.simulate.simulate`'s interpreted path (scipy's
``solve_ivp``) step for step: the same integrator and step control, the same events in
the same order, the same chunks of :data:`CHUNK` seconds, the same display grid. Event
zeros are found by Brent's method on the 7th-order interpolant to ``4 ε``; a foot strike
hidden inside one integrator step is caught wherever the guard comes within reach of zero
ahead of the guard line: the clearance's minimum there is found on the interpolant
(``_ahead_minimum``), unless a bound of the clearance's curvature proves it positive on
the whole step (:mod:`gaitcore.hybrid.clearance_bound`).

``P = (walker, controller, terrain, rule)``: the walker's constants
(:func:`~gaitcore.hybrid.compass_kernel.compass_params`), the controller's arrays
(:func:`~gaitcore.hybrid.controllers.controller_arrays`), the terrain's
(:func:`~gaitcore.hybrid.terrain_kernel.terrain_arrays`) and
``(min_step_length, min_hip_height)``.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from gaitcore.hybrid.cache import refresh
from gaitcore.hybrid.clearance_bound import clear_of_ground
from gaitcore.hybrid.compass_kernel import LEG
from gaitcore.hybrid.controllers import constraint_index, torques
from gaitcore.hybrid.events_kernel import (
    BACKWARDS,
    BEHIND,
    CLEARANCE,
    CLEARANCE_RATE,
    FALL,
    GUARD,
    LIFT,
    N_EVENTS,
    N_SLOTS,
    RATE,
    SCUFF,
    all_events,
    brent,
    event,
    guard_and_clearance_rate,
)
from gaitcore.hybrid.integrator import (
    N_EXTENDED,
    N_POWER,
    N_STAGES,
    dense,
    evaluate,
    field,
    initial_step,
    step,
)
from gaitcore.hybrid.terrain_kernel import contact_height, landable, normal
from gaitcore.hybrid.walker_kernel import impact, motors, swing_foot

refresh()

#: Statuses, in :class:`~gaitcore.hybrid.simulate.WalkStatus` order.
STEPS_DONE, FELL, WALKED_BACKWARDS, TRIPPED, FORBIDDEN_FOOTHOLD, INVALID_IMPACT, \
    TIME_LIMIT, INTEGRATION_FAILED = range(8)
#: ``tripped`` by the swing foot inside terrain before the strike (see ``scuff``); and
#: ``fell`` because the stance foot lifted off (see ``lift``).
TRIPPED_INSIDE, LIFTED_OFF = 8, 10
#: How a swing ended besides its events.
END_TIME, END_FAILED = -1, -2
#: Length of one integration call [s] (as the interpreted path's).
CHUNK = 10.0
#: Intervals of the part of a step ahead of the guard line searched for the clearance's
#: minima.
_PROBES = 32
#: Columns of a step record: t_impact, stance foot (2), foothold (2), pre-impact x (2n),
#: post-impact x (2n), impulse (2); :data:`N_RECORD` for the compass gait (n = 2).
N_RECORD = 15
#: Columns of a sample: t, step, stance foot (2), the m torques, then x;
#: :data:`N_SAMPLE_HEAD` for one motor.
N_SAMPLE_HEAD = 5


def n_record(n: int) -> int:
    """Columns of a step record of a walker with ``n`` coordinates."""
    return 7 + 4 * n


@njit(cache=True, error_model="numpy")
def _add_sample(buf, ns: int, t: float, k: int, fx0: float, fy0: float, P, row: int, x):
    """Append a sample, the law's torques at ``x`` under constraint ``row`` included."""
    if ns == buf.shape[0]:
        bigger = np.empty((2 * buf.shape[0], buf.shape[1]))
        bigger[:ns] = buf[:ns]
        buf = bigger
    mp, cf = P[0], P[1]
    m = motors(mp)
    buf[ns, 0], buf[ns, 1], buf[ns, 2], buf[ns, 3] = t, k, fx0, fy0
    torques(mp, cf, row, x, buf[ns, 4:4 + m])
    buf[ns, 4 + m:] = x
    return buf, ns + 1


@njit(cache=True, error_model="numpy")
def _event_at(mp, cf, row: int, tr, rule, which: int, fx0: float, fy0: float, F, y_old,
              t_old: float,
              h: float, t: float, buf) -> float:
    evaluate(F, y_old, t_old, h, t, buf)
    return event(mp, cf, row, tr, rule, which, fx0, fy0, buf)


@njit(cache=True, error_model="numpy")
def _ahead_minimum(mp, cf, row: int, tr, rule, fx0: float, fy0: float, F, y_old,
                   t_old: float, h: float,
                   t_hi: float, buf) -> float:
    """A time in ``(t_old, t_hi)`` where the guard is negative, or inf; ``t_hi`` is the
    end of the step or an event found in it (a zero of the guard located by Brent's
    method may be a later one than the first, if the guard dips and returns first).

    The guard ``max(clearance, behind)`` can be negative only where the foot is ahead of
    the guard line (``behind < 0``), and there it is the clearance, a smooth function,
    while the guard itself has a kink at the line. So the minimum is sought on the
    clearance: the part of the step ahead of the line (ends at the zeros of ``behind``),
    then the clearance's minima there: the rising zeros of its rate, bracketed on
    :data:`_PROBES` intervals of that part (a dip, then a rise, then the strike can
    share one integrator step).
    """
    b_lo = _event_at(mp, cf, row, tr, rule, BEHIND, fx0, fy0, F, y_old, t_old, h, t_old, buf)
    b_hi = _event_at(mp, cf, row, tr, rule, BEHIND, fx0, fy0, F, y_old, t_old, h, t_hi, buf)
    lo, hi = t_old, t_hi
    if b_lo > 0.0 and b_hi > 0.0:
        return math.inf
    if b_lo > 0.0:
        lo = brent(mp, cf, row, tr, rule, BEHIND, fx0, fy0, F, y_old, t_old, h, t_old, t_hi)
    elif b_hi > 0.0:
        hi = brent(mp, cf, row, tr, rule, BEHIND, fx0, fy0, F, y_old, t_old, h, t_old, t_hi)
    if not lo <= hi:
        return math.inf
    for t_c in (lo, hi):
        if _event_at(mp, cf, row, tr, rule, GUARD, fx0, fy0, F, y_old, t_old, h, t_c, buf) < 0.0:
            return t_c
    if lo > t_old and _event_at(mp, cf, row, tr, rule, CLEARANCE, fx0, fy0, F, y_old, t_old, h, lo,
                                buf) < 0.0:
        # The foot crosses the guard line below the surface: just past it the guard < 0.
        t_c = min(hi, lo + max(1e-12, 1e-9 * (hi - lo)))
        if _event_at(mp, cf, row, tr, rule, GUARD, fx0, fy0, F, y_old, t_old, h, t_c, buf) < 0.0:
            return t_c
    t_a = lo
    r_a = _event_at(mp, cf, row, tr, rule, CLEARANCE_RATE, fx0, fy0, F, y_old, t_old, h, lo, buf)
    for i in range(1, _PROBES + 1):
        t_b = lo + (hi - lo) * i / _PROBES
        evaluate(F, y_old, t_old, h, t_b, buf)
        g_b, r_b = guard_and_clearance_rate(mp, tr, rule, fx0, fy0, buf)
        if g_b < 0.0:
            return t_b  # e.g. the foot crossed the guard line below the surface
        if r_a < 0.0 <= r_b:
            t_min = brent(mp, cf, row, tr, rule, CLEARANCE_RATE, fx0, fy0, F, y_old, t_old, h,
                          t_a, t_b)
            if _event_at(mp, cf, row, tr, rule, GUARD, fx0, fy0, F, y_old, t_old, h, t_min,
                         buf) < 0.0:
                return t_min
        t_a, r_a = t_b, r_b
    return math.inf


@njit(cache=True, error_model="numpy")
def swing(P, row: int, k: int, t: float, x, t_max: float, fx0: float, fy0: float,
          rtol: float, atol: float, dt: float, buf, ns: int):
    """One swing phase from ``(t, x)`` until an event or ``t_max``.

    Returns ``(which, t_end, x_end, buf, ns)``: an event index, END_TIME or END_FAILED
    (then ``x_end`` is the start state and the failed chunk's samples are dropped).
    Samples every ``dt`` (none when ``dt ≤ 0``) go into ``buf``.
    """
    mp, cf, tr, rule = P
    n = x.size
    K = np.empty((N_EXTENDED, n))
    F = np.empty((N_POWER, n))
    work = np.empty((2, n))
    f, y_new = np.empty(n), np.empty(n)
    g_old, g_new = np.empty(N_SLOTS), np.empty(N_SLOTS)
    x_ev, xs = np.empty(n), np.empty(n)
    y = x.copy()
    while True:
        t_end = min(t_max, t + CHUNK)
        final = t_end >= t_max
        ns_chunk, t_chunk, i_sample = ns, t, 0
        field(mp, cf, row, t, y, f)
        h_abs = initial_step(mp, cf, row, t, y, f, t_end, rtol, atol)
        all_events(mp, cf, row, tr, rule, fx0, fy0, y, g_old)
        while True:
            ok, t_new, h_next = step(mp, cf, row, t, y, f, h_abs, t_end, rtol, atol, K, y_new,
                                     work)
            if not ok:
                return END_FAILED, t, x, buf, ns_chunk
            h = t_new - t
            all_events(mp, cf, row, tr, rule, fx0, fy0, y_new, g_new)
            t_hit, which, have_dense = math.inf, -1, False
            for e in range(N_EVENTS):
                if g_old[e] >= 0.0 and g_new[e] <= 0.0:
                    if not have_dense:
                        dense(mp, cf, row, t, y, y_new, h, K, F, work)
                        have_dense = True
                    root = brent(mp, cf, row, tr, rule, e, fx0, fy0, F, y, t, h, t, t_new)
                    if root < t_hit:
                        t_hit, which = root, e
            b_old, b_new = g_old[BEHIND], g_new[BEHIND]
            reach = min(g_old[GUARD], g_new[GUARD]) < 4.0 * h * max(abs(g_old[RATE]),
                                                                     abs(g_new[RATE]))
            turn = g_old[RATE] <= 0.0 <= g_new[RATE]
            if g_old[GUARD] > 0.0 and (b_old <= 0.0 or b_new <= 0.0) and (reach or turn):
                if not have_dense:
                    dense(mp, cf, row, t, y, y_new, h, K, F, work)
                    have_dense = True
                if not clear_of_ground(mp, tr, F, h, fx0, fy0, g_old[CLEARANCE],
                                       g_old[CLEARANCE_RATE], g_new[CLEARANCE],
                                       g_new[CLEARANCE_RATE]):
                    t_neg = _ahead_minimum(mp, cf, row, tr, rule, fx0, fy0, F, y, t, h,
                                           min(t_hit, t_new), xs)
                    if t_neg < t_hit:
                        t_hit = brent(mp, cf, row, tr, rule, GUARD, fx0, fy0, F, y, t, h, t,
                                      t_neg)
                        which = GUARD
            if dt > 0.0:
                t_last = min(t_hit, t_new)
                while True:
                    t_s = t_chunk + dt * i_sample
                    if t_s >= t_end:
                        t_s = t_end
                        if not final:
                            break
                    if t_s > t_last:
                        break
                    if t_s == t_new:
                        xs[:] = y_new
                    else:
                        if not have_dense:
                            dense(mp, cf, row, t, y, y_new, h, K, F, work)
                            have_dense = True
                        evaluate(F, y, t, h, t_s, xs)
                    buf, ns = _add_sample(buf, ns, t_s, k, fx0, fy0, P, row, xs)
                    if t_s == t_end:
                        i_sample = 1 << 60
                        break
                    i_sample += 1
            if which >= 0:
                evaluate(F, y, t, h, t_hit, x_ev)
                return which, t_hit, x_ev, buf, ns
            t, h_abs = t_new, h_next
            y[:] = y_new
            f[:] = K[N_STAGES]
            g_old[:] = g_new
            if t_new >= t_end:
                break
        if final:
            return END_TIME, t, y, buf, ns


@njit(cache=True, error_model="numpy")
def walk(P, x0, fx0: float, fy0: float, steps: int, t_max: float, rtol: float,
         atol: float, dt: float, t0: float = 0.0, k0: int = 0):
    """Walk up to ``steps`` foot strikes from ``x0`` at time ``t0``, stance foot at
    ``(fx0, fy0)``, numbering the steps from ``k0`` (a walk continued in pieces).

    Returns ``(status, t, x, foot, records, samples)``: the final time, state and stance
    foot, one row of :func:`n_record` numbers per foot strike (NaN rows after the last),
    and the display samples (rows ``t, step, stance foot, torques, x``; with ``dt ≤ 0``
    only the start (when ``k0 = 0``), the event states and the post-impact states).
    """
    n = x0.size
    mp, cf, tr = P[0], P[1], P[2]
    rec = np.full((steps, 7 + 2 * n), np.nan)
    buf = np.empty((64, 4 + motors(mp) + n))
    ns = 0
    t, x = t0, x0.copy()
    if dt <= 0.0 and k0 == 0:
        buf, ns = _add_sample(buf, ns, t, 0, fx0, fy0, P, constraint_index(cf, int(cf[3])), x)
    post = np.empty(n + 4)
    status = STEPS_DONE
    for j in range(steps):
        k = k0 + j
        row = constraint_index(cf, k)
        which, t_e, x_e, buf, ns = swing(P, row, k, t, x, t_max, fx0, fy0, rtol, atol, dt,
                                         buf, ns)
        if which == END_FAILED:
            status = INTEGRATION_FAILED
            break
        t, x = t_e, x_e.copy()
        if which == END_TIME:
            status = TIME_LIMIT
            break
        buf, ns = _add_sample(buf, ns, t, k, fx0, fy0, P, row, x)
        if which == FALL:
            status = FELL
            break
        if which == LIFT:
            status = LIFTED_OFF
            break
        if which == BACKWARDS:
            status = WALKED_BACKWARDS
            break
        if which == SCUFF:
            status = TRIPPED_INSIDE
            break
        fx, fy, _vx, _vy = swing_foot(mp, fx0, fy0, x)
        gap = fy - contact_height(tr, fx)
        if abs(gap) > 1e-7 * mp[LEG]:
            status = TRIPPED
            break
        if not landable(tr, fx):
            status = FORBIDDEN_FOOTHOLD
            break
        nx, ny = normal(tr, fx)
        tx, ty = normal(tr, fx0)
        valid = impact(mp, x, nx, ny, tx, ty, post)
        fy_new = contact_height(tr, fx)
        rec[j, 0], rec[j, 1], rec[j, 2], rec[j, 3], rec[j, 4] = t, fx0, fy0, fx, fy_new
        rec[j, 5:5 + n] = x
        rec[j, 5 + n:7 + 2 * n] = post[:n + 2]
        if not valid:
            status = INVALID_IMPACT
            break
        x[:] = post[:n]
        fx0, fy0 = fx, fy_new
        buf, ns = _add_sample(buf, ns, t, k + 1, fx0, fy0, P, row, x)
    return status, t, x, np.array([fx0, fy0]), rec, buf[:ns].copy()
