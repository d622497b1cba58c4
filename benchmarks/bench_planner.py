"""Benchmark: footstep planners over seeded block courses, and library generation.

For each planner, on the same seeded courses and goals: success rate, median and p95
planning wall time, median nodes expanded, for libraries of ~100 and ~1000 primitives.
Courses: blocks 0.4–1.0 m long with height changes in 2.5 cm steps up to ±5 cm (heights
within ±5 cm), goals x = 10 m and 100 footsteps; and a milder course (heights within
±2.5 cm), goal x = 3 m. Then the library generation time on all cores against one
process (the baseline, same run), and the receding-horizon success rate in the full
simulation.

Run: ``python benchmarks/bench_planner.py [--courses N] [--execute N]``.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _timing import median_seconds

from gaitcore import CompassGait, random_blocks
from gaitcore.execute import execute
from gaitcore.planner import PLANNERS, Goal, Start, plan
from gaitcore.primitives import LibrarySpec, build_library

MODEL = CompassGait.heavy_hip()
HEIGHTS = (-0.05, -0.025, 0.0, 0.025, 0.05)
LIBRARIES = {
    "100 (2 lengths × 5 heights, 1 shape)": LibrarySpec(
        step_lengths=(0.3, 0.4), height_changes=HEIGHTS, shapes=((-0.6, -0.45),)),
    "900 (6 lengths × 5 heights, 1 shape)": LibrarySpec(shapes=((-0.6, -0.45),)),
}
#: name → (largest height change, height band, goals)
COURSES = {
    "±5 cm": (0.05, 0.05, (("x = 10 m", Goal(x=10.0)), ("100 steps", Goal(steps=100)))),
    "±2.5 cm": (0.025, 0.025, (("x = 3 m", Goal(x=3.0)),)),
}


def course(seed: int, change: float, band: float):
    return random_blocks(seed=seed, length=40.0, block_length=(0.4, 1.0),
                         height_change=(-change, change), height_step=0.025, max_height=band)


def start_for(lib) -> Start:
    c = lib.configuration_of(0.3, 0.0)
    k = np.flatnonzero((lib.start == c) & (lib.end == c) & lib.feasible)
    return Start(-0.9, c, float(0.5 * (lib.z_lo[k].max() + lib.z_hi[k].min())))


def planner_table(n_courses: int) -> None:
    print(f"Planning, {n_courses} seeded courses per row, time limit 1 s, walker heavy_hip")
    print(f"{'library':38s} {'course':8s} {'goal':9s} {'planner':22s} {'success':>8s} "
          f"{'p50 ms':>8s} {'p95 ms':>8s} {'nodes':>7s}")
    for name, spec in LIBRARIES.items():
        lib = build_library(MODEL, spec)
        start = start_for(lib)
        for cname, (change, band, goals) in COURSES.items():
            for gname, goal in goals:
                for p in PLANNERS:
                    runs = [plan(lib, course(s, change, band), start, goal, planner=p,
                                 time_limit=1.0) for s in range(n_courses)]
                    ms = np.array([r.wall_time for r in runs]) * 1e3
                    ok = sum(r.ok for r in runs)
                    print(f"{name:38s} {cname:8s} {gname:9s} {p:22s} {ok:4d}/{n_courses:<3d} "
                          f"{np.median(ms):8.1f} {np.percentile(ms, 95):8.1f} "
                          f"{int(np.median([r.nodes_expanded for r in runs])):7d}", flush=True)


def generation_table() -> None:
    spec = LIBRARIES["900 (6 lengths × 5 heights, 1 shape)"]
    serial = median_seconds(lambda: build_library(MODEL, spec, workers=1), repeats=3)
    parallel = median_seconds(lambda: build_library(MODEL, spec), repeats=3)
    print("\nLibrary generation, 900 primitives (median of 3)")
    print(f"  1 process (baseline): {serial:.2f} s   all cores: {parallel:.2f} s   "
          f"speed-up {serial / parallel:.2f}×")
    full = median_seconds(lambda: build_library(MODEL, LibrarySpec()), repeats=1, warmup=0)
    print(f"  default library, 3600 primitives, all cores: {full:.2f} s")


def execution_table(n: int) -> None:
    lib = build_library(MODEL, LIBRARIES["900 (6 lengths × 5 heights, 1 shape)"])
    start = start_for(lib)
    print(f"\nReceding horizon in the full simulation, {n} courses, 900-primitive library, "
          "best_first_viability, horizon 10 steps")
    for cname, (change, band, goals) in COURSES.items():
        goal = goals[0][1]
        t0, ok, errs = time.perf_counter(), 0, []
        for s in range(n):
            run = execute(lib, course(s, change, band), start, goal,
                          planner="best_first_viability", horizon=10, sample_dt=None,
                          plan_options={"time_limit": 1.0})
            ok += run.ok
            errs.append(run.max_speed_error)
        print(f"  {cname:8s} {goals[0][0]}: {ok}/{n} walked to the goal; max |θ̇ predicted − "
              f"simulated| / θ̇ "
              f"= {max(errs):.1e}; {time.perf_counter() - t0:.0f} s")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--courses", type=int, default=20, help="courses per planner row")
    parser.add_argument("--execute", type=int, default=100, help="courses for execution")
    args = parser.parse_args()
    planner_table(args.courses)
    generation_table()
    execution_table(args.execute)


if __name__ == "__main__":
    main()
