"""Benchmark: motion-primitive libraries for general walkers, and planning with them.

For the five-link RABBIT (and the three-link torso walker with ``--walkers``): the time to
find the optimal flat gaits (one per step length, each warm-started from the previous;
read back from the gait cache, :mod:`gaitcore.planning.gait_cache`, when an earlier run
stored them), the time to design and analyse every primitive on all cores (with
``--baseline`` also on one process, the baseline, in the same run), the library's size in
primitives and on disk; then, on the same seeded courses as ``bench_planner.py``
(``--courses`` of them, x = 10 m), how many are viable (a plan exists: the terrain-aware
recursion is exact) and how many the ``best_first_viability`` planner plans, with the
compass gait's default library on the same courses for comparison; then receding-horizon
execution in the full simulation on ``--execute`` of the ±5 cm courses, each walker and
the compass gait in the same run, the courses shared out over a pool of ``--jobs``
processes: per walker the courses walked, the courses viable, the median CPU time per
course (viability map and execution, in the worker) and why each miss missed.

Every plan is bounded by expanded nodes, never by the wall clock
(:data:`gaitcore.planning.execute.PLAN_BUDGET`): the counts do not depend on the load.

Run: ``nice -n 10 python benchmarks/bench_walker_library.py [--courses N] [--execute N]
[--walkers rabbit,three_link] [--jobs N] [--gait-cache DIR] [--baseline]``.
"""

from __future__ import annotations

import argparse
import multiprocessing
import os
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from bench_planner import MODEL, _target, course, start_for

from gaitcore.hybrid.warmup import warm_up
from gaitcore.model.presets import walker_preset
from gaitcore.planning.execute import PLAN_BUDGET, execute
from gaitcore.planning.library import LibrarySpec, build_library
from gaitcore.planning.search import Goal, PlanStart, plan
from gaitcore.planning.viability import viability_map
from gaitcore.planning.walker_library import (
    GaitLibrarySpec,
    build_walker_library,
    flat_start,
    optimal_gaits,
)
from gaitcore.vhc.optimize import GaitLimits

SPECS = {
    # Five step lengths, the torso leaned back twice as far, back, upright and forward
    # (speeds to choose from: the far lean brakes before a 5 cm drop), the hip lowered
    # with a lower foothold (less height to fall through); every primitive raised to
    # degree 9, leaving and reaching the impacts without curvature (else friction fails
    # there at speed), the stance shin kept turning forward.
    "rabbit": GaitLibrarySpec(step_lengths=(0.2, 0.25, 0.3, 0.35, 0.4),
                              shapes=((1.0, -0.3), (1.0, -0.15), (1.0, 0.0), (1.0, 0.15)),
                              hip_drop=1.0, torque_limit=150.0, limits=GaitLimits(
                                  mu=0.6, min_clearance=0.1, torque_limits=150.0),
                              stance_rate=0.05, elevation=4, smooth_ends=("start", "end")),
    "three_link": GaitLibrarySpec(speed=0.5, limits=GaitLimits(swing_path=False)),
}
RUN_UP = 3.0


#: The execution pool's libraries and starts, set before the pool forks (its workers
#: inherit them instead of receiving a library per course).
_LIBS: dict = {}


def _load() -> str:
    one, five, fifteen = os.getloadavg()
    return f"load average {one:.1f} / {five:.1f} / {fifteen:.1f}"


def generate(name: str, cache: str | None, baseline: bool):
    walker, spec = walker_preset(name), SPECS[name]
    t0, c0 = time.perf_counter(), time.process_time()
    gaits = optimal_gaits(walker, spec, cache=cache)
    t_opt, c_opt = time.perf_counter() - t0, time.process_time() - c0
    t_serial = None
    if baseline:
        t0 = time.perf_counter()
        build_walker_library(walker, spec, gaits=gaits, workers=1)
        t_serial = time.perf_counter() - t0
    t0 = time.perf_counter()
    lib = build_walker_library(walker, spec, gaits=gaits)
    t_par = time.perf_counter() - t0
    with tempfile.TemporaryDirectory() as d:
        size = lib.save(Path(d) / "lib.npz").stat().st_size
    serial = "" if t_serial is None else (
        f"{t_serial:.1f} s on 1 process (baseline), ")
    ratio = "" if t_serial is None else f" ({t_serial / t_par:.2f}×)"
    print(f"{name}: {len(spec.step_lengths)} optimal gaits {t_opt:.1f} s wall, "
          f"{c_opt:.1f} s CPU (gait cache: {'off' if cache is None else cache}); "
          f"{len(lib)} primitives ({int(lib.feasible.sum())} feasible) analysed in "
          f"{serial}{t_par:.1f} s on all cores{ratio}; total {t_opt + t_par:.1f} s; "
          f"{size / 1e6:.2f} MB; {_load()}", flush=True)
    return lib


def courses_table(libs: dict, n: int) -> None:
    if n <= 0:
        return
    print(f"\nPlanning on {n} seeded courses per row (bench_planner's), goal x = 10 m, "
          f"best_first_viability, at most {PLAN_BUDGET['max_nodes']} nodes")
    for cname, (change, band) in {"±2.5 cm": (0.025, 0.025), "±5 cm": (0.05, 0.05)}.items():
        terrains = [course(s, change, band) for s in range(n)]
        for name, (lib, start) in libs.items():
            viable, ok, maps = 0, 0, []
            for t in terrains:
                t0 = time.process_time()
                vmap = viability_map(lib, t, start.x, _target(start, Goal(x=10.0), lib))
                maps.append(time.process_time() - t0)
                viable += bool(vmap.contains(start.x, start.configuration, start.z))
                ok += plan(lib, t, start, Goal(x=10.0), planner="best_first_viability",
                           **PLAN_BUDGET).ok
            print(f"  {cname:8s} {name:34s} viable {viable:3d}/{n}  planned {ok:3d}/{n}  "
                  f"map p50 {np.median(maps) * 1e3:.1f} ms CPU", flush=True)


def _execute_one(job: tuple[str, int]) -> tuple[str, int, bool, bool, str, float, float]:
    """One ±5 cm course, in a pool worker: (walker, seed, viable, walked, why, CPU s,
    max relative θ̇ error)."""
    name, seed = job
    lib, start = _LIBS[name]
    terrain = course(seed, 0.05, 0.05)
    c0 = time.process_time()
    vmap = viability_map(lib, terrain, start.x, _target(start, Goal(x=10.0), lib))
    viable = bool(vmap.contains(start.x, start.configuration, start.z))
    run = execute(lib, terrain, start, Goal(x=10.0), planner="best_first_viability",
                  sample_dt=None)
    cpu = time.process_time() - c0
    why = "" if run.ok else f"{run.status.value}: {run.message}"
    err = run.max_speed_error if run.steps else float("nan")
    return name, seed, viable, run.ok, why, cpu, err


def execution_table(libs: dict, n: int, jobs: int) -> None:
    """Receding horizon in the full simulation (the compass gait's constraint controller,
    a general walker's HZD controller), replanning to the goal after every step; the
    walkers' courses interleaved on one pool, so each meets the same load."""
    if n <= 0:
        return
    print(f"\nReceding horizon in the full simulation, {n} seeded ±5 cm courses, x = 10 m, "
          f"best_first_viability, at most {PLAN_BUDGET['max_nodes']} nodes per plan, "
          f"{jobs} processes (nice {os.nice(0)}); {_load()}", flush=True)
    _LIBS.clear()
    _LIBS.update(libs)
    t0 = time.perf_counter()
    work = [(name, seed) for seed in range(n) for name in libs]
    results = []
    with multiprocessing.get_context("fork").Pool(jobs) as pool:
        for r in pool.imap(_execute_one, work, chunksize=1):
            results.append(r)
            print(f"    {len(results):3d}/{len(work)} seed {r[1]:3d} {r[0]:38s} "
                  f"{'walked' if r[3] else 'missed'} ({'viable' if r[2] else 'not viable'}), "
                  f"{r[5]:.1f} s CPU", flush=True)
    wall = time.perf_counter() - t0
    for name in libs:
        mine = [r for r in results if r[0] == name]
        ok = sum(r[3] for r in mine)
        viable = sum(r[2] for r in mine)
        cpu = np.array([r[5] for r in mine])
        errs = [r[6] for r in mine if np.isfinite(r[6])]
        print(f"  {name:38s} walked to the goal {ok}/{n} ({100 * ok / n:.0f} %); viable "
              f"{viable}/{n}; CPU per course p50 {np.median(cpu):.2f} s (max "
              f"{cpu.max():.2f} s); max |θ̇ predicted − simulated| / θ̇ = "
              f"{max(errs, default=float('nan')):.1e}", flush=True)
        for _, seed, v, walked, why, c, _ in mine:
            if not walked:
                print(f"    seed {seed:3d} ({'viable' if v else 'not viable'}, {c:.1f} s "
                      f"CPU): {why}", flush=True)
    print(f"  {wall:.0f} s wall for {len(work)} courses; {_load()}", flush=True)


def _default_cache() -> str:
    root = os.environ.get("XDG_CACHE_HOME") or os.path.join(os.path.expanduser("~"), ".cache")
    return os.path.join(root, "gaitcore", "gaits")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--courses", type=int, default=20)
    parser.add_argument("--walkers", default="rabbit")
    parser.add_argument("--execute", type=int, default=100, help="courses for execution")
    parser.add_argument("--jobs", type=int, default=os.cpu_count() or 1,
                        help="processes for the execution (default: all cores)")
    parser.add_argument("--gait-cache", default=_default_cache(),
                        help="directory of the optimal gaits' cache ('' for none)")
    parser.add_argument("--baseline", action="store_true",
                        help="also analyse the primitives on one process (the baseline)")
    args = parser.parse_args()
    # Compiled (or loaded) once here, so that the execution's workers inherit the kernels.
    print(f"kernels ready in {warm_up():.1f} s; {_load()}; nice {os.nice(0)}", flush=True)
    libs = {}
    for name in args.walkers.split(","):
        lib = generate(name, args.gait_cache or None, args.baseline)
        try:
            c, z = flat_start(lib, 0.35)
        except ValueError as err:  # a library nothing can start walking on is left out
            print(f"  {name}: left out of the tables, {err} ({int(lib.feasible.sum())} of "
                  f"{len(lib)} primitives feasible)", flush=True)
            continue
        libs[f"{name} ({len(lib)} primitives)"] = (lib, PlanStart(0.1 - RUN_UP, c, z))
    compass = build_library(MODEL, LibrarySpec())
    libs["compass heavy_hip (3600, the default)"] = (compass, start_for(compass))
    courses_table(libs, args.courses)
    execution_table(libs, args.execute, max(1, args.jobs))


if __name__ == "__main__":
    main()
