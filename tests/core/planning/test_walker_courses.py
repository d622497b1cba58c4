"""The five-link RABBIT over seeded ±5 cm block courses (the planner benchmark's): with
torso-lean shapes (one far back, to brake before a drop), the step-down posture, short
steps and the rough-ground shaping of every primitive, every course on which the
exact terrain-aware recursion says a plan exists is walked to the goal by
receding-horizon execution in the full simulation.

Five optimal gaits and a 2500-primitive library take several minutes: the module is
slow."""

import numpy as np
import pytest

from gaitcore import random_blocks
from gaitcore.model.presets import walker_preset
from gaitcore.planning.execute import execute
from gaitcore.planning.search import Goal, PlanStart
from gaitcore.planning.viability import viability_map
from gaitcore.planning.walker_library import GaitLibrarySpec, build_walker_library, flat_start
from gaitcore.vhc.optimize import GaitLimits

pytestmark = pytest.mark.slow

WALKER = walker_preset("rabbit")
SPEC = GaitLibrarySpec(step_lengths=(0.2, 0.25, 0.3, 0.35, 0.4),
                       shapes=((1.0, -0.3), (1.0, -0.15), (1.0, 0.0), (1.0, 0.15)),
                       hip_drop=1.0, torque_limit=150.0,
                       limits=GaitLimits(mu=0.6, min_clearance=0.1, torque_limits=150.0),
                       stance_rate=0.05, elevation=4, smooth_ends=("start", "end"))


def course(seed):
    return random_blocks(seed=seed, length=60.0, block_length=(0.4, 1.0),
                         height_change=(-0.05, 0.05), height_step=0.025, max_height=0.05,
                         run_up=3.0)


def test_every_viable_course_is_walked_to_the_goal():
    """The walked footholds are the planned ones (to 1e-6 m) and the closed form predicts
    every pre-impact θ̇ to 1e-6: the plan is what the walker does."""
    lib = build_walker_library(WALKER, SPEC, workers=2)
    c, z = flat_start(lib, 0.35)
    start = PlanStart(0.1 - 3.0, c, z)
    walked = 0
    for seed in range(40):
        terrain = course(seed)
        if not viability_map(lib, terrain, start.x, 10.0).contains(start.x, c, z):
            continue
        run = execute(lib, terrain, start, Goal(x=10.0), planner="best_first_viability",
                      sample_dt=None, plan_options={"time_limit": None}, walker=WALKER)
        assert run.ok, f"seed {seed}: {run.message}"
        assert run.max_speed_error < 1e-6
        np.testing.assert_allclose([s.foothold for s in run.steps],
                                   [s.planned_foothold for s in run.steps], atol=1e-6)
        walked += 1
    # Without the rough-ground shaping (stance_rate, elevation, smooth_ends) the same
    # walker had a plan on 2 of the first 20: its step-down primitives were lost to the
    # stance-link rule or to friction right after the impact.
    assert walked >= 36, f"only {walked} of the first 40 courses are viable"
