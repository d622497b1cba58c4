"""Receding-horizon execution: plans are walked by the full hybrid simulation."""

import numpy as np
import pytest

from gaitcore import Flat, random_blocks
from gaitcore.planning.execute import ExecutionStatus, execute, perturbed, start_state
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
