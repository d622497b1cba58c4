"""simulate_batch: the same walks as the single-run simulator, vectorised over N states."""

from __future__ import annotations

import numpy as np
import pytest

from gaitcore import CompassGait, Flat, Slope, from_drake, impact_map, simulate
from gaitcore.batch import _Dynamics, impact_batch, simulate_batch
from gaitcore.simulate import GuardRule

MODEL = CompassGait.goswami()
SLOPE = Slope(0.0525)
FIXED = from_drake([-0.21877462, 0.32377462, 1.09286681, 0.37613459])


def _section_states(rng, n, angle, spread):
    z = np.column_stack([FIXED[0][0] + rng.uniform(-1, 1, n) * spread[0],
                         FIXED[1][0] + rng.uniform(-1, 1, n) * spread[1],
                         FIXED[1][1] + rng.uniform(-1, 1, n) * spread[2]])
    return np.column_stack([z[:, 0], 2 * angle - 2 * z[:, 0]]), z[:, 1:]


def test_vectorised_dynamics_equal_the_model():
    rng = np.random.default_rng(0)
    x = np.column_stack([rng.uniform(0.5, 2.5, 50), rng.uniform(-5, -1.5, 50),
                         rng.normal(0, 2, 50), rng.normal(0, 2, 50)])
    f = _Dynamics(MODEL, 0.0, GuardRule())(x)
    np.testing.assert_allclose(f[:, 2:], MODEL.accelerations(x[:, :2], x[:, 2:]),
                               rtol=1e-12, atol=1e-12)
    np.testing.assert_array_equal(f[:, :2], x[:, 2:])


def test_batched_impact_equals_impact_map():
    rng = np.random.default_rng(1)
    q1 = rng.uniform(1.7, 2.0, 20)
    q = np.column_stack([q1, -2 * q1 + rng.uniform(-0.05, 0.05, 20)])
    dq = rng.normal(0, 1.5, (20, 2))
    n = np.array([np.tan(0.0525), 1]) / np.hypot(np.tan(0.0525), 1)
    qp, dqp, valid = impact_batch(MODEL, q, dq, n)
    for i in range(20):
        hit = impact_map(MODEL, q[i], dq[i], normal=n)
        np.testing.assert_allclose(qp[i], hit.q, atol=1e-13)
        np.testing.assert_allclose(dqp[i], hit.dq, atol=1e-12)
        assert valid[i] == hit.valid


def test_random_states_walk_as_in_the_single_run_simulator():
    """Post-impact states after every step within 1e-7 (simulate at rtol 1e-10, the batch
    at dt = 1 ms: both ~1e-9 accurate), statuses and step counts identical."""
    rng = np.random.default_rng(7)
    q, dq = _section_states(rng, 24, 0.0525, (0.01, 0.2, 0.6))
    steps = 4
    run = simulate_batch(MODEL, q, dq, terrain=SLOPE, steps=steps)
    statuses = set()
    for i in range(len(q)):
        sim = simulate(MODEL, q[i], dq[i], terrain=SLOPE, steps=steps, sample_dt=None)
        assert run.status[i] == sim.status.value, i
        assert run.steps_taken[i] == len(sim.steps)
        statuses.add(sim.status.value)
        for k, rec in enumerate(sim.steps):
            np.testing.assert_allclose(run.q_post[i, k], rec.q_post, rtol=0, atol=1e-7)
            np.testing.assert_allclose(run.dq_post[i, k], rec.dq_post, rtol=0, atol=1e-7)
            assert abs(run.t_impact[i, k] - rec.t_impact) < 1e-7
            assert abs(run.step_length[i, k] - rec.step_length) < 1e-7
        assert np.isnan(run.q_post[i, len(sim.steps):]).all()
        if sim.ok:
            np.testing.assert_allclose(run.dq_final[i], sim.dq_final, atol=1e-7)
    assert statuses == {"steps_done", "tripped"}  # the sample exercises both outcomes


def test_scuffing_starts_agree_with_the_single_run_simulator():
    """Far from the cycle (and on flat ground) the swing foot can dip a fraction of a
    millimetre below the surface for ~20 ms, inside one of simulate's DOP853 steps;
    simulate stops at every local minimum of its guard, the batch takes 1 ms steps, so
    both see the same foot strikes: statuses, step counts and impact times (1e-6 s)."""
    rng = np.random.default_rng(7)
    q, dq = _section_states(rng, 24, 0.0, (0.02, 0.3, 1.0))
    run = simulate_batch(MODEL, q, dq, terrain=Flat(), steps=4)
    tripped = 0
    for i in range(len(q)):
        sim = simulate(MODEL, q[i], dq[i], terrain=Flat(), steps=4, sample_dt=None)
        assert run.status[i] == sim.status.value, i
        assert run.steps_taken[i] == len(sim.steps), i
        np.testing.assert_allclose(run.t_impact[i, :len(sim.steps)],
                                   [r.t_impact for r in sim.steps], atol=1e-6)
        tripped += sim.status.value == "tripped"
    assert tripped >= 1  # the sample contains scuffing starts (else the test is moot)


def test_the_published_gait_is_reproduced():
    """From Drake's fixed point the batch repeats it: period 0.73446062 s (1e-7)."""
    run = simulate_batch(MODEL, FIXED[0], FIXED[1], terrain=SLOPE, steps=3)
    assert run.walking.all()
    np.testing.assert_allclose(run.step_time, 0.73446062, atol=1e-7)
    np.testing.assert_allclose(run.step_length, 0.53591932, atol=1e-7)


def test_time_limit_is_a_status():
    run = simulate_batch(MODEL, FIXED[0], FIXED[1], terrain=SLOPE, steps=3, t_max=1.0)
    assert run.status.tolist() == ["time_limit"] and run.steps_taken[0] == 1


@pytest.mark.parametrize("kwargs, match", [
    ({"q0": np.zeros((2, 3))}, "shape"),
    ({"q0": np.array([[4.0, -3.0]])}, "q0\\[:, 0\\]"),
    ({"terrain": object()}, "Flat or Slope"),
    ({"steps": 0}, "steps"),
    ({"dt": 1.0}, "dt"),
])
def test_bad_input_raises_value_error(kwargs, match):
    args = {"q0": FIXED[0][None], "dq0": FIXED[1][None]} | kwargs
    if args["q0"].shape != args["dq0"].shape and "q0" in kwargs and kwargs["q0"].shape[1] == 2:
        args["dq0"] = np.zeros_like(args["q0"])
    with pytest.raises(ValueError, match=match):
        simulate_batch(MODEL, args.pop("q0"), args.pop("dq0"), **args)
