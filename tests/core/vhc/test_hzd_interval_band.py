"""A general walker's pointwise feasible band (docs/theory.md §9.3, §13.4) against every
limit evaluated directly from the equations of motion, and against the admissible interval
it implies.

The direct check does not use the zero dynamics' affine coefficients: at each θ and speed
``Z`` it solves ``M (Φ'' Z + Φ' θ̈) + h(Φ, Φ' √Z) = B u`` for ``(θ̈, u)`` (n equations, n
unknowns) and takes the ground reaction from the walker's forward dynamics under that ``u``.
"""

import numpy as np
import pytest

from gaitcore import hzd_feasible_band, walker_preset
from gaitcore.vhc.gait_design import constraint_from_design, initial_design
from gaitcore.vhc.hzd import hybrid_zero_dynamics
from gaitcore.vhc.hzd_interval import hzd_admissible_interval

#: Limits that bind on RABBIT's initial design: the hips' torque and the normal force
#: above, an interval of entry speeds left.
LIMITS = {"torque_limits": np.full(4, 60.0), "min_normal_force": 50.0, "mu": 0.3}
#: Less friction: at some θ it needs a speed (the band's lower edge above Z > 0's), more
#: than the torque allows elsewhere, so no entry speed is admissible.
SLIPPERY = {**LIMITS, "mu": 0.2}


@pytest.fixture(scope="module")
def zd():
    walker = walker_preset("rabbit")
    x, c = initial_design(walker, 0.3, 5)
    return hybrid_zero_dynamics(walker, constraint_from_design(walker, x, c, 5), num=201)


def direct(zd, z):
    """Every motor's torque ``(S, N, m)`` and the reaction ``(F_n, F_t)`` ``(S, N)`` at the
    speeds ``z`` ``(S, 1)`` on the grid, from the equations of motion."""
    walker = zd.walker
    q, dq, ddq = zd.constraint.curve(zd.theta)
    shape = (z.shape[0], *q.shape)
    q_s = np.broadcast_to(q, shape)
    rate = dq * np.sqrt(z)[..., None]  # q̇ = Φ' θ̇
    m = walker.mass_matrix(q_s)
    a = np.concatenate([(m @ dq[..., None]), -np.broadcast_to(walker.B, (*shape[:2],
                                                                         *walker.B.shape))],
                       axis=-1)
    rhs = -(m @ ddq[..., None])[..., 0] * z[..., None] - walker.bias(q_s, rate)
    u = np.linalg.solve(a, rhs[..., None])[..., 0][..., 1:]
    f = walker.stance_force(q_s, rate, u)  # world frame; flat ground: (F_t, F_n)
    return u, f[..., 1], f[..., 0]


def test_the_direct_check_agrees_with_the_affine_coefficients(zd):
    z = np.array([[0.5], [2.0]])
    u, fn, ft = direct(zd, z)
    fn_zd, ft_zd = zd.reaction(z)
    # Two routes to the same linear algebra: rounding only (1e-11 of the largest value).
    np.testing.assert_allclose(u, zd.torque(z * np.ones_like(zd.theta)), rtol=0,
                               atol=1e-11 * np.abs(u).max())
    np.testing.assert_allclose(fn, fn_zd, rtol=0, atol=1e-11 * np.abs(fn).max())
    np.testing.assert_allclose(ft, ft_zd, rtol=0, atol=1e-11 * np.abs(fn).max())


@pytest.mark.parametrize("limits", [LIMITS, SLIPPERY], ids=["mu=0.3", "mu=0.2"])
def test_a_speed_is_in_the_band_exactly_where_every_limit_holds(zd, limits):
    lo, hi = hzd_feasible_band(zd, **limits)
    top = np.max(np.where(np.isfinite(hi), hi, lo))
    z = np.linspace(0.0, 1.5 * top, 400)[:, None]
    u, fn, ft = direct(zd, z)
    holds = ((z > 0.0) & np.all(np.abs(u) <= limits["torque_limits"], axis=-1)
             & (fn >= limits["min_normal_force"]) & (np.abs(ft) <= limits["mu"] * fn))
    inside = (z >= lo) & (z <= hi)
    # Equal but for speeds within rounding of an edge (1e-9 relative: the edge is −q_0/q_Z).
    edge = np.isclose(z, lo, rtol=1e-9, atol=1e-12) | np.isclose(z, hi, rtol=1e-9, atol=1e-12)
    assert np.array_equal(holds | edge, inside | edge)
    assert inside.any() and (~inside).any()  # the test sees both sides
    assert np.all(np.isfinite(hi))  # something bounds Z above everywhere
    if limits is SLIPPERY:  # friction bounds Z below somewhere, not only Z > 0
        assert np.any(lo > 0.0)
        assert not hzd_admissible_interval(zd, **limits).feasible


def test_the_admissible_entry_speeds_are_the_curves_that_stay_in_the_band(zd):
    lo, hi = hzd_feasible_band(zd, **LIMITS)
    iv = hzd_admissible_interval(zd, **LIMITS)
    assert iv.feasible
    for z0 in np.linspace(iv.z_lo, iv.z_hi, 9)[1:-1]:
        curve = zd.speed_squared(z0)
        assert np.all((curve >= lo) & (curve <= hi)), z0
    # The interval's ends are where a curve first touches the band (grid values: exact).
    for z0 in (iv.z_lo * (1 - 1e-9), iv.z_hi * (1 + 1e-9)):
        curve = zd.speed_squared(z0)
        assert not np.all((curve >= lo) & (curve <= hi)), z0


def test_the_default_band_is_the_walkers_own_torque_limits_and_the_foot_down(zd):
    lo, hi = hzd_feasible_band(zd)
    own = hzd_feasible_band(zd, torque_limits=zd.walker.torque_limits, min_normal_force=0.0)
    assert np.array_equal(lo, own[0]) and np.array_equal(hi, own[1])
    none = hzd_feasible_band(zd, torque_limits=np.full(4, np.inf), min_normal_force=None)
    assert np.all(none[0] == 0.0) and np.all(np.isinf(none[1]))  # Z > 0 alone


def test_bad_limits_are_refused_naming_them(zd):
    with pytest.raises(ValueError, match="torque_limits must be 4 numbers"):
        hzd_feasible_band(zd, torque_limits=np.full(3, 10.0))
    with pytest.raises(ValueError, match="mu must be"):
        hzd_feasible_band(zd, mu=-1.0)
