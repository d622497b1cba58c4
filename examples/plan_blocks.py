"""Planning footsteps over random blocks, then walking the plan.

The story: build a library of Bézier motion primitives for the heavy-hip compass gait
(every pair of foot configurations, each with its closed-form Γ, Ψ, admissible speed
interval and impact factor δ), draw a seeded course of blocks, and compare the four
planners on it — no ODE is integrated while planning. Then execute with a receding
horizon: walk the first planned step in the full hybrid simulation, measure, replan.
The closed form predicts every impact speed the simulation produces.

Run: ``python examples/plan_blocks.py [--seed N] [--fast]``.
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from gaitcore import CompassGait, random_blocks
from gaitcore.planning.execute import execute
from gaitcore.planning.library import LibrarySpec, build_library
from gaitcore.planning.search import PLANNERS, Goal, PlanStart, plan


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seed", type=int, default=1, help="course seed")
    parser.add_argument("--fast", action="store_true", help="a smaller library and course")
    args = parser.parse_args(argv)
    spec = (LibrarySpec(step_lengths=(0.25, 0.3, 0.35, 0.4), height_changes=(-0.025, 0, 0.025))
            if args.fast else LibrarySpec())
    goal_x = 3.0 if args.fast else 8.0

    t0 = time.perf_counter()
    lib = build_library(CompassGait.heavy_hip(), spec)
    print(f"library: {len(lib)} primitives ({lib.feasible.sum()} feasible) in "
          f"{time.perf_counter() - t0:.2f} s")
    course = random_blocks(seed=args.seed, length=goal_x + 2, height_change=(-0.025, 0.025),
                           height_step=0.025, max_height=0.025)
    print(f"course {args.seed}: risers at {np.round(course.risers()[:8], 2).tolist()} …")
    c = lib.configuration_of(0.3, 0.0)
    k = np.flatnonzero((lib.start == c) & (lib.end == c) & lib.feasible)
    start = PlanStart(-0.9, c, float(0.5 * (lib.z_lo[k].max() + lib.z_hi[k].min())))

    print(f"\n{'planner':22s} {'status':10s} {'steps':>5s} {'nodes':>7s} {'ms':>8s}")
    for name in PLANNERS:
        p = plan(lib, course, start, Goal(x=goal_x), planner=name, time_limit=5.0)
        print(f"{name:22s} {p.status.value:10s} {p.steps:5d} {p.nodes_expanded:7d} "
              f"{p.wall_time * 1e3:8.1f}")

    run = execute(lib, course, start, Goal(x=goal_x), planner="best_first_viability",
                  sample_dt=None)
    print(f"\nreceding horizon: {run.message}")
    for s in run.steps[:6]:
        print(f"  step {s.index}: foothold {np.round(s.foothold, 3)}  θ̇⁻ predicted "
              f"{s.predicted_theta_dot:.6f}, simulated {s.simulated_theta_dot:.6f}")
    print(f"  largest relative error of the predicted impact speeds: {run.max_speed_error:.1e}")


if __name__ == "__main__":
    main()
