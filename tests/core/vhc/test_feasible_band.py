"""The pointwise feasible band (docs/theory.md §9.3) against the limits evaluated directly,
and against the admissible interval it implies."""

import numpy as np
import pytest

from gaitcore import CompassGait, admissible_interval, feasible_band, hzd_gait, zero_dynamics

LIMITS = {"u_max": 40.0, "min_normal_force": 5.0, "mu": 0.6}


@pytest.fixture(scope="module")
def zd():
    gait = hzd_gait("flat")
    return zero_dynamics(CompassGait.goswami(), gait.constraint, num=401)


def test_a_speed_is_in_the_band_exactly_where_every_limit_holds(zd):
    lo, hi = feasible_band(zd, **LIMITS)
    z = np.linspace(0.0, 3.0 * np.nanmax(np.where(np.isfinite(hi), hi, lo)), 400)[:, None]
    u = zd.torque(z)
    fn, ft = zd.reaction(z)
    holds = ((z > 0.0) & (np.abs(u) <= LIMITS["u_max"]) & (fn >= LIMITS["min_normal_force"])
             & (np.abs(ft) <= LIMITS["mu"] * fn))
    inside = (z >= lo) & (z <= hi)
    # Equal but for speeds within rounding of an edge (1e-9 relative: the edge is −Q_0/Q_Z).
    edge = np.isclose(z, lo, rtol=1e-9, atol=1e-12) | np.isclose(z, hi, rtol=1e-9, atol=1e-12)
    assert np.array_equal(holds | edge, inside | edge)
    assert inside.any() and (~inside).any()  # the test sees both sides


def test_the_admissible_entry_speeds_are_the_curves_that_stay_in_the_band(zd):
    lo, hi = feasible_band(zd, **LIMITS)
    iv = admissible_interval(zd, **LIMITS)
    assert iv.feasible
    top = iv.z_hi if np.isfinite(iv.z_hi) else 2.0 * iv.z_lo
    for z0 in np.linspace(iv.z_lo, top, 9)[1:-1]:
        curve = zd.speed_squared(z0)
        assert np.all((curve >= lo) & (curve <= hi)), z0
    below = zd.speed_squared(0.9 * iv.z_lo)  # 10 % out: well past the grid's refinement
    assert not np.all((below >= lo) & (below <= hi))


def test_without_limits_the_band_is_positive_speed_only(zd):
    lo, hi = feasible_band(zd)
    assert np.all(lo == 0.0) and np.all(np.isinf(hi))


def test_the_resolved_forces_are_the_reaction(zd):
    fz, f0 = zd.resolved_forces()
    fn, ft = zd.reaction(1.3)
    np.testing.assert_array_equal(fz[0] * 1.3 + f0[0], fn)
    np.testing.assert_array_equal(fz[1] * 1.3 + f0[1], ft)
    # On flat ground the normal is world y and the tangent world x: the world force itself.
    np.testing.assert_allclose(fz.T, zd.force_z[:, ::-1], rtol=0, atol=1e-12)
