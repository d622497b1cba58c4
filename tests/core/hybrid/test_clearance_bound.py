"""The clearance bound that lets the event locator skip its probes of a step.

The bound is a proof that the swing foot stays above the ground on the whole step of the
interpolant, so every test here checks it against an independent look at that same
interpolant: dense samples of the clearance (the quantity the bound is about) and the
probing search itself (``kernel._ahead_minimum``, which the bound replaces where it
holds). A skip taken where a sample sees the foot below the ground would be a missed
foot strike.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from gaitcore import CompassGait, Flat, GuardRule, Slope, from_drake
from gaitcore.hybrid import kernel
from gaitcore.hybrid.clearance_bound import (
    clear_of_ground,
    curvature_bound,
    lower_bound,
    power_basis,
    slope_bounds,
)
from gaitcore.hybrid.compiled import problem
from gaitcore.hybrid.events_kernel import (
    BEHIND,
    CLEARANCE,
    CLEARANCE_RATE,
    GUARD,
    N_SLOTS,
    all_events,
    event,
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

MODEL = CompassGait.goswami()
#: Samples of the clearance on one step: the bound's lower estimate must not exceed
#: any of them (a sample only sees a point, the bound covers the whole step).
SAMPLES = 401


def test_the_power_basis_is_the_interpolant():
    """The coefficients in powers of s reproduce ``evaluate`` (to rounding, 1e-13 of
    coefficients of order one)."""
    rng = np.random.default_rng(3)
    F, y0 = rng.normal(size=(N_POWER, 3)), rng.normal(size=3)
    a, out = np.empty(N_POWER + 1), np.empty(3)
    for s in np.linspace(-0.2, 1.2, 15):
        evaluate(F, y0, 0.0, 1.0, s, out)
        for i in range(3):
            power_basis(F, i, a)
            assert abs(np.polyval(a[::-1], s) + y0[i] - out[i]) < 1e-13


def test_the_slope_bounds_bound_the_derivatives_on_the_unit_interval():
    rng = np.random.default_rng(4)
    s = np.linspace(0.0, 1.0, 2001)
    for _ in range(50):
        a = rng.normal(size=N_POWER + 1) * rng.uniform(0.01, 10.0)
        d1, d2 = slope_bounds(a)
        p = np.polynomial.Polynomial(a)
        assert np.max(np.abs(p.deriv(1)(s))) <= d1 * (1 + 1e-12)
        assert np.max(np.abs(p.deriv(2)(s))) <= d2 * (1 + 1e-12)


def test_the_lower_bound_lies_below_every_function_it_covers():
    """Random quartics with their own ``sup |c″|``: the bound never exceeds their
    least value on [0, 1] (sampled); on the parabolas that realise it, it is tight."""
    rng = np.random.default_rng(5)
    s = np.linspace(0.0, 1.0, 4001)
    for _ in range(500):
        c = np.polynomial.Polynomial(rng.normal(size=5) * rng.uniform(0.001, 1.0, 5))
        m = float(np.max(np.abs(c.deriv(2)(s)))) * (1 + 1e-9)
        d = c.deriv(1)
        low = lower_bound(c(0.0), d(0.0), c(1.0), d(1.0), m)
        assert low <= np.min(c(s)) + 1e-12
    # c = 0.01 − 0.05 s (1 − s): both ends 1 cm clear, 2.5 mm under the ground mid-step.
    assert lower_bound(0.01, -0.05, 0.01, 0.05, 0.1) <= 0.01 - 0.0125
    # c = 0.01 + 0.05 s (1 − s), c″ = −M: its least value, the ends', is the bound.
    assert lower_bound(0.01, 0.05, 0.01, -0.05, 0.1) == 0.01
    # c = 0.02 − 0.05 s²: falling, the envelope's least value is c(1) = −0.03.
    assert lower_bound(0.02, 0.0, -0.03, -0.1, 0.1) == pytest.approx(-0.03, abs=1e-15)
    # No bound of the curvature (piecewise terrain): nothing is proved.
    assert lower_bound(0.5, 0.0, 0.5, 0.0, math.inf) == -math.inf
    assert lower_bound(0.5, 0.0, 0.5, 0.0, math.nan) == -math.inf


def _swings(P, x0, fx0, fy0, rtol, atol, t_max=3.0):
    """Every accepted DOP853 step of one swing from ``x0``, integrated as the kernel
    does (``step``, ``dense``, ``all_events``) with no event stopping it before the
    guard falls below zero ahead of the line or ``t_max``: ``(t, h, y, F, g_old, g_new)``."""
    mp, cf, tr, rule = P
    n = x0.size
    K, F, work = np.empty((N_EXTENDED, n)), np.empty((N_POWER, n)), np.empty((2, n))
    f, y_new, y = np.empty(n), np.empty(n), x0.copy()
    g_old, g_new = np.empty(N_SLOTS), np.empty(N_SLOTS)
    t = 0.0
    field(mp, cf, 0, t, y, f)
    h_abs = initial_step(mp, cf, 0, t, y, f, t_max, rtol, atol)
    all_events(mp, cf, 0, tr, rule, fx0, fy0, y, g_old)
    while t < t_max:
        ok, t_new, h_abs = step(mp, cf, 0, t, y, f, h_abs, t_max, rtol, atol, K, y_new, work)
        assert ok
        h = t_new - t
        all_events(mp, cf, 0, tr, rule, fx0, fy0, y_new, g_new)
        dense(mp, cf, 0, t, y, y_new, h, K, F, work)
        yield t, h, y.copy(), F.copy(), g_old.copy(), g_new.copy()
        if g_new[GUARD] <= 0.0 or not np.isfinite(g_new).all():
            return
        t, y[:] = t_new, y_new
        f[:] = K[N_STAGES]
        g_old[:] = g_new


def _clearance_samples(P, fx0, fy0, t, h, y, F):
    mp, cf, tr, rule = P
    out, xs = np.empty(SAMPLES), np.empty(y.size)
    for i, ti in enumerate(np.linspace(t, t + h, SAMPLES)):
        evaluate(F, y, t, h, ti, xs)
        out[i] = event(mp, cf, 0, tr, rule, CLEARANCE, fx0, fy0, xs)
    return out


@pytest.mark.parametrize("terrain", [Flat(), Slope(0.0525)], ids=["flat", "slope"])
def test_a_skip_is_taken_only_where_the_probes_find_nothing(terrain):
    """Grazing walks (the family of ``test_no_foot_strike_is_missed_on_grazing_walks``,
    loose rtol 1e-6: long steps) and the passive cycle at rtol 1e-10, every step of the
    swing checked, whether or not the kernel would ask: where the bound says the step is
    clear, the sampled clearance is positive and the kernel's own probing search
    (``_ahead_minimum`` over the whole step) finds no point below the ground. And the
    same steps lowered onto the ground (the clearance shifted down so that its sampled
    minimum lies 1e-9 m under the surface while both ends stay above it: a strike hidden
    inside the step) are never skipped. Counts make sure both kinds occur."""
    P = problem(MODEL, terrain, None, GuardRule())
    mp, cf, tr, rule = P
    rng = np.random.default_rng(21)
    starts = [np.array([-0.2, 0.3, 1.0, 0.4]) + rng.uniform([-0.1, -0.1, -0.3, -1.5],
                                                            [0.1, 0.1, 0.5, 1.5])
              for _ in range(25)]
    runs = [(from_drake(x), 1e-6, 1e-8) for x in starts]
    runs.append((from_drake([-0.21877462, 0.32377462, 1.09286681, 0.37613459]), 1e-10, 1e-12))
    skipped = refused = 0
    buf = np.empty(4)
    for (q0, dq0), rtol, atol in runs:
        x0 = np.concatenate([q0, dq0])
        for t, h, y, F, g_old, g_new in _swings(P, x0, 0.0, 0.0, rtol, atol):
            c = _clearance_samples(P, 0.0, 0.0, t, h, y, F)
            args = (g_old[CLEARANCE_RATE], g_new[CLEARANCE], g_new[CLEARANCE_RATE])
            if clear_of_ground(mp, tr, F, h, 0.0, 0.0, g_old[CLEARANCE], *args):
                skipped += 1
                assert c.min() > 0.0, "a skip where the foot is below the ground"
                if g_old[BEHIND] <= 0.0 or g_new[BEHIND] <= 0.0:
                    found = kernel._ahead_minimum(mp, cf, 0, tr, rule, 0.0, 0.0, F, y, t,
                                                  h, t + h, buf)
                    assert found == math.inf, "the probes found what the bound excluded"
            inner = c[1:-1].min()
            shift = -inner - 1e-9
            ends = g_old[CLEARANCE] + shift, g_new[CLEARANCE] + shift
            if min(ends) > 0.0:
                refused += 1
                assert not clear_of_ground(mp, tr, F, h, 0.0, 0.0, ends[0],
                                           g_old[CLEARANCE_RATE], ends[1],
                                           g_new[CLEARANCE_RATE]), "a hidden strike skipped"
    # Observed: 40 skips and 15 lowered steps refused (flat ground); both must occur.
    assert skipped >= 20 and refused >= 10, (skipped, refused)


def test_the_curvature_bound_covers_the_sampled_curvature():
    """``M`` against the clearance's second difference on the interpolant (in units of
    the step, s ∈ [0, 1]); and no bound (inf) on piecewise terrain."""
    from gaitcore import Blocks

    P = problem(MODEL, Slope(0.0525), None, GuardRule())
    x0 = np.concatenate(from_drake([-0.21877462, 0.32377462, 1.09286681, 0.37613459]))
    worst = 0.0
    for t, h, y, F, _g0, _g1 in _swings(P, x0, 0.0, 0.0, 1e-10, 1e-12):
        c = _clearance_samples(P, 0.0, 0.0, t, h, y, F)
        ds = 1.0 / (SAMPLES - 1)
        second = np.abs(np.diff(c, 2)) / ds ** 2
        m = curvature_bound(P[0], P[2], F)
        assert np.all(second <= m * (1 + 1e-6) + 1e-9)
        worst = max(worst, second.max() / m)
    assert worst > 0.05, "the bound is so loose that it proves little"
    blocks = problem(MODEL, Blocks([-5.0, 0.3, 10.0], [0.0, 0.01]), None, GuardRule())
    assert curvature_bound(blocks[0], blocks[2], F) == math.inf
    assert not clear_of_ground(blocks[0], blocks[2], F, 0.05, 0.0, 0.0, 0.5, 0.0, 0.5, 0.0)
