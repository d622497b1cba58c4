"""Admissible-interval edges, impact invariance and the optimiser, checked independently.

RABBIT's gait at 0.75 m/s (μ = 0.6, 0.1 m clearance, |u| ≤ 150 N·m) is found once per
module; every check re-evaluates it on a fresh 1001-point closed form or in the full
simulation (:mod:`tests.core.vhc.hzd_walk`), not with the optimiser's own numbers.
"""

import numpy as np
import pytest

from gaitcore import simulate
from gaitcore.model.presets import walker_preset
from gaitcore.vhc.hzd import hybrid_zero_dynamics, step_length
from gaitcore.vhc.hzd_controller import HZDController
from gaitcore.vhc.hzd_interval import hzd_admissible_interval, swing_clearance
from gaitcore.vhc.invariance import hzd_fixed_point, hzd_impact_factor, invariance_defect
from gaitcore.vhc.optimize import GaitLimits, OptimizeStatus, optimize_gait
from tests.core.vhc.hzd_walk import ground_force, walk

LIMITS = GaitLimits(mu=0.6, min_clearance=0.1, torque_limits=150.0)


@pytest.fixture(scope="module")
def rabbit_gait():
    walker = walker_preset("rabbit")
    return walker, optimize_gait(walker, speed=0.75, limits=LIMITS)


def worst(walker, vc, z0, limits):
    """Largest simulated violation of each limit over one step from ``Z⁺ = z0`` (no
    saturation), scaled like the interval's rows; and the walk's status."""
    ctrl = HZDController(walker, vc, kp=2500.0, kd=100.0, u_max=np.inf)
    q0, dq0 = vc.state(vc.theta_plus, np.sqrt(z0))
    steps, status = walk(walker, ctrl, q0, dq0, 1, dense=True)
    out = {"torque": -np.inf, "normal_force": -np.inf, "friction": -np.inf}
    n = walker.n
    for sol in steps[0].samples if steps else ():
        for t in np.linspace(sol.t[0], sol.t[-1], 4001)[:-1]:
            x = sol.sol(t)
            u = ctrl(t, x[:n], x[n:])
            f = ground_force(walker, x[:n], x[n:], u)
            out["torque"] = max(out["torque"], np.max(np.abs(u)) - limits.torque_limits)
            out["normal_force"] = max(out["normal_force"], -f[1])
            out["friction"] = max(out["friction"], abs(f[0]) - limits.mu * f[1])
    return out, status


def test_optimal_gait_meets_every_constraint_when_re_evaluated(rabbit_gait):
    walker, gait = rabbit_gait
    assert gait.status is OptimizeStatus.OPTIMAL, gait.reason
    vc = gait.constraint
    zd = hybrid_zero_dynamics(walker, vc)
    fp = hzd_fixed_point(zd, hzd_impact_factor(walker, vc))
    assert fp.stable and fp.multiplier <= LIMITS.max_multiplier + 1e-6
    interval = hzd_admissible_interval(zd, torque_limits=np.full(4, 150.0), mu=0.6)
    # The optimiser's 61-point closed form against this 1001-point one: 1e-4 slack.
    assert interval.z_lo * (1 + LIMITS.margin - 1e-4) <= fp.z_star
    assert fp.z_star <= interval.z_hi * (1 - LIMITS.margin + 1e-4)
    assert abs(step_length(walker, vc) / fp.period - 0.75) <= 1e-4
    assert np.interp(0.5, (zd.theta - vc.theta_plus) / vc.span,
                     swing_clearance(zd)) >= 0.1 - 1e-4
    assert np.all(swing_clearance(zd)[1:-1] > 0.0)
    assert abs(walker.points_world(vc.end, ("swing_foot",))[0, 1]) <= 1e-6
    assert invariance_defect(walker, vc) < 1e-12
    assert gait.binding, "an optimum of a constrained problem has active constraints"


def test_optimal_gait_walks_fifty_steps_to_the_predicted_fixed_point(rabbit_gait):
    # Started on the manifold at Z*, the simulated pre-impact speed stays at the
    # predicted Z*⁻ = Z*/δ² (1e-6, the target; the integration gives ~1e-10).
    walker, gait = rabbit_gait
    vc = gait.constraint
    f = hzd_impact_factor(walker, vc)
    ctrl = HZDController(walker, vc, kp=2500.0, kd=100.0, u_max=150.0)
    q0, dq0 = vc.state(vc.theta_plus, np.sqrt(gait.z_star))
    steps, status = walk(walker, ctrl, q0, dq0, 50)
    assert status == "ok" and len(steps) == 50
    z_minus = np.array([float(vc.c @ s.dq_pre) ** 2 for s in steps])
    assert np.max(np.abs(z_minus - gait.z_star / f.delta**2)) <= 1e-6 * gait.z_star


def test_interval_edges_inside_walk_outside_break_the_named_limit(rabbit_gait):
    walker, gait = rabbit_gait
    vc = gait.constraint
    zd = hybrid_zero_dynamics(walker, vc)
    interval = hzd_admissible_interval(zd, torque_limits=np.full(4, 150.0), mu=0.6)
    assert interval.feasible
    name = interval.upper_limit.split(":")[0]
    assert name in ("torque", "normal_force", "friction"), interval.message
    inside, status = worst(walker, vc, 0.99 * interval.z_hi, LIMITS)
    assert status == "ok" and max(inside.values()) < 0.0
    outside, _ = worst(walker, vc, 1.01 * interval.z_hi, LIMITS)
    assert outside[name] > 0.0
    # Below the lower edge the named limit breaks too (or the walker cannot get over).
    low, status = worst(walker, vc, 0.99 * interval.z_lo, LIMITS)
    if interval.lower_limit == "positive_speed":
        assert status != "ok"
    else:
        assert low[interval.lower_limit.split(":")[0]] > 0.0
    inside, status = worst(walker, vc, 1.01 * interval.z_lo, LIMITS)
    assert status == "ok" and max(inside.values()) < 0.0


def test_perturbed_coefficient_reports_the_defect_and_leaves_the_manifold(rabbit_gait):
    walker, gait = rabbit_gait
    vc = gait.constraint
    a = np.array(vc.coefficients)
    a[2, 1] += 0.05  # one output's start slope no longer matches the impact
    spoiled = vc.with_coefficients(a)
    f = hzd_impact_factor(walker, spoiled)
    assert invariance_defect(walker, spoiled) > 1e-3
    ctrl = HZDController(walker, spoiled, kp=2500.0, kd=100.0)
    q0, dq0 = spoiled.state(spoiled.theta_plus, np.sqrt(gait.z_star))
    steps, status = walk(walker, ctrl, q0, dq0, 1)
    assert status == "ok"
    theta_dot = float(spoiled.c @ steps[0].dq_pre)
    # The post-impact velocity is the predicted q̇⁺ = Δ Φ'(θ⁻) θ̇⁻ (1e-8 of its size) ...
    assert np.allclose(steps[0].dq_post, f.post_velocity * theta_dot,
                       atol=1e-8 * np.abs(steps[0].dq_post).max())
    # ... off the manifold by the reported defect: ẏ⁺ = H₀ (defect) θ̇⁻ ≠ 0.
    _, dy = spoiled.output(steps[0].q_post, steps[0].dq_post)
    expected = (spoiled.H0 - np.outer(spoiled.desired(spoiled.theta_plus)[1], spoiled.c)
                ) @ f.defect * theta_dot
    assert np.allclose(dy, expected, atol=1e-8) and np.abs(dy).max() > 1e-2


def test_impossible_speed_names_the_constraint():
    walker = walker_preset("rabbit")
    gait = optimize_gait(walker, speed=5.0, limits=LIMITS, max_iter=60)
    assert gait.status is OptimizeStatus.INFEASIBLE and not gait.ok
    assert gait.constraint is None and gait.violations
    assert "cannot meet" in gait.reason
    assert any(k in gait.reason for k in gait.violations)


def test_bad_requests_raise_value_errors():
    walker = walker_preset("rabbit")
    for kw, field in ((dict(speed=-1.0), "speed"), (dict(step_length=np.nan), "step_length"),
                      (dict(cost="speed"), "cost"), (dict(degree=3), "degree")):
        with pytest.raises(ValueError, match=field):
            optimize_gait(walker, **kw)
    for kw, field in ((dict(mu=-0.1), "mu"), (dict(margin=0.7), "margin"),
                      (dict(max_multiplier=1.0), "max_multiplier")):
        with pytest.raises(ValueError, match=field):
            GaitLimits(**kw)


# -- the same checks through gaitcore.simulate, both engines ------------------------------
def simulate_gait(walker, vc, z0, steps, engine, u_max=None, **kw):
    ctrl = HZDController(walker, vc, kp=2500.0, kd=100.0, u_max=u_max)
    q0, dq0 = vc.state(vc.theta_plus, np.sqrt(z0))
    return simulate(walker, q0, dq0, controller=ctrl, steps=steps, engine=engine, **kw)


def simulated_worst(sim, vc, limits):
    """Largest sampled violation of each limit (the interval's rows) in a walk, over the
    samples inside a step (at the strike instant, past θ⁻, the outputs are held flat)."""
    inside = sim.q @ vc.c < vc.theta_minus - 1e-9
    u, f = sim.torques[inside], sim.ground_reaction[inside]
    return {"torque": float(np.max(np.abs(u)) - limits.torque_limits),
            "normal_force": float(np.max(-f[:, 1])),
            "friction": float(np.max(np.abs(f[:, 0]) - limits.mu * f[:, 1]))}


@pytest.mark.parametrize("engine", ["compiled", "scipy"])
def test_simulate_walks_the_optimal_gait_fifty_steps_to_its_fixed_point(rabbit_gait, engine):
    # simulate with the saturated controller from Z*: every pre-impact speed at the
    # predicted Z*⁻ = Z*/δ² within 1e-6 (the target), no limit broken.
    walker, gait = rabbit_gait
    vc = gait.constraint
    f = hzd_impact_factor(walker, vc)
    sim = simulate_gait(walker, vc, gait.z_star, 50, engine, u_max=150.0, sample_dt=0.02,
                        rtol=1e-12, atol=1e-12)
    assert sim.ok and len(sim.steps) == 50, sim.message
    z_minus = np.array([float(vc.c @ s.dq_pre) ** 2 for s in sim.steps])
    assert np.max(np.abs(z_minus - gait.z_star / f.delta**2)) <= 1e-6 * gait.z_star
    z_plus = float(vc.c @ sim.dq_final) ** 2
    assert abs(z_plus - gait.z_star) <= 1e-6 * gait.z_star
    assert max(simulated_worst(sim, vc, LIMITS).values()) < 0.0


@pytest.mark.parametrize("engine", ["compiled", "scipy"])
def test_simulate_interval_edges_inside_walk_outside_break_the_named_limit(rabbit_gait,
                                                                           engine):
    # Unsaturated controller, one step sampled every 0.5 ms. 1 % outside the upper edge
    # the named limit breaks; a normal force that would turn negative ends the walk as a
    # lift-off fall, the simulator's own check of that limit.
    walker, gait = rabbit_gait
    vc = gait.constraint
    interval = hzd_admissible_interval(hybrid_zero_dynamics(walker, vc),
                                       torque_limits=np.full(4, 150.0), mu=0.6)
    name = interval.upper_limit.split(":")[0]
    kw = dict(u_max=np.inf, sample_dt=5e-4, rtol=1e-12, atol=1e-12)
    for z0 in (0.99 * interval.z_hi, 1.01 * interval.z_lo):
        sim = simulate_gait(walker, vc, z0, 1, engine, **kw)
        assert sim.ok, sim.message
        assert max(simulated_worst(sim, vc, LIMITS).values()) < 0.0
    sim = simulate_gait(walker, vc, 1.01 * interval.z_hi, 1, engine, **kw)
    if name == "normal_force":
        assert sim.status.value == "fell" and "lifted off" in sim.message
    else:
        assert simulated_worst(sim, vc, LIMITS)[name] > 0.0


@pytest.mark.parametrize("engine", ["compiled", "scipy"])
def test_simulate_perturbed_coefficient_leaves_the_manifold_as_predicted(rabbit_gait,
                                                                         engine):
    walker, gait = rabbit_gait
    a = np.array(gait.constraint.coefficients)
    a[2, 1] += 0.05
    spoiled = gait.constraint.with_coefficients(a)
    f = hzd_impact_factor(walker, spoiled)
    sim = simulate_gait(walker, spoiled, gait.z_star, 1, engine, sample_dt=None,
                        rtol=1e-12, atol=1e-12)
    assert sim.ok, sim.message
    step = sim.steps[0]
    theta_dot = float(spoiled.c @ step.dq_pre)
    assert np.allclose(step.dq_post, f.post_velocity * theta_dot,
                       atol=1e-8 * np.abs(step.dq_post).max())
    _, dy = spoiled.output(step.q_post, step.dq_post)
    expected = (spoiled.H0 - np.outer(spoiled.desired(spoiled.theta_plus)[1], spoiled.c)
                ) @ f.defect * theta_dot
    assert np.allclose(dy, expected, atol=1e-8) and np.abs(dy).max() > 1e-2
    # The sampled outputs: zero through the swing, then y⁺ of the next step's constraint
    # (the position part of the defect is zero: only the velocity leaves the manifold).
    assert np.max(np.abs(sim.outputs)) <= 1e-8
