"""The compiled engine against the scipy engine, event location, robustness, and the two
physics edges of the guard (a guard that only touches zero; the swing path).

Both engines integrate with DOP853 from the same tableau and step control, so they take
the same steps: states agree to ~1e-14 on ordinary walks. The tests hold them to 1e-8
(the issue's bar), which leaves room for a different summation order over 100 steps.
"""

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
    JointPD,
    Polyline,
    Slope,
    SteppingStones,
    WalkStatus,
    from_drake,
    hzd_gait,
    simulate,
    stairs,
)
from gaitcore.hybrid import kernel
from gaitcore.hybrid.compiled import problem
from gaitcore.hybrid.terrain_kernel import contact_height, height, landable, slope, terrain_arrays
from tests.reference import PASSIVE_FIXED_POINT

CYCLE = from_drake(PASSIVE_FIXED_POINT)
PRESETS = {"seed": CompassGait.seed(), "goswami": CompassGait.goswami(),
           "heavy_hip": CompassGait.heavy_hip()}
TERRAINS = {
    "flat": Flat(),
    "slope": Slope(0.0525),
    "blocks": Blocks([-5.0, 0.25, 0.7, 1.2, 10.0], [0.0, -0.02, 0.01, -0.03]),
    "stairs": stairs(step_length=0.4, step_height=0.02, steps=8, up=False, run_up=0.3),
    "stones": SteppingStones([-1.0, 0.45, 0.95, 1.5], [0.3, 0.8, 1.35, 5.0],
                             [0.0, -0.01, -0.02, -0.03]),
}


def _assert_agree(a, b, u_scale: float = 1.0, kinks: tuple[float, ...] = ()) -> None:
    """Statuses, messages, records and samples; torques away from ``kinks`` (the phases
    θ0, θf where a Bézier law's φ'' jumps: there 1e-15 in q1 picks either side), to
    1e-8 × ``u_scale``: a law's sensitivity to the state (its gain k_p, times ten for
    the dynamics' terms) times the states' tolerance."""
    assert a.status is b.status, (a.message, b.message)
    assert a.message == b.message
    assert len(a.steps) == len(b.steps)
    for ra, rb in zip(a.steps, b.steps, strict=True):
        for name in ("q_pre", "dq_pre", "q_post", "dq_post", "foothold", "impulse"):
            np.testing.assert_allclose(getattr(ra, name), getattr(rb, name), rtol=0,
                                       atol=1e-8, err_msg=name)
        assert abs(ra.t_impact - rb.t_impact) < 1e-8
    np.testing.assert_allclose(a.q_final, b.q_final, rtol=0, atol=1e-8)
    np.testing.assert_allclose(a.dq_final, b.dq_final, rtol=0, atol=1e-8)
    assert a.t.shape == b.t.shape
    np.testing.assert_allclose(a.t, b.t, rtol=0, atol=1e-8)
    np.testing.assert_allclose(a.q, b.q, rtol=0, atol=1e-8)
    np.testing.assert_allclose(a.dq, b.dq, rtol=0, atol=1e-8)
    np.testing.assert_array_equal(a.step, b.step)
    smooth = np.ones(a.t.size, dtype=bool)
    for theta in kinks:
        smooth &= np.abs(b.q[:, 0] - theta) > 1e-9
    np.testing.assert_allclose(a.torque[smooth], b.torque[smooth], rtol=0, atol=1e-8 * u_scale)


def _both(*args, **kwargs):
    return (simulate(*args, engine="compiled", **kwargs),
            simulate(*args, engine="scipy", **kwargs))


@pytest.mark.parametrize("terrain", TERRAINS, ids=list(TERRAINS))
@pytest.mark.parametrize("preset", PRESETS, ids=list(PRESETS))
def test_passive_walks_agree_with_the_scipy_engine(preset, terrain):
    """Every preset on every terrain kind from the Goswami cycle's start, 4 steps with
    display samples every 10 ms: statuses, messages, records and samples (1e-8)."""
    a, b = _both(PRESETS[preset], *CYCLE, terrain=TERRAINS[terrain], steps=4)
    _assert_agree(a, b)


@pytest.mark.parametrize("terrain", ["flat", "blocks", "stairs", "stones"])
def test_vhc_walks_agree_with_the_scipy_engine(terrain):
    """The HZD gait's controller (k_p = 2500, k_d = 100, Bézier constraint) on flat ground
    and uneven terrain, 4 steps: as above; torques to 1e-8 of their scale."""
    gait = hzd_gait("flat")
    ctl = gait.controller()
    q0, dq0 = gait.initial_state()
    a, b = _both(gait.model, q0, dq0, terrain=TERRAINS[terrain], controller=ctl, steps=4)
    _assert_agree(a, b, u_scale=10.0 * ctl.kp,
                  kinks=(gait.constraint.theta0, gait.constraint.thetaf))
    assert ctl.index == min(len(b.steps), 3)


@pytest.mark.parametrize("u_max", [None, 6.0])
def test_saturated_vhc_sequences_and_pd_agree_with_the_scipy_engine(u_max):
    """A cycled sequence of two constraints under torque saturation on the slope gait,
    and a hip PD law: statuses and states (1e-8). Saturation is a kink in the field, so
    here the engines' steps differ in the last bits and states by ~1e-9."""
    gait = hzd_gait("slope")
    curves = (gait.constraint, gait.constraint.with_coefficient(3, -2.6))
    ctl = ConstraintController(gait.model, curves, kp=900.0, kd=60.0, u_max=u_max, cycle=True)
    q0, dq0 = gait.initial_state()
    a, b = _both(gait.model, q0, dq0, terrain=gait.terrain, controller=ctl, steps=4)
    _assert_agree(a, b, u_scale=10.0 * ctl.kp,
                  kinks=tuple(t for c in curves for t in (c.theta0, c.thetaf)))
    pd = JointPD(target=-2.7, kp=30.0, kd=3.0, u_max=u_max)
    a, b = _both(PRESETS["goswami"], *CYCLE, terrain=Slope(0.0525), controller=pd, steps=3)
    _assert_agree(a, b, u_scale=30.0)


def test_time_limits_and_long_swings_agree():
    """A time limit inside a step, and a swing split into 10 s chunks (a slow walker on a
    flat polyline that never strikes), end alike."""
    a, b = _both(PRESETS["goswami"], *CYCLE, terrain=Slope(0.0525), steps=3, t_max=1.1)
    assert a.status is WalkStatus.TIME_LIMIT
    _assert_agree(a, b)
    ground = Polyline([-5.0, 0.0, 5.0], [0.05, 0.0, 0.05])
    a, b = _both(PRESETS["seed"], [1.2, -0.9], [0.0, 0.0], terrain=ground, steps=1,
                 t_max=25.0, sample_dt=0.05)
    _assert_agree(a, b)


def test_terrain_arrays_answer_as_the_terrain_does():
    """Height, slope, contact height and landability on random points of every kind,
    edges included: bit for bit."""
    rng = np.random.default_rng(0)
    kinds = [*TERRAINS.values(), Polyline([-1.0, 0.0, 0.4, 2.0], [0.1, 0.0, -0.05, 0.2])]
    for terrain in kinds:
        tr = terrain_arrays(terrain)
        xs = np.concatenate([rng.uniform(-3, 6, 300), [-1.0, 0.25, 0.3, 0.45, 0.8, 2.0]])
        for x in xs:
            assert height(tr, x) == float(terrain.height(x))
            assert slope(tr, x) == float(terrain.slope(x))
            assert contact_height(tr, x) == float(terrain.contact_height(x))
            assert landable(tr, x) == bool(terrain.landable(x))


def test_no_foot_strike_is_missed_on_grazing_walks():
    """Two hundred starts that graze the ground (flat, far from the cycle), walked at a
    loose rtol of 1e-6 so that integrator steps are long: densely sampled (0.2 ms), the
    swing foot never stands below the surface ahead of the guard line before the impact
    the compiled engine reports (1e-9 m)."""
    rng = np.random.default_rng(21)
    rule, model, terrain = GuardRule(), PRESETS["goswami"], Flat()
    close = 0
    for _ in range(200):
        x = np.array([-0.2, 0.3, 1.0, 0.4]) + rng.uniform([-0.1, -0.1, -0.3, -1.5],
                                                          [0.1, 0.1, 0.5, 1.5])
        sim = simulate(model, *from_drake(x), terrain=terrain, steps=2, sample_dt=2e-4,
                       rtol=1e-6, atol=1e-8, engine="compiled")
        for rec in sim.steps:
            during = (sim.step == rec.index) & (sim.t < rec.t_impact - 1e-9)
            pts = model.points(sim.q[during], sim.stance_foot[during])["swing_foot"]
            ahead = pts[:, 0] >= sim.stance_foot[during][:, 0] + rule.min_step_length
            gap = pts[:, 1] - terrain.contact_height(pts[:, 0])
            assert np.all(gap[ahead] >= -1e-9), "the foot went into the ground unseen"
            close += bool(np.any(gap[ahead] < 2e-3))
    assert close > 10, "too few starts came close to the ground: the test proves little"


@pytest.mark.parametrize("q, dq", [([1.2, -2.4], [1e150, -1e150]), ([1.2, -2.4], [3e5, 1e6])])
def test_huge_velocities_end_with_a_status(q, dq):
    """Finite but absurd starts end as a result on both engines, never a crash."""
    for engine in ("compiled", "scipy"):
        sim = simulate(PRESETS["goswami"], q, dq, steps=2, engine=engine)
        assert isinstance(sim.status, WalkStatus) and sim.message


def test_the_kernel_survives_nan_and_inf():
    """The kernel itself (below simulate's input checks) on NaN, inf and huge gains: it
    returns integration_failed or another status, and does not crash."""
    model = PRESETS["goswami"]
    for x0 in ([np.nan, -2.4, 1.0, 0.0], [1.2, -2.4, np.inf, 0.0], [1.2, np.nan, 0.0, np.nan]):
        P = problem(model, Flat(), None, GuardRule())
        out = kernel.walk(P, np.array(x0), 0.0, 0.0, 3, 10.0, 1e-10, 1e-12, 0.01)
        assert out[0] in range(9)
    P = problem(model, Flat(), JointPD(-2.0, kp=1e300, kd=1e300), GuardRule())
    out = kernel.walk(P, np.r_[CYCLE[0], CYCLE[1]], 0.0, 0.0, 3, 10.0, 1e-10, 1e-12, -1.0)
    assert out[0] in range(9)


@pytest.mark.parametrize("terrain", ["slope", "blocks"])
def test_the_passive_law_compiled_apart_walks_as_the_general_law_path(terrain):
    """The passive law has its own compiled code (a read-only controller array, no branch
    on the law in the field); a writable copy of the same array runs the code every law
    shares, which reads kind PASSIVE and applies u = 0. Both must give the same walk to
    the last bit: 100 steps of the Goswami cycle (records, final state, samples)."""
    P = problem(PRESETS["goswami"], TERRAINS[terrain], None, GuardRule())
    assert not P[1].flags.writeable
    shared = (P[0], P[1].copy(), P[2], P[3])
    x0 = np.r_[CYCLE[0], CYCLE[1]]
    for dt in (-1.0, 0.01):
        a = kernel.walk(P, x0, 0.0, 0.0, 100, 1000.0, 1e-10, 1e-12, dt)
        b = kernel.walk(shared, x0, 0.0, 0.0, 100, 1000.0, 1e-10, 1e-12, dt)
        assert a[0] == b[0] and a[1] == b[1]
        for i in (2, 3, 4, 5):
            np.testing.assert_array_equal(a[i], b[i])


def test_bad_engine_options_raise_value_errors():
    with pytest.raises(ValueError, match="engine must be"):
        simulate(PRESETS["goswami"], *CYCLE, engine="fast")
    with pytest.raises(ValueError, match="engine='compiled'"):
        simulate(PRESETS["goswami"], *CYCLE, engine="compiled", method="RK45")
    with pytest.raises(ValueError, match="engine='compiled'"):
        simulate(PRESETS["goswami"], *CYCLE, engine="compiled",
                 controller=lambda t, q, dq: 0.0)
    with pytest.raises(ValueError, match="kp and kd"):
        JointPD(target=-2.0, kp=-1.0)


def test_python_controllers_take_the_scipy_engine():
    """A closure runs on the scipy engine under engine='auto' and gives its torque; so
    does a VHC law built on another model than the simulated one (its law uses its own
    model's dynamics)."""
    sim = simulate(PRESETS["goswami"], *CYCLE, terrain=Slope(0.0525), steps=1,
                   controller=lambda t, q, dq: -0.5 * dq[1])
    np.testing.assert_allclose(sim.torque, -0.5 * sim.dq[:, 1])
    gait = hzd_gait("flat")
    other = ConstraintController(PRESETS["seed"], gait.constraint, kp=400.0, kd=40.0)
    q0, dq0 = gait.initial_state()
    auto = simulate(gait.model, q0, dq0, controller=other, steps=2)
    ref = simulate(gait.model, q0, dq0, controller=other, steps=2, engine="scipy")
    assert auto.status is ref.status
    np.testing.assert_array_equal(auto.torque, ref.torque)
    with pytest.raises(ValueError, match="engine='compiled'"):
        simulate(gait.model, q0, dq0, controller=other, engine="compiled")


# -- the guard's two edges -------------------------------------------------------------------
#: Starts on which the guard only touches zero where the legs cross (min_step_length = 0);
#: the scipy engine raised brentq's "f(a) and f(b) must have different signs" on them.
TOUCHING = [("goswami", [-0.28034341240306343, 0.25702099669128897, 1.4635881829501736,
                         0.8708186359974751]),
            ("goswami", [-0.14958936388674324, 0.2716646514411076, 1.3059884404931457,
                         -0.9600660115213157]),
            ("seed", [-0.2874682282828673, 0.2743242797206021, 1.3911865198089377,
                      -0.19197115212590887])]


@pytest.mark.parametrize("engine", ["scipy", "compiled"])
@pytest.mark.parametrize("preset, drake", TOUCHING)
def test_a_zero_min_step_length_ends_with_a_status(preset, drake, engine):
    sim = simulate(PRESETS[preset], *from_drake(drake), terrain=Slope(0.0525), steps=2,
                   rule=GuardRule(min_step_length=0.0), sample_dt=None, engine=engine)
    assert isinstance(sim.status, WalkStatus) and sim.message


@pytest.mark.parametrize("engine", ["scipy", "compiled"])
def test_the_swing_foot_trips_in_the_block_behind_on_descending_stairs(engine):
    """From the slope cycle on a stair whose upper step (behind the stance foot) is as
    high as the trailing foot: the foot sinks into that step while still above it. With
    the swing path checked it trips there (at 0.149 s, x = −0.345 m); without, the check
    is the old one and the walk goes on."""
    model = PRESETS["goswami"]
    trail = model.points(CYCLE[0])["swing_foot"]
    terrain = Blocks([-10.0, -0.2, 10.0], [float(trail[1]), 0.0])
    checked = simulate(model, *CYCLE, terrain=terrain, steps=1, engine=engine,
                       rule=GuardRule(check_swing_path=True))
    assert checked.status is WalkStatus.TRIPPED and "behind the stance foot" in checked.message
    assert math.isclose(checked.t_final, 0.14899497, abs_tol=1e-6)
    foot = model.points(checked.q_final)["swing_foot"]
    assert -0.2 > foot[0] > float(trail[0])  # still over the upper step
    unchecked = simulate(model, *CYCLE, terrain=terrain, steps=1, engine=engine)
    assert unchecked.ok
    # The same start on the plain slope: the path check never fires on a plane.
    plane = simulate(model, *CYCLE, terrain=Slope(0.0525), steps=3, engine=engine,
                     rule=GuardRule(check_swing_path=True))
    assert plane.ok


@pytest.mark.parametrize("sample_dt", [None, 0.01])
def test_an_on_step_hook_changes_nothing_but_is_called_every_step(sample_dt):
    """With ``on_step`` the compiled engine walks one step per kernel call: the same
    records and samples, bit for bit, as one call; the hook sees every step's start as
    on the scipy engine (with a VHC controller, whose own on_step runs first)."""
    gait = hzd_gait("flat")
    q0, dq0 = gait.initial_state()
    calls = {"compiled": [], "scipy": []}
    runs = {}
    for engine in ("compiled", "scipy"):
        def hook(k, t, q, dq, engine=engine):
            calls[engine].append((k, t, *q, *dq))
        runs[engine] = simulate(gait.model, q0, dq0, terrain=Flat(), steps=4,
                                controller=gait.controller(), sample_dt=sample_dt,
                                on_step=hook, engine=engine)
    whole = simulate(gait.model, q0, dq0, terrain=Flat(), steps=4,
                     controller=gait.controller(), sample_dt=sample_dt, engine="compiled")
    pieces = runs["compiled"]
    np.testing.assert_array_equal(pieces.t, whole.t)
    np.testing.assert_array_equal(pieces.q, whole.q)
    np.testing.assert_array_equal(pieces.torque, whole.torque)
    assert [r.t_impact for r in pieces.steps] == [r.t_impact for r in whole.steps]
    assert [c[0] for c in calls["compiled"]] == [c[0] for c in calls["scipy"]] == [0, 1, 2, 3]
    np.testing.assert_allclose(calls["compiled"], calls["scipy"], rtol=0, atol=1e-8)
    _assert_agree(pieces, runs["scipy"], u_scale=10.0 * gait.controller().kp,
                  kinks=(gait.constraint.theta0, gait.constraint.thetaf))


@pytest.mark.parametrize("stop_at", [0, 3])
@pytest.mark.parametrize("sample_dt", [None, 0.01])
def test_an_on_step_hook_that_returns_false_stops_the_walk_and_keeps_it(stop_at, sample_dt):
    """``on_step`` returning ``False`` ends the walk with status ``stopped`` before that
    step: both engines keep exactly the steps walked until then, equal to a walk of that
    many steps, and the final state is the start of the refused step."""
    gait = hzd_gait("flat")
    q0, dq0 = gait.initial_state()
    runs = {}
    for engine in ("compiled", "scipy"):
        runs[engine] = simulate(gait.model, q0, dq0, steps=6, controller=gait.controller(),
                                sample_dt=sample_dt, engine=engine,
                                on_step=lambda k, t, q, dq: k < stop_at)
    for engine, sim in runs.items():
        assert sim.status is WalkStatus.STOPPED, engine
        assert sim.message == f"stopped at the start of step {stop_at}"
        assert len(sim.steps) == stop_at
        if stop_at:
            short = simulate(gait.model, q0, dq0, steps=stop_at, sample_dt=sample_dt,
                             controller=gait.controller(), engine=engine)
            assert short.ok
            np.testing.assert_array_equal(sim.q, short.q)
            np.testing.assert_array_equal(sim.q_final, short.q_final)
        else:
            np.testing.assert_array_equal(sim.q_final, q0)
            assert sim.t.size == (1 if sample_dt is None else 0)
    u = 10.0 * gait.controller().kp
    if stop_at:
        _assert_agree(runs["compiled"], runs["scipy"], u_scale=u,
                      kinks=(gait.constraint.theta0, gait.constraint.thetaf))
