"""Benchmark: footstep planners over seeded block courses, and library generation.

For each planner, on the same seeded courses and goals: success rate, median and p95
planning wall time, median nodes expanded, for libraries of ~100 and ~1000 primitives,
the 3600-primitive default (four shapes) and one of 7200 (eight shapes). Courses: blocks
0.4–1.0 m long with height changes in 2.5 cm steps up to ±5 cm (heights within ±5 cm),
goals x = 10 m and 100 footsteps; and milder courses (heights within ±2.5 cm), the same
goals. Each course has 3 m of flat run-up; the walker starts 2.9 m before the first
block.

``viable`` counts the courses on which a plan exists at all for that library: the
terrain-aware backward recursion (:mod:`gaitcore.planning.viability`) is exact, so a course it
rejects has no plan in the library, and no planner can do better. Its time ("map") is
spent once per terrain and goal, with the compiled kernels (wall time, and its CPU time:
the machine may be shared), against the numpy path
(``compiled=False``, the same map) timed on the same courses in the same run;
``best_first_viability`` is timed with the map built (first plan, time limit 10 s) and
reused (a replan, 1 s), in wall and CPU time.

Then the library generation time on all cores against one process (the baseline, same
run), and the receding-horizon success rate in the full simulation.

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
from gaitcore.planning.execute import execute
from gaitcore.planning.library import LibrarySpec, build_library
from gaitcore.planning.search import PLANNERS, Goal, PlanStart, plan
from gaitcore.planning.viability import viability_map

MODEL = CompassGait.heavy_hip()
HEIGHTS = (-0.05, -0.025, 0.0, 0.025, 0.05)
STRONG = ((-1.5, -1.5),)
#: The default's four shapes and four more: more ways to place a foot and pump energy.
EIGHT = (*LibrarySpec().shapes, (-0.3, -0.9), (-1.2, -2.4), (-2.4, -1.2), (-3.0, -3.0))
LIBRARIES = {
    "100 (2 lengths × 5 heights, 1 shape)": LibrarySpec(
        step_lengths=(0.3, 0.4), height_changes=HEIGHTS, shapes=STRONG),
    "900 (6 lengths × 5 heights, 1 shape)": LibrarySpec(shapes=STRONG),
    "3600 (the default: 6 × 5, 4 shapes)": LibrarySpec(),
    "7200 (6 × 5, 8 shapes)": LibrarySpec(shapes=EIGHT),
}
#: name → (largest height change, height band, goals)
COURSES = {
    "±5 cm": (0.05, 0.05, (("x = 10 m", Goal(x=10.0)), ("100 steps", Goal(steps=100)))),
    "±2.5 cm": (0.025, 0.025, (("x = 10 m", Goal(x=10.0)), ("100 steps", Goal(steps=100)))),
}
RUN_UP = 3.0


def course(seed: int, change: float, band: float):
    return random_blocks(seed=seed, length=60.0, block_length=(0.4, 1.0),
                         height_change=(-change, change), height_step=0.025, max_height=band,
                         run_up=RUN_UP)


def start_for(lib) -> PlanStart:
    """Stance 2.9 m before the first block in the 0.3 m flat configuration, at the entry
    speed of the fastest steady gait there: the highest restricted fixed point of the
    flat periodic primitives, cut to its own admissible interval."""
    c = lib.configuration_of(0.3, 0.0)
    k = np.flatnonzero((lib.start == c) & (lib.end == c) & lib.feasible)
    d2 = lib.delta[c] ** 2
    z_star = d2 * lib.psi_f[k] / (1.0 - d2 * lib.gamma_f[k])
    return PlanStart(0.1 - RUN_UP, c, float(np.clip(z_star, lib.z_lo[k], lib.z_hi[k]).max()))


def _target(start: PlanStart, goal: Goal, lib) -> float:
    if goal.x is not None:
        return goal.x
    return start.x + goal.steps * float(lib.configurations[:, 0].min())


def _row(name, cname, gname, planner, runs, n, cpu=None):
    ms = np.array([r.wall_time for r in runs]) * 1e3
    ok = sum(r.ok for r in runs)
    extra = "" if cpu is None else (f"  (CPU p50 {np.median(cpu) * 1e3:.1f} ms, "
                                    f"p95 {np.percentile(cpu, 95) * 1e3:.1f} ms)")
    print(f"{name:40s} {cname:8s} {gname:9s} {planner:28s} {ok:4d}/{n:<3d} "
          f"{np.median(ms):8.1f} {np.percentile(ms, 95):8.1f} "
          f"{int(np.median([r.nodes_expanded for r in runs])):7d}{extra}", flush=True)


def _timed(*args, **kwargs):
    """A plan and the CPU seconds it took (the machine may be shared)."""
    c0 = time.process_time()
    return plan(*args, **kwargs), time.process_time() - c0


def chosen(only: str | None) -> dict[str, LibrarySpec]:
    """The libraries whose name contains one of the comma-separated ``only`` (all: None)."""
    picks = None if only is None else only.split(",")
    return {k: v for k, v in LIBRARIES.items() if picks is None or any(p in k for p in picks)}


def planner_table(n_courses: int, only: str | None) -> None:
    print(f"Planning, {n_courses} seeded courses per row, time limit 1 s, walker heavy_hip")
    print(f"{'library':40s} {'course':8s} {'goal':9s} {'planner':28s} {'success':>8s} "
          f"{'p50 ms':>8s} {'p95 ms':>8s} {'nodes':>7s}")
    for name, spec in chosen(only).items():
        lib = build_library(MODEL, spec)
        start = start_for(lib)
        for cname, (change, band, goals) in COURSES.items():
            terrains = [course(s, change, band) for s in range(n_courses)]
            for gname, goal in goals:
                maps, cpu, slow, viable = [], [], [], 0
                for t in terrains:
                    target = _target(start, goal, lib)
                    t0 = time.perf_counter()
                    viability_map(lib, t, start.x, target, compiled=False)
                    slow.append(time.perf_counter() - t0)
                    t0, c0 = time.perf_counter(), time.process_time()
                    vmap = viability_map(lib, t, start.x, target)
                    maps.append(time.perf_counter() - t0)
                    cpu.append(time.process_time() - c0)
                    viable += bool(vmap.contains(start.x, start.configuration, start.z))
                print(f"{name:40s} {cname:8s} {gname:9s} {'(viable: a plan exists)':28s} "
                      f"{viable:4d}/{n_courses:<3d} {np.median(maps) * 1e3:8.1f} "
                      f"{np.percentile(maps, 95) * 1e3:8.1f} {'map':>7s}  (CPU p50 "
                      f"{np.median(cpu) * 1e3:.1f} ms; numpy map: "
                      f"p50 {np.median(slow) * 1e3:.1f} ms, "
                      f"{np.median(slow) / np.median(maps):.1f}× slower)", flush=True)
                for p in PLANNERS:
                    if p == "best_first_viability":
                        first, again = [], []
                        for t in terrains:
                            first.append(_timed(lib, t, start, goal, planner=p, time_limit=10.0))
                            again.append(_timed(lib, t, start, goal, planner=p, time_limit=1.0))
                        for label, runs in ((" (first)", first), (" (replan)", again)):
                            _row(name, cname, gname, p + label, [r for r, _ in runs],
                                 n_courses, cpu=[c for _, c in runs])
                        continue
                    runs = [plan(lib, t, start, goal, planner=p, time_limit=1.0)
                            for t in terrains]
                    _row(name, cname, gname, p, runs, n_courses)


def generation_table() -> None:
    spec = LIBRARIES["900 (6 lengths × 5 heights, 1 shape)"]
    serial = median_seconds(lambda: build_library(MODEL, spec, workers=1), repeats=3)
    parallel = median_seconds(lambda: build_library(MODEL, spec), repeats=3)
    print("\nLibrary generation, 900 primitives (median of 3)")
    print(f"  1 process (baseline): {serial:.2f} s   all cores: {parallel:.2f} s   "
          f"speed-up {serial / parallel:.2f}×")
    full = median_seconds(lambda: build_library(MODEL, LibrarySpec()), repeats=1, warmup=0)
    print(f"  default library, 3600 primitives, all cores: {full:.2f} s")


def execution_table(n: int, only: str | None) -> None:
    if n <= 0:
        return
    print(f"\nReceding horizon in the full simulation, {n} courses, best_first_viability "
          "replanning to the goal after every step (map reused)")
    for name, spec in chosen(only).items():
        if name.startswith("100 "):
            continue
        lib = build_library(MODEL, spec)
        start = start_for(lib)
        for cname, (change, band, goals) in COURSES.items():
            gname, goal = goals[0]
            t0, ok, viable, errs, where = time.perf_counter(), 0, 0, [], {}
            for s in range(n):
                t = course(s, change, band)
                vmap = viability_map(lib, t, start.x, _target(start, goal, lib))
                viable += bool(vmap.contains(start.x, start.configuration, start.z))
                run = execute(lib, t, start, goal, planner="best_first_viability",
                              sample_dt=None, plan_options={"time_limit": 5.0})
                ok += run.ok
                where[run.status.value] = where.get(run.status.value, 0) + 1
                if run.steps:
                    errs.append(run.max_speed_error)
            print(f"  {name}, {cname} {gname}: {ok}/{n} walked to the goal "
                  f"({viable} viable at the start); outcomes {where}; max |θ̇ predicted − "
                  f"simulated| / θ̇ = {max(errs, default=float('nan')):.1e}; "
                  f"{time.perf_counter() - t0:.0f} s",
                  flush=True)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--courses", type=int, default=20, help="courses per planner row")
    parser.add_argument("--execute", type=int, default=100, help="courses for execution")
    parser.add_argument("--libraries", metavar="TEXT",
                        help="only the libraries whose name contains TEXT (comma-separated: "
                             "any of them, e.g. 900,3600)")
    args = parser.parse_args()
    planner_table(args.courses, args.libraries)
    if args.libraries is None:
        generation_table()
    execution_table(args.execute, args.libraries)


if __name__ == "__main__":
    main()
