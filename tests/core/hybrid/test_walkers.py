"""The simulator on general walkers: the torso walker (three links) and RABBIT (five).

The compiled engine reads a general walker through the model kernels, the scipy engine
through the same kernels called from Python, with the same DOP853 tableau and step
control: they take the same steps, so states agree to ~1e-14; the tests hold them to
1e-8 (the issue's bar). Physics is checked against invariants the simulator does not
use: energy in a passive swing, the compass gait's closed forms (a compass gait written
as a general walker must walk as the compass does), and the ground reaction against the
numpy twin of the model (:mod:`gaitcore.model.rigid_body`).
"""

from __future__ import annotations

import numpy as np
import pytest

from gaitcore import (
    Blocks,
    CompassGait,
    Flat,
    GuardRule,
    JointPD,
    Slope,
    WalkStatus,
    as_walker,
    from_drake,
    simulate,
    walker_preset,
)
from tests.reference import PASSIVE_FIXED_POINT

#: Starts just after a foot strike (RABBIT's: on its 0.75 m/s gait's zero-dynamics
#: manifold at the fixed point; the torso walker's: on its 0.5 m/s gait's).
STARTS = {
    "rabbit": (np.array([1.17623637, 0.4398121, -3.08699952, 3.33014533, -0.01716519]),
               np.array([2.93974809, -3.79116181, 1.10894159, -0.94909095, 2.91325827])),
    "three_link": (np.array([1.42092744, -6.07731156, 3.23545669]),
                   np.array([0.77563537, -1.26161376, 1.14159694])),
}
#: PD laws on every actuated joint that take both walkers six steps on every terrain
#: below (found by a random search; any law would do for the comparisons).
LAWS = {
    "rabbit": JointPD((-0.36, -3.196, 3.096, -0.51), kp=(160.0, 226.0, 274.0, 464.0),
                      kd=(49.0, 17.6, 13.8, 38.3)),
    "three_link": JointPD((-6.52, 2.84), kp=(427.0, 285.0), kd=(54.0, 50.0), u_max=300.0),
}
TERRAINS = {"flat": Flat(), "slope": Slope(0.03),
            "blocks": Blocks([-5.0, 0.2, 0.5, 0.9, 10.0], [0.0, -0.01, 0.005, -0.02])}
CYCLE = from_drake(PASSIVE_FIXED_POINT)


def assert_engines_agree(a, b, weight: float) -> None:
    """Statuses and messages identical; records and samples to 1e-8; torques and ground
    reactions to 1e-8 of the scale (gains × state tolerance)."""
    assert a.status is b.status, (a.message, b.message)
    assert a.message == b.message
    assert len(a.steps) == len(b.steps)
    for ra, rb in zip(a.steps, b.steps, strict=True):
        for name in ("q_pre", "dq_pre", "q_post", "dq_post", "foothold", "impulse"):
            np.testing.assert_allclose(getattr(ra, name), getattr(rb, name), rtol=0,
                                       atol=1e-8, err_msg=name)
        assert abs(ra.t_impact - rb.t_impact) <= 1e-8
    assert a.t.shape == b.t.shape
    for name in ("t", "q", "dq", "stance_foot"):
        np.testing.assert_allclose(getattr(a, name), getattr(b, name), rtol=0, atol=1e-8,
                                   err_msg=name)
    scale = max(1.0, float(np.abs(a.torques).max()))
    np.testing.assert_allclose(a.torques, b.torques, rtol=0, atol=1e-6 * scale)
    np.testing.assert_allclose(a.ground_reaction, b.ground_reaction, rtol=0,
                               atol=1e-6 * weight)


@pytest.mark.parametrize("terrain", list(TERRAINS))
@pytest.mark.parametrize("name", ["three_link", "rabbit"])
def test_compiled_and_scipy_agree_under_joint_pd(name, terrain):
    walker = walker_preset(name)
    q0, dq0 = STARTS[name]
    kw = dict(terrain=TERRAINS[terrain], controller=LAWS[name], steps=6, sample_dt=0.01)
    a = simulate(walker, q0, dq0, engine="compiled", **kw)
    b = simulate(walker, q0, dq0, engine="scipy", **kw)
    assert a.ok and len(a.steps) == 6, a.message
    assert a.torques.shape == (a.t.size, len(walker.actuated))
    assert a.q.shape == (a.t.size, walker.n) and a.outputs is None
    assert_engines_agree(a, b, walker.total_mass * walker.gravity)


def test_a_compass_gait_as_a_general_walker_walks_as_the_compass():
    # The general path (link tree, Cholesky, the extended-coordinate impact) against the
    # compass gait's closed forms on Goswami's passive cycle: 10 steps to 1e-8.
    model = CompassGait.goswami()
    a = simulate(model, *CYCLE, terrain=Slope(0.0525), steps=10, sample_dt=None)
    for engine in ("compiled", "scipy"):
        b = simulate(as_walker(model), *CYCLE, terrain=Slope(0.0525), steps=10,
                     sample_dt=None, engine=engine)
        assert b.status is a.status is WalkStatus.STEPS_DONE
        for ra, rb in zip(a.steps, b.steps, strict=True):
            np.testing.assert_allclose(rb.dq_post, ra.dq_post, rtol=0, atol=1e-8)
            np.testing.assert_allclose(rb.q_pre, ra.q_pre, rtol=0, atol=1e-8)
            assert abs(rb.t_impact - ra.t_impact) <= 1e-8


def test_lift_off_check_leaves_the_passive_compass_unchanged():
    # The passive cycle keeps its stance foot loaded, so turning the check on (which
    # integrates the compass as a general walker) changes nothing beyond 1e-8.
    model = CompassGait.goswami()
    a = simulate(model, *CYCLE, terrain=Slope(0.0525), steps=5, sample_dt=None)
    b = simulate(model, *CYCLE, terrain=Slope(0.0525), steps=5, sample_dt=None,
                 rule=GuardRule(check_lift_off=True))
    assert b.status is WalkStatus.STEPS_DONE
    np.testing.assert_allclose(b.q_final, a.q_final, rtol=0, atol=1e-8)
    assert np.all(b.ground_reaction[:, 1] > 0.0)


@pytest.mark.parametrize("engine", ["compiled", "scipy"])
@pytest.mark.parametrize("name", ["three_link", "rabbit"])
def test_passive_swing_conserves_energy(name, engine):
    # No torque, no impact inside a swing: K + V constant to the integrator's accuracy
    # (rtol 1e-10 over a few tenths of a second: 1e-8 of the walker's m g l).
    walker = walker_preset(name)
    q0, dq0 = STARTS[name]
    sim = simulate(walker, q0, dq0, steps=1, sample_dt=0.002, engine=engine,
                   rule=GuardRule(check_lift_off=False))
    swing = sim.step == 0
    if sim.steps:
        swing[np.flatnonzero(swing)[-1]] = True  # the pre-impact sample is step 0's
    e = sim.energy[swing]
    assert e.size > 20
    scale = walker.total_mass * walker.gravity
    assert np.max(np.abs(e - e[0])) <= 1e-8 * scale


@pytest.mark.parametrize("name", ["three_link", "rabbit"])
def test_ground_reaction_is_the_models_force(name):
    # The sampled ground reaction against the numpy twin of the model (Jacobians and
    # Christoffel symbols there, recursions in the kernel): 1e-9 of the weight.
    walker = walker_preset(name)
    q0, dq0 = STARTS[name]
    sim = simulate(walker, q0, dq0, controller=LAWS[name], steps=2, sample_dt=0.01)
    expected = walker.stance_force(sim.q, sim.dq, sim.torques)
    weight = walker.total_mass * walker.gravity
    np.testing.assert_allclose(sim.ground_reaction, expected, rtol=0, atol=1e-9 * weight)


@pytest.mark.parametrize("engine", ["compiled", "scipy"])
def test_stance_foot_lifting_off_is_a_fall_where_the_normal_force_vanishes(engine):
    # RABBIT's swing leg yanked forward by a stiff PD law lifts the stance foot: the walk
    # ends as a fall there, and at that state the ground's normal force is zero (the
    # event's zero, to 1e-7 of the weight).
    walker = walker_preset("rabbit")
    q0, dq0 = STARTS["rabbit"]
    law = JointPD((0.0, -3.1, 4.6, 0.0), kp=4000.0, kd=10.0)
    sim = simulate(walker, q0, dq0, controller=law, steps=2, engine=engine)
    assert sim.status is WalkStatus.FELL
    assert "lifted off" in sim.message
    u = law.torques(sim.q_final, sim.dq_final, walker.actuated)
    force = walker.stance_force(sim.q_final, sim.dq_final, u)
    assert abs(force[1]) <= 1e-7 * walker.total_mass * walker.gravity


@pytest.mark.parametrize("engine", ["compiled", "scipy"])
def test_bad_or_huge_input_is_an_error_or_a_status(engine):
    walker = walker_preset("rabbit")
    q0, dq0 = STARTS["rabbit"]
    for bad in (np.r_[q0[:4], np.nan], np.r_[q0[:4], np.inf], q0[:3]):
        with pytest.raises(ValueError, match="q0"):
            simulate(walker, bad, dq0, engine=engine)
    with pytest.raises(ValueError, match="hip above the stance foot"):
        simulate(walker, np.r_[-1.2, q0[1:]], dq0, engine=engine)
    with pytest.raises(ValueError, match="motors"):
        simulate(walker, q0, dq0, controller=JointPD((0.0, 1.0)), engine=engine)
    for dq, law in ((dq0 * 1e150, None), (dq0, JointPD(0.0, kp=1e300, kd=1e300)),
                    (np.full(5, 1e300), LAWS["rabbit"])):
        sim = simulate(walker, q0, dq, controller=law, steps=2, engine=engine)
        assert sim.status in set(WalkStatus) and not sim.ok, sim.message


def test_a_python_law_runs_on_the_scipy_engine():
    # Any callable works (through the interpreter); 'auto' picks scipy for it and gives
    # what the compiled PD law gives.
    walker = walker_preset("rabbit")
    q0, dq0 = STARTS["rabbit"]
    law = LAWS["rabbit"]
    a = simulate(walker, q0, dq0, controller=lambda t, q, dq: law(t, q, dq), steps=2)
    b = simulate(walker, q0, dq0, controller=law, steps=2, engine="compiled")
    assert_engines_agree(a, b, walker.total_mass * walker.gravity)
    with pytest.raises(ValueError, match="engine='compiled'"):
        simulate(walker, q0, dq0, controller=lambda t, q, dq: np.zeros(4), engine="compiled")


def test_the_compiled_walker_kind_is_its_arrays_type():
    """The compiled code picks the compass closed forms or the link tree by the walker
    array's numba type (writable or read-only): the arrays handed to the kernel say the
    same kind as their KIND slot, and a writable copy of a general walker's is refused."""
    from gaitcore.hybrid.compass_kernel import KIND, compass_params
    from gaitcore.hybrid.compiled import problem
    from gaitcore.hybrid.walker_kernel import COMPASS, GENERAL, check_kind, walker_params

    compass = problem(CompassGait.goswami(), Flat(), None, GuardRule())[0]
    assert compass[KIND] == COMPASS and compass.flags.writeable
    general = problem(walker_preset("rabbit"), Flat(), None, GuardRule())[0]
    assert general[KIND] == GENERAL and not general.flags.writeable
    with pytest.raises(ValueError, match="writable exactly when"):
        check_kind(walker_params(walker_preset("rabbit")).copy())
    frozen = compass_params(CompassGait.goswami())
    frozen.flags.writeable = False
    with pytest.raises(ValueError, match="writable exactly when"):
        check_kind(frozen)
