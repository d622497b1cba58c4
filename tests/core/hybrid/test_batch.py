"""simulate_batch: the same walks as the single-run simulator, in parallel over N states."""

from __future__ import annotations

import math

import numpy as np
import pytest

from gaitcore import (
    Blocks,
    CompassGait,
    ConstraintController,
    Flat,
    GuardRule,
    Slope,
    SteppingStones,
    WalkStatus,
    from_drake,
    hzd_gait,
    simulate,
    step_constraint,
    walker_preset,
)
from gaitcore.hybrid.batch import simulate_batch
from gaitcore.hybrid.controllers import JointPD
from gaitcore.vhc.impact_factor import make_impact_invariant
from tests.reference import PASSIVE_FIXED_POINT, PASSIVE_PERIOD

MODEL = CompassGait.goswami()
SLOPE = Slope(0.0525)
FIXED = from_drake(PASSIVE_FIXED_POINT)


def _section_states(rng, n, angle, spread):
    z = np.column_stack([FIXED[0][0] + rng.uniform(-1, 1, n) * spread[0],
                         FIXED[1][0] + rng.uniform(-1, 1, n) * spread[1],
                         FIXED[1][1] + rng.uniform(-1, 1, n) * spread[2]])
    return np.column_stack([z[:, 0], 2 * angle - 2 * z[:, 0]]), z[:, 1:]


def _random_states(rng, n):
    return np.column_stack([rng.uniform(0.5, 2.5, n), rng.uniform(-5, -1.5, n),
                            rng.normal(0, 2, n), rng.normal(0, 2, n)])


def _assert_same_walks(run, sims, atol):
    """Statuses, step counts and every post-impact state and impact time of each run."""
    for i, sim in enumerate(sims):
        assert run.status[i] == sim.status.value, (i, run.status[i], sim.message)
        assert run.steps_taken[i] == len(sim.steps), i
        for k, rec in enumerate(sim.steps):
            np.testing.assert_allclose(run.q_post[i, k], rec.q_post, rtol=0, atol=atol)
            np.testing.assert_allclose(run.dq_post[i, k], rec.dq_post, rtol=0, atol=atol)
            assert abs(run.t_impact[i, k] - rec.t_impact) < atol
            assert abs(run.step_length[i, k] - rec.step_length) < atol
        assert np.isnan(run.q_post[i, len(sim.steps):]).all()
        if sim.ok:
            np.testing.assert_allclose(run.dq_final[i], sim.dq_final, atol=atol)


def test_random_states_walk_as_in_the_single_run_simulator():
    """The batch runs simulate's own kernel: statuses, step counts, post-impact states and
    impact times equal to rounding (1e-12) with the compiled engine, and within 1e-8 of
    the scipy engine (the same DOP853 steps in a different summation order)."""
    q, dq = _section_states(np.random.default_rng(7), 24, 0.0525, (0.01, 0.2, 0.6))
    run = simulate_batch(MODEL, q, dq, terrain=SLOPE, steps=4)
    for engine, atol in (("compiled", 1e-12), ("scipy", 1e-8)):
        sims = [simulate(MODEL, q[i], dq[i], terrain=SLOPE, steps=4, sample_dt=None,
                         engine=engine) for i in range(len(q))]
        _assert_same_walks(run, sims, atol=atol)
    assert {s.status.value for s in sims} == {"steps_done", "tripped"}  # both outcomes


def test_scuffing_starts_agree_with_the_single_run_simulator():
    """Far from the cycle (and on flat ground) the swing foot can dip a fraction of a
    millimetre below the surface and out again within one integrator step; both engines
    stop at every local minimum of the guard, so they see the same foot strikes:
    statuses, step counts and impact times (1e-8 s)."""
    q, dq = _section_states(np.random.default_rng(7), 24, 0.0, (0.02, 0.3, 1.0))
    run = simulate_batch(MODEL, q, dq, terrain=Flat(), steps=4)
    tripped = 0
    for i in range(len(q)):
        sim = simulate(MODEL, q[i], dq[i], terrain=Flat(), steps=4, sample_dt=None,
                       engine="scipy")
        assert run.status[i] == sim.status.value, i
        assert run.steps_taken[i] == len(sim.steps), i
        np.testing.assert_allclose(run.t_impact[i, :len(sim.steps)],
                                   [r.t_impact for r in sim.steps], atol=1e-8)
        tripped += sim.status.value == "tripped"
    assert tripped >= 1  # the sample contains scuffing starts (else the test is moot)


def test_any_terrain_and_the_pd_law_walk_as_in_the_single_run_simulator():
    """On blocks and stepping stones, passive and under a hip PD law, with one core and
    with all: the batch equals simulate case by case (1e-12)."""
    rng = np.random.default_rng(11)
    q, dq = _section_states(rng, 12, 0.0525, (0.01, 0.2, 0.6))
    blocks = Blocks([-5.0, 0.3, 0.8, 10.0], [0.0, -0.02, -0.05])
    stones = SteppingStones([-1.0, 0.45, 1.0], [0.2, 0.75, 5.0], [0.0, -0.01, -0.03])
    for terrain, ctl in ((blocks, None), (stones, None), (SLOPE, JointPD(-2.6, 20.0, 2.0))):
        sims = [simulate(MODEL, q[i], dq[i], terrain=terrain, steps=4, controller=ctl,
                         sample_dt=None) for i in range(len(q))]
        for threads in (1, None):
            run = simulate_batch(MODEL, q, dq, terrain=terrain, steps=4, controller=ctl,
                                 threads=threads)
            _assert_same_walks(run, sims, atol=1e-12)


def test_the_published_gait_is_reproduced():
    """From Drake's fixed point the batch repeats it: period PASSIVE_PERIOD s (1e-7)."""
    run = simulate_batch(MODEL, FIXED[0], FIXED[1], terrain=SLOPE, steps=3)
    assert run.walking.all()
    np.testing.assert_allclose(run.step_time, PASSIVE_PERIOD, atol=1e-7)
    np.testing.assert_allclose(run.step_length, 0.53591932, atol=1e-7)


def test_time_limit_is_a_status():
    run = simulate_batch(MODEL, FIXED[0], FIXED[1], terrain=SLOPE, steps=3, t_max=1.0)
    assert run.status.tolist() == ["time_limit"] and run.steps_taken[0] == 1
    assert run.t_final[0] == 1.0  # the last step is cut to end at t_max, as in simulate


# -- under the VHC controller --------------------------------------------------------------
def _near_gait(gait, rng, n):
    """Post-impact states (both feet down) around the gait's fixed point, some too slow."""
    q0, dq0 = gait.initial_state()
    angle = gait.terrain.angle if isinstance(gait.terrain, Slope) else 0.0
    q1 = q0[0] + rng.uniform(-0.02, 0.02, n)
    dq = np.column_stack([dq0[0] * rng.uniform(0.5, 1.6, n), dq0[1] + rng.uniform(-0.6, 0.6, n)])
    return np.column_stack([q1, 2 * angle - 2 * q1]), dq


@pytest.mark.parametrize("name, u_max", [("flat", None), ("slope", 8.0)])
def test_controlled_walks_agree_with_the_single_run_simulator(name, u_max):
    """24 starts near the HZD gait, off the constraint, 5 steps under its controller
    (k_p = 2500, k_d = 100; on the slope saturated at 8 N·m): statuses — falls included —
    and step counts identical, post-impact states and impact times within 1e-8 of the
    scipy engine (the same integrator; only the summation order differs)."""
    gait = hzd_gait(name)
    ctl = gait.controller(u_max=u_max)
    q, dq = _near_gait(gait, np.random.default_rng(3), 24)
    run = simulate_batch(gait.model, q, dq, terrain=gait.terrain, steps=5, controller=ctl)
    assert ctl.index == 0  # the batch reads the controller, it does not step it
    sims = [simulate(gait.model, q[i], dq[i], terrain=gait.terrain, controller=ctl, steps=5,
                     sample_dt=None, engine="scipy") for i in range(len(q))]
    _assert_same_walks(run, sims, atol=1e-8)
    outcomes = {s.status.value for s in sims}
    assert "steps_done" in outcomes and len(outcomes) >= 2, outcomes


def test_controlled_gait_repeats_its_closed_form_fixed_point():
    """From the restricted fixed point ``Z* = δ²Ψ/(1 − δ²Γ)`` (a quadrature, no ODE) the
    batch walks the gait: θ̇⁺ = √Z* and the step period of the closed form each step, to
    1e-6 relative (the quadrature on 1001 points limits it; the batch is ~1e-8)."""
    for name in ("flat", "slope"):
        gait = hzd_gait(name)
        fp = gait.fixed_point()
        q0, dq0 = gait.initial_state()
        run = simulate_batch(gait.model, q0, dq0, terrain=gait.terrain, steps=3,
                             controller=gait.controller())
        assert run.walking.all()
        np.testing.assert_allclose(run.dq_post[0, :, 0], fp.theta_dot_plus, rtol=1e-6)
        np.testing.assert_allclose(run.step_time[0], fp.period, rtol=1e-6)


def _designed(length, previous, before):
    """A flat-ground step shaped like the 'flat' gait, made invariant after ``before``."""
    curve = step_constraint(MODEL, length, previous_step_length=previous, slope_start=0.0,
                            slope_end=2.03, shape_points=[0.0, 0.0])
    line = np.linspace(curve.coefficients[0], curve.coefficients[-1], 6)
    curve = curve.with_coefficient(2, line[2] - 0.128).with_coefficient(3, line[3] - 0.4625)
    return make_impact_invariant(MODEL, before if before is not None else curve, curve)


@pytest.mark.parametrize("cycle", [False, True])
def test_per_step_constraint_sequences_agree_with_the_single_run_simulator(cycle):
    """A sequence of three different steps, held at the last or cycled, from 6 starts:
    each trajectory switches at its own impacts, as simulate's on_step does (1e-8, as
    above)."""
    curves, before, previous = [], None, 0.225
    for length in (0.225, 0.24, 0.21):
        before = _designed(length, previous, before)
        curves.append(before)
        previous = length
    ctl = ConstraintController(MODEL, curves, kp=2500.0, kd=100.0, cycle=cycle)
    q0, dq0 = curves[0].state(curves[0].theta0, math.sqrt(0.4))
    rng = np.random.default_rng(5)
    q = np.repeat(q0[None], 6, axis=0)
    dq = dq0 * rng.uniform(0.9, 1.2, (6, 1)) + np.column_stack([np.zeros(6),
                                                                rng.normal(0, 0.1, 6)])
    run = simulate_batch(MODEL, q, dq, terrain=Flat(), steps=5, controller=ctl)
    sims = []
    for i in range(6):
        ctl.reset()
        sims.append(simulate(MODEL, q[i], dq[i], terrain=Flat(), controller=ctl, steps=5,
                             sample_dt=None, engine="scipy"))
    _assert_same_walks(run, sims, atol=1e-8)
    assert sum(s.ok for s in sims) >= 3


class _Doubled(ConstraintController):
    def __call__(self, t, q, dq):
        return 2.0 * super().__call__(t, q, dq)


_FLAT = hzd_gait("flat").constraint


@pytest.mark.parametrize("kwargs, match", [
    ({"q0": np.zeros((2, 3))}, "shape"),
    ({"q0": np.array([[4.0, -3.0]])}, "q0\\[:, 0\\]"),
    ({"terrain": object()}, "Terrain"),
    ({"steps": 0}, "steps"),
    ({"rtol": 1.0}, "rtol"),
    ({"t_max": float("nan")}, "t_max"),
    ({"threads": 0}, "threads"),
    ({"controller": lambda t, q, dq: 0.0}, "ConstraintController"),
    ({"controller": _Doubled(MODEL, _FLAT)}, "overrides __call__"),
    ({"controller": ConstraintController(CompassGait.seed(), _FLAT)}, "controller.model"),
])
def test_bad_input_raises_value_error(kwargs, match):
    args = {"q0": FIXED[0][None], "dq0": FIXED[1][None]} | kwargs
    if args["q0"].shape != args["dq0"].shape and "q0" in kwargs and kwargs["q0"].shape[1] == 2:
        args["dq0"] = np.zeros_like(args["q0"])
    with pytest.raises(ValueError, match=match):
        simulate_batch(MODEL, args.pop("q0"), args.pop("dq0"), **args)


# -- a general walker: RABBIT (five links) under a joint PD law -----------------------------
RABBIT = walker_preset("rabbit")
#: A start just after a foot strike on RABBIT's 0.75 m/s gait, and a PD law that walks it.
RABBIT_START = (np.array([1.17623637, 0.4398121, -3.08699952, 3.33014533, -0.01716519]),
                np.array([2.93974809, -3.79116181, 1.10894159, -0.94909095, 2.91325827]))
RABBIT_PD = JointPD((-0.36, -3.196, 3.096, -0.51), kp=(160.0, 226.0, 274.0, 464.0),
                    kd=(49.0, 17.6, 13.8, 38.3))


def _rabbit_starts(rng, n):
    """Random starts around RABBIT's: angles ± 0.03 rad, rates ± 0.8 rad/s (some fall)."""
    q = RABBIT_START[0] + rng.uniform(-0.03, 0.03, (n, 5))
    dq = RABBIT_START[1] + rng.uniform(-0.8, 0.8, (n, 5))
    return q, dq


def test_a_general_walker_walks_as_in_the_single_run_simulator():
    """RABBIT under a joint PD law from 16 random starts, 4 steps, on one core and on all:
    statuses and step counts identical to simulate's, every post-impact state and impact
    time within 1e-8 (the same kernel: they agree to rounding). Before, simulate_batch
    took the compass gait only."""
    q, dq = _rabbit_starts(np.random.default_rng(2), 16)
    sims = [simulate(RABBIT, q[i], dq[i], controller=RABBIT_PD, steps=4, sample_dt=None)
            for i in range(len(q))]
    for threads in (1, None):
        run = simulate_batch(RABBIT, q, dq, controller=RABBIT_PD, steps=4, threads=threads)
        assert run.q_post.shape == (16, 4, 5)
        _assert_same_walks(run, sims, atol=1e-8)
    outcomes = {s.status.value for s in sims}
    assert "steps_done" in outcomes and len(outcomes) >= 2, outcomes  # both kinds of end


def test_a_general_walker_on_blocks_agrees_with_the_scipy_engine():
    """Four of the starts above on blocks, against the interpreted engine (solve_ivp with
    the model's Python dynamics, an independent evaluation of the same equations):
    statuses identical, states within 1e-8."""
    q, dq = _rabbit_starts(np.random.default_rng(2), 4)
    blocks = Blocks([-5.0, 0.2, 0.5, 0.9, 10.0], [0.0, -0.01, 0.005, -0.02])
    run = simulate_batch(RABBIT, q, dq, terrain=blocks, controller=RABBIT_PD, steps=3)
    sims = [simulate(RABBIT, q[i], dq[i], terrain=blocks, controller=RABBIT_PD, steps=3,
                     sample_dt=None, engine="scipy") for i in range(len(q))]
    _assert_same_walks(run, sims, atol=1e-8)


def test_a_general_walker_with_absurd_starts_ends_with_statuses():
    """Finite but absurd rates (1e150 rad/s) and a huge gain end as statuses, no crash."""
    q = np.repeat(RABBIT_START[0][None], 3, axis=0)
    dq = np.array([RABBIT_START[1] * 1e150, -RABBIT_START[1] * 3e5, RABBIT_START[1]])
    for ctl in (RABBIT_PD, JointPD(-0.3, kp=1e300, kd=1e300)):
        run = simulate_batch(RABBIT, q, dq, controller=ctl, steps=2)
        assert set(run.status) <= {s.value for s in WalkStatus}


@pytest.mark.parametrize("kwargs, match", [
    ({"q0": np.zeros((2, 2))}, "shape \\(N, 5\\)"),
    ({"dq0": np.full((1, 5), np.nan)}, "finite"),
    ({"q0": np.zeros((1, 5))}, "row 0: q0 must put the hip above"),
    ({"controller": JointPD((1.0, 2.0))}, "2 targets/gains, the walker 4 motors"),
    ({"controller": ConstraintController(MODEL, _FLAT)}, "HZDController built for that"),
    ({"controller": lambda t, q, dq: np.zeros(4)}, "HZDController built for that"),
])
def test_bad_input_for_a_general_walker_raises_value_error(kwargs, match):
    args = {"q0": RABBIT_START[0][None], "dq0": RABBIT_START[1][None]} | kwargs
    if "q0" in kwargs and "dq0" not in kwargs:
        args["dq0"] = np.zeros_like(args["q0"])
    with pytest.raises(ValueError, match=match):
        simulate_batch(RABBIT, args.pop("q0"), args.pop("dq0"), **args)


def test_the_lift_off_check_under_a_constraint_controller_is_refused():
    """The compass's constraint law with the lift-off check runs only on the scipy engine
    (simulate's choice too): the batch says so instead of walking another law."""
    with pytest.raises(ValueError, match="walk it with simulate"):
        simulate_batch(MODEL, *FIXED, terrain=SLOPE, steps=1,
                       controller=ConstraintController(MODEL, _FLAT),
                       rule=GuardRule(check_lift_off=True))
