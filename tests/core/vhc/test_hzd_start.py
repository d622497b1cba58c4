"""``on_constraint_state`` for any walker's outputs: the start of a gait's step on its
orbit, checked against the full hybrid simulation (an independent computation: the
closed-form Z* vs. the simulated step's post-impact phase rate)."""

import numpy as np
import pytest

from gaitcore import (
    CompassGait,
    HZDController,
    as_walker,
    from_compass_constraint,
    hybrid_zero_dynamics,
    hzd_fixed_point,
    hzd_gait,
    hzd_impact_factor,
    on_constraint_state,
    optimize_gait,
    simulate,
    walker_preset,
)
from gaitcore.vhc.optimize import GaitLimits


@pytest.fixture(scope="module")
def torso_gait():
    walker = walker_preset("three_link")
    vc = optimize_gait(walker, speed=0.5, limits=GaitLimits(swing_path=False)).constraint
    assert vc is not None
    return walker, vc


def test_the_start_lies_on_the_manifold_at_the_fixed_point(torso_gait):
    walker, vc = torso_gait
    q, dq = on_constraint_state(walker, vc)
    z_star = hzd_fixed_point(hybrid_zero_dynamics(walker, vc),
                             hzd_impact_factor(walker, vc)).z_star
    y, dy = vc.output(q, dq)
    # q = Φ(θ⁺), q̇ = Φ'(θ⁺) √Z*: the outputs vanish to round-off of H⁻¹ (1e-12).
    assert np.max(np.abs(y)) < 1e-12 and np.max(np.abs(dy)) < 1e-12
    assert abs(vc.phase(q) - vc.theta_plus) < 1e-12
    assert abs(vc.phase(dq) ** 2 - z_star) <= 1e-12 * z_star
    q5, dq5 = on_constraint_state(walker, vc, vc, z0=5.0)
    assert abs(vc.phase(dq5) ** 2 - 5.0) < 1e-12 and np.allclose(q5, q, atol=1e-15)


def test_a_step_from_it_returns_to_it():
    """The compass gait's 'flat' gait as outputs: one simulated step from the start at Z*
    lands at Z* again (rtol 1e-10 integration: 1e-7 relative on θ̇⁺², with margin)."""
    walker = as_walker(CompassGait.goswami())
    vc = from_compass_constraint(hzd_gait("flat").constraint)
    q0, dq0 = on_constraint_state(walker, vc)
    sim = simulate(walker, q0, dq0, steps=1,
                   controller=HZDController(walker, vc, kp=2500.0, kd=100.0))
    assert sim.ok, sim.message
    assert vc.phase(sim.dq_final) ** 2 == pytest.approx(vc.phase(dq0) ** 2, rel=1e-7)
    # The compass gait's own closed form gives the same start: the two-link outputs are
    # the same curve (from_compass_constraint), the same δ and Z* (grid quadrature: 1e-9).
    q_c, dq_c = on_constraint_state(CompassGait.goswami(), hzd_gait("flat").constraint)
    np.testing.assert_allclose(q0, q_c, atol=1e-12)
    np.testing.assert_allclose(dq0, dq_c, rtol=1e-9)


def test_mixed_kinds_and_bad_limits_are_value_errors(torso_gait):
    walker, vc = torso_gait
    with pytest.raises(ValueError, match="next_constraint must be a VirtualConstraint"):
        on_constraint_state(walker, vc, hzd_gait("flat").constraint)
    with pytest.raises(ValueError, match="needs a CompassGait"):
        on_constraint_state(walker, hzd_gait("flat").constraint)
    with pytest.raises(ValueError, match="z0 must be a finite number"):
        on_constraint_state(walker, vc, z0=-1.0)
    with pytest.raises(ValueError, match=r"u_max must be > 0 \(one number or 2\)"):
        HZDController(walker, vc, u_max=[1.0, 2.0, 3.0])
