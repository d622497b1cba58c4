"""Hybrid simulation: invariants of the swing phase, the guard on uneven terrain, and
every way a run can end."""

import math

import numpy as np
import pytest

from gaitcore import (
    Blocks,
    CompassGait,
    Flat,
    GuardRule,
    Slope,
    SteppingStones,
    WalkStatus,
    from_drake,
    simulate,
)
from tests.reference import PASSIVE_FIXED_POINT

MODEL = CompassGait.goswami()
#: Drake's passive fixed point on the 0.0525 rad slope (docs/theory.md §14).
CYCLE = from_drake(PASSIVE_FIXED_POINT)


@pytest.mark.parametrize("model", [CompassGait.goswami(), CompassGait.seed()])
def test_energy_is_constant_in_passive_swing(model):
    sim = simulate(model, *CYCLE, terrain=Slope(0.0525), steps=1, rtol=1e-13, atol=1e-14,
                   sample_dt=0.005)
    swing = sim.step == 0
    e = sim.energy[swing]
    assert e.size > 20
    # DOP853 at rtol 1e-13 keeps the drift orders of magnitude below the 1e-8 budget.
    assert np.ptp(e) / abs(e.mean()) < 1e-8


def test_each_impact_loses_the_recorded_energy():
    sim = simulate(MODEL, *CYCLE, terrain=Slope(0.0525), steps=3, rtol=1e-12, atol=1e-13)
    for rec in sim.steps:
        before = MODEL.energy(rec.q_pre, rec.dq_pre, rec.stance_foot[1])
        after = MODEL.energy(rec.q_post, rec.dq_post, rec.foothold[1])
        assert rec.energy_lost > 0
        assert abs((before - after) - rec.energy_lost) < 1e-9
    # On the limit cycle, the energy lost at impact equals the potential energy gained
    # going down one step of the slope.
    drop = -sum(r.step_dy for r in sim.steps) * MODEL.total_mass * MODEL.gravity
    assert abs(drop - sum(r.energy_lost for r in sim.steps)) < 1e-6 * drop


def test_footholds_lie_on_the_terrain_and_chain():
    sim = simulate(MODEL, *CYCLE, terrain=Slope(0.0525), steps=5)
    assert sim.ok and len(sim.steps) == 5
    for a, b in zip(sim.steps, sim.steps[1:], strict=False):
        np.testing.assert_array_equal(a.foothold, b.stance_foot)
        assert b.t_start == a.t_impact
    for r in sim.steps:
        assert abs(r.foothold[1] - Slope(0.0525).height(r.foothold[0])) < 1e-9
        foot = MODEL.points(r.q_pre, r.stance_foot)["swing_foot"]
        np.testing.assert_allclose(foot, r.foothold, atol=1e-9)


@pytest.mark.parametrize("height", [0.02, -0.02])
def test_steps_up_and_down_are_detected_at_the_block_height(height):
    terrain = Blocks([-10.0, 0.45, 10.0], [0.0, height])
    sim = simulate(MODEL, *CYCLE, terrain=terrain, steps=1, rtol=1e-12, atol=1e-13)
    assert sim.ok, sim.message
    rec = sim.steps[0]
    assert rec.foothold[0] > 0.45
    assert abs(rec.foothold[1] - height) < 1e-12
    swing_foot = MODEL.points(rec.q_pre, rec.stance_foot)["swing_foot"]
    assert abs(swing_foot[1] - height) < 1e-9  # the foot really is at the block's top
    # The foot is descending at the end of the swing: a higher block is met sooner, a
    # lower one later, than the flat ground (0.69986 s from this start).
    flat = simulate(MODEL, *CYCLE, terrain=Flat(), steps=1).steps[0].duration
    assert (rec.duration < flat) == (height > 0)


def test_mid_stance_scuffing_is_not_an_impact():
    """From the slope's fixed point on flat ground the swing foot dips below the ground
    as the legs pass; the guard must ignore it and take the real step."""
    sim = simulate(MODEL, *CYCLE, terrain=Flat(), steps=1, sample_dt=0.002)
    assert sim.ok, sim.message
    swing_y = MODEL.points(sim.q, sim.stance_foot)["swing_foot"][:, 1]
    assert swing_y.min() < -1e-5, "this start must scuff, or the test proves nothing"
    assert sim.steps[0].step_length > 0.5


def test_the_swing_foot_trips_on_a_high_riser():
    sim = simulate(MODEL, *CYCLE, terrain=Blocks([-10.0, 0.3, 10.0], [0.0, 0.05]), steps=2)
    assert sim.status is WalkStatus.TRIPPED and "riser" in sim.message and not sim.steps


def test_landing_in_a_gap_is_a_forbidden_foothold():
    stones = SteppingStones([-1.0, 0.6], [0.45, 2.0], [0.0, 0.0])
    sim = simulate(MODEL, *CYCLE, terrain=stones, steps=2)
    assert sim.status is WalkStatus.FORBIDDEN_FOOTHOLD, sim.message
    assert "no foot may land" in sim.message
    wide = SteppingStones([-1.0, 0.5], [0.1, 2.0], [0.0, 0.0])
    assert simulate(MODEL, *CYCLE, terrain=wide, steps=1).ok


@pytest.mark.parametrize("state,status,words", [
    ([0.2, 0.4, 2.0, 4.0], WalkStatus.FELL, "fell"),
    ([-0.2, 0.3, 0.3, 0.3], WalkStatus.WALKED_BACKWARDS, "rotate backwards"),
    ([0.1, 0.3, 0.5, 5.0], WalkStatus.TRIPPED, "scuffed"),
])
def test_every_failure_has_a_status_and_a_message(state, status, words):
    sim = simulate(MODEL, *from_drake(state), terrain=Flat(), steps=5)
    assert sim.status is status and words in sim.message and not sim.ok


def test_time_limit_stops_mid_step():
    sim = simulate(MODEL, *CYCLE, terrain=Slope(0.0525), steps=5, t_max=1.0)
    assert sim.status is WalkStatus.TIME_LIMIT and len(sim.steps) == 1
    assert abs(sim.t_final - 1.0) < 1e-12 and sim.t[-1] <= 1.0


def test_samples_are_ordered_and_tag_their_step():
    sim = simulate(MODEL, *CYCLE, terrain=Slope(0.0525), steps=3, sample_dt=0.01)
    assert np.all(np.diff(sim.t) >= 0)
    assert set(np.unique(sim.step)) == {0, 1, 2, 3}
    assert sim.q.shape == sim.dq.shape == (sim.t.size, 2) == sim.stance_foot.shape


def test_a_controller_is_called_and_told_about_steps():
    calls = []

    class Damper:
        def on_step(self, index, t, q, dq):
            calls.append(index)

        def __call__(self, t, q, dq):
            return -0.5 * dq[1]

    sim = simulate(MODEL, *CYCLE, terrain=Slope(0.0525), controller=Damper(), steps=2)
    assert calls == list(range(len(sim.steps) + (0 if sim.ok else 1)))[:2]
    np.testing.assert_allclose(sim.torque, -0.5 * sim.dq[:, 1])


@pytest.mark.parametrize("kwargs,words", [
    (dict(steps=0), "steps must be an integer in"),
    (dict(steps=2.5), "steps must be an integer in"),
    (dict(t_max=float("nan")), "t_max must be a number in"),
    (dict(t_max=1e9), "t_max must be a number in"),
    (dict(rtol=0.5), "rtol must be a number in"),
    (dict(sample_dt=0.0), "sample_dt must be a number in"),
    (dict(terrain="flat"), "terrain must be a gaitcore Terrain"),
    (dict(stance_foot_x=0.7, terrain=SteppingStones([0.0], [0.5], [0.0])), "over a gap"),
])
def test_bad_options_raise_value_errors(kwargs, words):
    with pytest.raises(ValueError, match=words):
        simulate(MODEL, *CYCLE, **kwargs)


@pytest.mark.parametrize("q,dq,words", [
    ([0.0, -1.0], [0, 0], "q0\\[0\\]"),
    ([1.0, 0.5], [0, 0], "q0\\[1\\]"),
    ([1.0, -2.0], [float("inf"), 0], "finite"),
    ([1.0], [0, 0], "shape"),
])
def test_infeasible_starts_raise_value_errors(q, dq, words):
    with pytest.raises(ValueError, match=words):
        simulate(MODEL, q, dq)


def test_guard_rule_validates():
    with pytest.raises(ValueError, match="min_step_length"):
        GuardRule(min_step_length=-1.0)
    assert math.isclose(GuardRule().min_step_length, 0.05)


@pytest.mark.parametrize("terrain", [Slope(0.0525), Flat()], ids=["slope", "flat"])
def test_no_foot_strike_is_missed_between_integrator_steps(terrain):
    """A swing foot that dips into the ground and out again inside one integrator step
    is still a foot strike: densely sampled, the foot never stands below the surface
    ahead of the guard line before the impact the simulator reports."""
    rng = np.random.default_rng(12)
    rule = GuardRule()
    dipped = 0
    for _ in range(24):
        x = np.array([-0.2, 0.3, 1.0, 0.4]) + rng.uniform([-0.1, -0.1, -0.3, -1.5],
                                                          [0.1, 0.1, 0.5, 1.5])
        sim = simulate(MODEL, *from_drake(x), terrain=terrain, steps=2, sample_dt=2e-4)
        for rec in sim.steps:
            during = (sim.step == rec.index) & (sim.t < rec.t_impact - 1e-9)
            pts = MODEL.points(sim.q[during], sim.stance_foot[during])["swing_foot"]
            ahead = pts[:, 0] >= sim.stance_foot[during][:, 0] + rule.min_step_length
            gap = pts[:, 1] - terrain.contact_height(pts[:, 0])
            assert np.all(gap[ahead] >= -1e-9), "the foot went into the ground unseen"
            dipped += bool(np.any(gap[ahead] < 2e-3))
    assert dipped > 0, "no start came close to the ground: the test proves nothing"


def test_step_records_are_the_constructors_records_and_stay_frozen():
    """The compiled engine's fast record builder makes exactly what ``StepRecord(*row)``
    makes: the same field objects, the same frozen dataclass."""
    import dataclasses
    import pickle

    from gaitcore.hybrid.simulate import StepRecord, step_records

    sim = simulate(MODEL, *CYCLE, terrain=Slope(0.0525), steps=3, sample_dt=None)
    names = [f.name for f in dataclasses.fields(StepRecord)]
    rows = [[getattr(r, name) for name in names] for r in sim.steps]
    fast = step_records(*map(list, zip(*rows, strict=True)))
    for rec, row in zip(fast, rows, strict=True):
        slow = StepRecord(*row)
        assert type(rec) is StepRecord
        assert vars(rec).keys() == vars(slow).keys()
        assert all(getattr(rec, n) is getattr(slow, n) for n in names)
        with pytest.raises(dataclasses.FrozenInstanceError):
            rec.t_impact = 0.0  # type: ignore[misc]
        assert rec.duration == slow.duration and rec.step_length == slow.step_length
        back = pickle.loads(pickle.dumps(rec))  # results cross to and from worker processes
        assert all(np.array_equal(getattr(back, n), getattr(slow, n)) for n in names)
    columns = list(map(list, zip(*rows, strict=True)))
    with pytest.raises(AssertionError):  # one list per field
        step_records(*columns, columns[0])
    with pytest.raises(ValueError):  # of equal lengths
        step_records(*columns[:-1], columns[-1][:-1])
