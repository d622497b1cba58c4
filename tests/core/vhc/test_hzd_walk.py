"""The closed-form hybrid zero dynamics against the full hybrid simulation (docs/theory.md §13).

Walkers: the three-link torso walker and RABBIT, on gaits found by :func:`optimize_gait`
and on variants of them (an inner Bézier column moved, the constraint made invariant
again). The controller starts on the manifold, so the state stays on it to the
integrator's accuracy (DOP853 at rtol = atol = 1e-12: ~1e-11 on Z); the closed form's
sixth-order quadrature on 1001 points is ~1e-13. Hence 1e-8 on Z⁻, step times and the
δ-predicted sequence, with three orders of magnitude to spare.

The torso walker's straight legs pass the stance foot at ground level, so its walks
strike at the phase ``θ⁻`` (where the foot is on the ground on the manifold); RABBIT's
strike where the swing foot comes down ahead of the stance foot.
"""

import numpy as np
import pytest

from gaitcore import GuardRule, simulate
from gaitcore.model.presets import walker_preset
from gaitcore.vhc.hzd import hybrid_zero_dynamics
from gaitcore.vhc.hzd_controller import HZDController
from gaitcore.vhc.impact_factor import predict_steps
from gaitcore.vhc.invariance import hzd_fixed_point, hzd_impact_factor, make_invariant
from gaitcore.vhc.optimize import GaitLimits, optimize_gait
from tests.core.vhc.hzd_walk import ground_force, walk

RABBIT_LIMITS = GaitLimits(mu=0.6, min_clearance=0.1, torque_limits=150.0)


@pytest.fixture(scope="module")
def gaits():
    torso = walker_preset("three_link")
    rabbit = walker_preset("rabbit")
    out = {"three_link": (torso, optimize_gait(torso, speed=0.5, limits=GaitLimits(
        swing_path=False)).constraint),
           "rabbit": (rabbit, optimize_gait(rabbit, speed=0.75,
                                            limits=RABBIT_LIMITS).constraint)}
    assert all(vc is not None for _, vc in out.values())
    return out


def variants(walker, vc):
    """The optimal constraint and two invariant variants with a moved inner column."""
    out = [vc]
    for shift in (0.03, -0.03):
        a = np.array(vc.coefficients)
        a[0, 2] += shift
        out.append(make_invariant(walker, vc.with_coefficients(a)))
    return out


def run(walker, vc, z0, steps, **kw):
    guard = (vc.c, vc.theta_minus) if walker.name == "three_link" else None
    ctrl = HZDController(walker, vc, kp=2500.0, kd=100.0)
    q0, dq0 = vc.state(vc.theta_plus, np.sqrt(z0))
    return walk(walker, ctrl, q0, dq0, steps, phase_guard=guard, **kw), ctrl


@pytest.mark.parametrize("name", ["three_link", "rabbit"])
@pytest.mark.parametrize("which", [0, 1, 2])
def test_one_step_speed_and_time_match_the_closed_form(gaits, name, which):
    walker, base = gaits[name]
    vc = variants(walker, base)[which]
    zd = hybrid_zero_dynamics(walker, vc)
    z0 = 1.3 * hzd_fixed_point(hybrid_zero_dynamics(walker, base),
                               hzd_impact_factor(walker, base)).z_star
    assert zd.min_entry_speed < z0
    (steps, status), _ = run(walker, vc, z0, 1)
    assert status == "ok"
    z_minus = float(vc.c @ steps[0].dq_pre) ** 2
    assert abs(z_minus - zd.end_speed_squared(z0)) <= 1e-8 * z_minus
    assert abs(steps[0].duration - zd.step_time(z0)) <= 1e-8
    assert abs(vc.c @ steps[0].q_pre - vc.theta_minus) <= 1e-8


@pytest.mark.parametrize("name", ["three_link", "rabbit"])
def test_ten_steps_follow_the_restricted_map(gaits, name):
    walker, vc = gaits[name]
    zd, f = hybrid_zero_dynamics(walker, vc), hzd_impact_factor(walker, vc)
    z0 = 1.3 * hzd_fixed_point(zd, f).z_star
    (steps, status), _ = run(walker, vc, z0, 10)
    assert status == "ok" and len(steps) == 10
    pred = predict_steps([(zd, f.delta)] * 10, z0)
    z_sim = np.array([float(vc.c @ s.dq_pre) ** 2 for s in steps])
    assert np.max(np.abs(z_sim - pred.z_minus) / pred.z_minus) <= 1e-8
    t_pred = zd.step_time(pred.z_plus[:10])
    assert np.max(np.abs([s.duration for s in steps] - t_pred)) <= 1e-8


@pytest.mark.parametrize("name", ["three_link", "rabbit"])
def test_torques_and_ground_reaction_match_the_closed_form(gaits, name):
    # The closed form is tabulated on a fine grid and interpolated linearly at the
    # simulated phases: interpolation error ~h²|f''|/8 ≈ 1e-7 of the scale at 20001
    # points, so 1e-5 relative to each quantity's range.
    walker, vc = gaits[name]
    zd = hybrid_zero_dynamics(walker, vc, num=20001)
    z0 = hzd_fixed_point(zd, hzd_impact_factor(walker, vc)).z_star
    (steps, status), ctrl = run(walker, vc, z0, 1, dense=True)
    assert status == "ok"
    n = walker.n
    for sol in steps[0].samples:
        for t in np.linspace(sol.t[0], sol.t[-1], 40):
            x = sol.sol(t)
            theta, z = vc.c @ x[:n], float(vc.c @ x[n:]) ** 2
            if theta >= vc.theta_minus - 1e-9:
                continue  # the strike instant: past θ⁻ the outputs are held flat
            u_sim = ctrl(t, x[:n], x[n:])
            u_cf = [np.interp(theta, zd.theta, zd.torque_z[:, j]) * z
                    + np.interp(theta, zd.theta, zd.torque_0[:, j]) for j in range(len(u_sim))]
            scale = np.abs(zd.torque(zd.speed_squared(z0))).max()
            assert np.max(np.abs(u_sim - u_cf)) <= 1e-5 * scale
            f_sim = ground_force(walker, x[:n], x[n:], u_sim)
            fn, ft = (np.interp(theta, zd.theta, v) for v in zd.reaction(zd.speed_squared(z0)))
            weight = walker.total_mass * walker.gravity
            assert abs(f_sim[1] - fn) <= 1e-5 * weight
            assert abs(f_sim[0] - ft) <= 1e-5 * weight


# -- the same checks through gaitcore.simulate, both engines ------------------------------
#: The torso walker's straight legs dip ≤ 0.4 mm below the ground just past the stance
#: foot (its gait has no clearance constraint), so its guard line sits 0.15 m ahead.
RULES = {"three_link": GuardRule(min_step_length=0.15), "rabbit": GuardRule()}


def run_simulate(walker, vc, z0, steps, engine, **kw):
    ctrl = HZDController(walker, vc, kp=2500.0, kd=100.0)
    q0, dq0 = vc.state(vc.theta_plus, np.sqrt(z0))
    sim = simulate(walker, q0, dq0, controller=ctrl, steps=steps, rule=RULES[walker.name],
                   engine=engine, rtol=1e-12, atol=1e-12, **kw)
    return sim, ctrl


@pytest.mark.parametrize("engine", ["compiled", "scipy"])
@pytest.mark.parametrize("name", ["three_link", "rabbit"])
@pytest.mark.parametrize("which", [0, 1, 2])
def test_simulate_one_step_matches_the_closed_form(gaits, name, which, engine):
    walker, base = gaits[name]
    vc = variants(walker, base)[which]
    zd = hybrid_zero_dynamics(walker, vc)
    z0 = 1.3 * hzd_fixed_point(hybrid_zero_dynamics(walker, base),
                               hzd_impact_factor(walker, base)).z_star
    sim, _ = run_simulate(walker, vc, z0, 1, engine, sample_dt=None)
    assert sim.ok, sim.message
    z_minus = float(vc.c @ sim.steps[0].dq_pre) ** 2
    assert abs(z_minus - zd.end_speed_squared(z0)) <= 1e-8 * z_minus
    assert abs(sim.steps[0].duration - zd.step_time(z0)) <= 1e-8
    assert abs(vc.c @ sim.steps[0].q_pre - vc.theta_minus) <= 1e-8


@pytest.mark.parametrize("engine", ["compiled", "scipy"])
@pytest.mark.parametrize("name", ["three_link", "rabbit"])
def test_simulate_ten_steps_follow_the_restricted_map_and_the_reference(gaits, name, engine):
    walker, vc = gaits[name]
    zd, f = hybrid_zero_dynamics(walker, vc), hzd_impact_factor(walker, vc)
    z0 = 1.3 * hzd_fixed_point(zd, f).z_star
    sim, _ = run_simulate(walker, vc, z0, 10, engine, sample_dt=0.01)
    assert sim.ok and len(sim.steps) == 10, sim.message
    pred = predict_steps([(zd, f.delta)] * 10, z0)
    z_sim = np.array([float(vc.c @ s.dq_pre) ** 2 for s in sim.steps])
    assert np.max(np.abs(z_sim - pred.z_minus) / pred.z_minus) <= 1e-8
    assert np.max(np.abs([s.duration for s in sim.steps] - zd.step_time(pred.z_plus[:10]))
                  ) <= 1e-8
    # The independent reference walk (its own events and loop) gives the same strikes.
    (ref, status), _ = run(walker, vc, z0, 10)
    assert status == "ok"
    for a, b in zip(sim.steps, ref, strict=True):
        np.testing.assert_allclose(a.q_pre, b.q_pre, rtol=0, atol=1e-8)
        np.testing.assert_allclose(a.dq_pre, b.dq_pre, rtol=0, atol=1e-8)
        np.testing.assert_allclose(a.dq_post, b.dq_post, rtol=0, atol=1e-8)
    # On an impact-invariant gait started on the manifold the outputs stay at zero
    # (the controller's PD gains hold the integration error: 1e-8).
    assert sim.outputs.shape == (sim.t.size, len(walker.actuated))
    assert np.max(np.abs(sim.outputs)) <= 1e-8


@pytest.mark.parametrize("engine", ["compiled", "scipy"])
@pytest.mark.parametrize("name", ["three_link", "rabbit"])
def test_simulated_torques_and_ground_reaction_match_the_closed_form(gaits, name, engine):
    # As test_torques_and_ground_reaction_match_the_closed_form, on simulate's samples:
    # linear interpolation of a 20001-point closed form, 1e-5 of each quantity's scale.
    walker, vc = gaits[name]
    zd = hybrid_zero_dynamics(walker, vc, num=20001)
    z0 = hzd_fixed_point(zd, hzd_impact_factor(walker, vc)).z_star
    sim, _ = run_simulate(walker, vc, z0, 1, engine, sample_dt=0.005)
    assert sim.ok, sim.message
    theta = sim.q @ vc.c
    z = (sim.dq @ vc.c) ** 2
    keep = (sim.step == 0) & (theta < vc.theta_minus - 1e-9)
    assert keep.sum() > 50
    scale = np.abs(zd.torque(zd.speed_squared(z0))).max()
    for j in range(len(walker.actuated)):
        u_cf = (np.interp(theta, zd.theta, zd.torque_z[:, j]) * z
                + np.interp(theta, zd.theta, zd.torque_0[:, j]))
        assert np.max(np.abs(sim.torques[keep, j] - u_cf[keep])) <= 1e-5 * scale
    fn, ft = (np.interp(theta, zd.theta, v) for v in zd.reaction(zd.speed_squared(z0)))
    weight = walker.total_mass * walker.gravity
    assert np.max(np.abs(sim.ground_reaction[keep, 1] - fn[keep])) <= 1e-5 * weight
    assert np.max(np.abs(sim.ground_reaction[keep, 0] - ft[keep])) <= 1e-5 * weight


@pytest.mark.parametrize("name", ["three_link", "rabbit"])
def test_constraint_switching_step_by_step_is_the_same_in_both_engines(gaits, name):
    # One constraint per step (the optimum, then two variants, then the last held): the
    # compiled kernel switches rows itself, the scipy engine through on_step, and the
    # stepped kernel (with an on_step hook) one call per step. Records to 1e-8.
    walker, vc = gaits[name]
    seq = variants(walker, vc)
    z0 = hzd_fixed_point(hybrid_zero_dynamics(walker, vc), hzd_impact_factor(walker, vc)).z_star
    q0, dq0 = vc.state(vc.theta_plus, np.sqrt(z0))
    sims = []
    for engine, hook in (("compiled", None), ("scipy", None), ("compiled", lambda *a: None)):
        ctrl = HZDController(walker, seq, kp=2500.0, kd=100.0, u_max=300.0)
        sims.append(simulate(walker, q0, dq0, controller=ctrl, steps=4, engine=engine,
                             rule=RULES[name], on_step=hook, sample_dt=0.01))
    first = sims[0]
    assert first.ok, first.message
    for other in sims[1:]:
        assert other.status is first.status and other.message == first.message
        for a, b in zip(first.steps, other.steps, strict=True):
            np.testing.assert_allclose(a.q_pre, b.q_pre, rtol=0, atol=1e-8)
            np.testing.assert_allclose(a.dq_post, b.dq_post, rtol=0, atol=1e-8)
        np.testing.assert_allclose(first.outputs, other.outputs, rtol=0, atol=1e-8)
    # Each step tracks its own constraint: the variants share the optimum's first two
    # Bézier columns (impact invariance), so every step stays on its own manifold
    # (outputs 1e-8), which in step 1 is not the optimum's (a moved inner column).
    one = first.step == 1
    assert np.max(np.abs(first.outputs)) <= 1e-8
    assert np.abs(vc.output(first.q[one], first.dq[one])[0]).max() > 1e-3
