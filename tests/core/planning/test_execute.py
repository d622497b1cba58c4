"""Receding-horizon execution: plans are walked by the full hybrid simulation."""

import time

import numpy as np
import pytest

from gaitcore import Flat, random_blocks
from gaitcore.planning.execute import (
    PLAN_BUDGET,
    ExecutionStatus,
    execute,
    perturbed,
    start_state,
)
from gaitcore.planning.search import Goal, PlanStart
from tests.planning_fixtures import start_speed


@pytest.fixture(scope="module")
def library(planning_library):
    return planning_library


def course(seed: int):
    return random_blocks(seed=seed, length=4.0, height_change=(-0.025, 0.025),
                         height_step=0.025, max_height=0.025)


@pytest.mark.slow
def test_plans_on_twenty_seeded_block_courses_are_walked_to_the_goal(library):
    """Every course on which the planner finds a plan is walked to the goal, and the
    closed form predicts θ̇ at every impact to 1 % (in fact ~1e-10: the constraint is
    held by a high-gain controller and every pair is impact-invariant)."""
    start = PlanStart(-0.9, library.configuration_of(0.3, 0.0), start_speed(library, 0.3))
    walked, errors = 0, []
    for seed in range(40):
        run = execute(library, course(seed), start, Goal(x=3.0),
                      planner="best_first_viability", sample_dt=None)
        assert run.status is not ExecutionStatus.WALK_FAILED, run.message
        if run.ok:
            walked += 1
            errors.append(run.max_speed_error)
            np.testing.assert_allclose([s.foothold for s in run.steps],
                                       [s.planned_foothold for s in run.steps], atol=1e-6)
            assert run.footholds[-1, 0] >= 3.0 - 1e-9
        if walked >= 20:
            break
    assert walked >= 20, f"only {walked} of the first 40 courses walked"
    assert max(errors) < 0.01


def test_the_joined_trajectory_is_continuous_and_tagged(library):
    start = PlanStart(0.0, library.configuration_of(0.3, 0.0), start_speed(library, 0.3))
    run = execute(library, Flat(), start, Goal(steps=6))
    assert run.ok and len(run.steps) == 6 and len(run.simulation.steps) == 6
    sim = run.simulation
    assert np.all(np.diff(sim.t) >= 0) and set(np.unique(sim.step)) <= set(range(7))
    impacts = [r.t_impact for r in sim.steps]
    assert np.all(np.diff(impacts) > 0)
    np.testing.assert_allclose([r.foothold for r in sim.steps], run.footholds[1:], atol=1e-12)


def test_the_start_state_lies_on_every_successor_constraint(library):
    a = library.configuration_of(0.35, 0.0)
    q, dq = start_state(library, a, 1.2)
    assert dq[0] == pytest.approx(np.sqrt(1.2))
    for k in library.successors(a)[::5]:
        c = library.constraint(k)
        np.testing.assert_allclose(q, c.configuration(c.theta0), atol=1e-12)
        np.testing.assert_allclose(dq / dq[0], c.tangent(c.theta0), atol=1e-9)


def test_disturbances_are_reported_not_raised(library):
    start = PlanStart(-0.9, library.configuration_of(0.3, 0.0), start_speed(library, 0.3))
    run = execute(library, course(1), start, Goal(x=3.0), terrain_noise=0.003,
                  velocity_noise=0.02, seed=4)
    assert run.status in set(ExecutionStatus)
    assert run.message
    noisy = perturbed(course(1), 0.003, np.random.default_rng(0))
    assert not np.array_equal(noisy.heights, course(1).heights)
    with pytest.raises(ValueError, match="terrain noise needs"):
        perturbed(Flat(), 0.01, np.random.default_rng(0))


@pytest.mark.parametrize("kwargs,words", [
    (dict(max_steps=0), "max_steps"),
    (dict(terrain_noise=-1.0), "terrain_noise"),
    (dict(horizon=0), "horizon"),
])
def test_bad_execution_options_raise(library, kwargs, words):
    with pytest.raises(ValueError, match=words):
        execute(library, Flat(), PlanStart(0.0, 0, 1.0), Goal(x=1.0), **kwargs)


class _SlowClock:
    """``time.perf_counter`` of a machine so slow (or so loaded) that 10 s pass between
    any two readings: every wall-clock limit below 10 s has passed at its first check."""

    def __init__(self):
        self.now = 0.0

    def __call__(self):
        self.now += 10.0
        return self.now


def _outcome(run):
    return (run.status, [s.primitive for s in run.steps],
            [s.plan_nodes for s in run.steps], run.footholds.tobytes())


def test_the_outcome_does_not_depend_on_the_machines_speed(library, monkeypatch):
    """Replanning is bounded by expanded nodes, not by the wall clock: the same course
    walked on a machine whose clock runs 10 s per reading plans the same primitives,
    expands the same nodes and lands on the same footholds, bit for bit. (Under the
    planner's default 5 s wall-clock limit every replanning gave up at once.)"""
    start = PlanStart(-0.9, library.configuration_of(0.3, 0.0), start_speed(library, 0.3))
    normal = execute(library, course(2), start, Goal(x=1.5),
                     planner="best_first_viability", sample_dt=None)
    assert normal.ok and len(normal.steps) >= 5, normal.message
    monkeypatch.setattr(time, "perf_counter", _SlowClock())
    slow = execute(library, course(2), start, Goal(x=1.5),
                   planner="best_first_viability", sample_dt=None)
    assert _outcome(slow) == _outcome(normal)
    assert min(s.plan_wall_time for s in slow.steps) >= 10.0   # the clock was slow


def test_a_wall_clock_limit_is_only_there_when_asked_for(library, monkeypatch):
    """``plan_options={"time_limit": …}`` bounds each replanning by wall seconds, and on
    the slow machine the first one gives up: the run fails its planning, with a status."""
    start = PlanStart(-0.9, library.configuration_of(0.3, 0.0), start_speed(library, 0.3))
    assert PLAN_BUDGET["time_limit"] is None
    monkeypatch.setattr(time, "perf_counter", _SlowClock())
    run = execute(library, course(2), start, Goal(x=1.5), planner="best_first_viability",
                  sample_dt=None, plan_options={"time_limit": 5.0})
    assert run.status is ExecutionStatus.PLANNING_FAILED and not run.steps
    assert "time_limit" in run.message
