"""Crossing stepping stones: footholds only where there is ground.

The story: a seeded row of stones with gaps between them. The planner may put a foot
only on a stone, a margin away from its edges, and the swing foot must clear every
stone it passes; a foot that came down in a gap would be a forbidden foothold in the
simulation. The plan is walked in the full hybrid simulation.

Run: ``python examples/stepping_stones.py [--seed N] [--fast]``.
"""

from __future__ import annotations

import argparse

import numpy as np

from gaitcore import CompassGait, random_stones
from gaitcore.planning.execute import execute
from gaitcore.planning.library import LibrarySpec, build_library
from gaitcore.planning.search import Goal, PlanStart, plan


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seed", type=int, default=3, help="course seed")
    parser.add_argument("--fast", action="store_true", help="a smaller library and course")
    args = parser.parse_args(argv)
    spec = LibrarySpec(step_lengths=(0.2, 0.25, 0.3, 0.35, 0.4, 0.45),
                       height_changes=(0.0,), shapes=((-0.3, -0.3), (-0.6, -0.45)))
    goal_x = 2.5 if args.fast else 6.0
    lib = build_library(CompassGait.heavy_hip(), spec)
    stones = random_stones(seed=args.seed, length=goal_x + 2, stone_length=(0.3, 0.6),
                           gap=(0.05, 0.15), height_change=(0.0, 0.0))
    gaps = stones.starts[1:] - stones.ends[:-1]
    print(f"{stones.starts.size} stones; gaps {np.round(gaps, 3)[:6].tolist()} …")
    c = lib.configuration_of(0.3, 0.0)
    k = np.flatnonzero((lib.start == c) & (lib.end == c) & lib.feasible)
    start = PlanStart(-0.3, c, float(0.5 * (lib.z_lo[k].max() + lib.z_hi[k].min())))
    p = plan(lib, stones, start, Goal(x=goal_x), planner="best_first_viability", time_limit=10)
    print(f"plan: {p.message} ({p.nodes_expanded} nodes, {p.wall_time * 1e3:.1f} ms)")
    if p.ok:
        on = stones.landable(p.footholds[:, 0])
        print(f"  footholds {np.round(p.footholds[:, 0], 3).tolist()}; all on stones: {on.all()}")
        run = execute(lib, stones, start, Goal(x=goal_x), planner="best_first_viability",
                      sample_dt=None)
        print(f"walked: {run.message}; max impact-speed error {run.max_speed_error:.1e}")


if __name__ == "__main__":
    main()
