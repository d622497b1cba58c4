"""Benchmark: motion-primitive libraries for general walkers, and planning with them.

For the five-link RABBIT (and the three-link torso walker with ``--walkers``): the time to
find the optimal flat gaits (one per step length, each warm-started from the previous),
the time to design and analyse every primitive (one process, the baseline, against all
cores in the same run), the library's size in primitives and on disk; then, on the same
seeded courses as ``bench_planner.py`` (``--courses`` of them, x = 10 m), how many are
viable (a plan exists: the terrain-aware recursion is exact) and how many the
``best_first_viability`` planner plans, with the compass gait's default library on the
same courses for comparison; then receding-horizon execution in the full simulation on
``--execute`` of the ±5 cm courses, each walker against the compass gait in the same run.

Run: ``python benchmarks/bench_walker_library.py [--courses N] [--execute N]
[--walkers rabbit,three_link]``.
"""

from __future__ import annotations

import argparse
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from bench_planner import MODEL, _target, course, start_for

from gaitcore.model.presets import walker_preset
from gaitcore.planning.execute import execute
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


def generate(name: str):
    walker, spec = walker_preset(name), SPECS[name]
    t0 = time.perf_counter()
    gaits = optimal_gaits(walker, spec)
    t_opt = time.perf_counter() - t0
    t0 = time.perf_counter()
    build_walker_library(walker, spec, gaits=gaits, workers=1)
    t_serial = time.perf_counter() - t0
    t0 = time.perf_counter()
    lib = build_walker_library(walker, spec, gaits=gaits)
    t_par = time.perf_counter() - t0
    with tempfile.TemporaryDirectory() as d:
        size = lib.save(Path(d) / "lib.npz").stat().st_size
    print(f"{name}: {len(spec.step_lengths)} optimal gaits {t_opt:.1f} s; "
          f"{len(lib)} primitives ({int(lib.feasible.sum())} feasible) analysed in "
          f"{t_serial:.1f} s on 1 process (baseline), {t_par:.1f} s on all cores "
          f"({t_serial / t_par:.2f}×); total {t_opt + t_par:.1f} s; {size / 1e6:.2f} MB",
          flush=True)
    return lib


def courses_table(libs: dict, n: int) -> None:
    print(f"\nPlanning on {n} seeded courses per row (bench_planner's), goal x = 10 m, "
          "best_first_viability, time limit 10 s")
    for cname, (change, band) in {"±2.5 cm": (0.025, 0.025), "±5 cm": (0.05, 0.05)}.items():
        terrains = [course(s, change, band) for s in range(n)]
        for name, (lib, start) in libs.items():
            viable, ok, maps = 0, 0, []
            for t in terrains:
                t0 = time.perf_counter()
                vmap = viability_map(lib, t, start.x, _target(start, Goal(x=10.0), lib))
                maps.append(time.perf_counter() - t0)
                viable += bool(vmap.contains(start.x, start.configuration, start.z))
                ok += plan(lib, t, start, Goal(x=10.0), planner="best_first_viability",
                           time_limit=10.0).ok
            print(f"  {cname:8s} {name:34s} viable {viable:3d}/{n}  planned {ok:3d}/{n}  "
                  f"map p50 {np.median(maps) * 1e3:.1f} ms", flush=True)


def execution_table(libs: dict, n: int) -> None:
    """Receding horizon in the full simulation (the compass gait's constraint controller,
    a general walker's HZD controller), replanning to the goal after every step."""
    if n <= 0:
        return
    print(f"\nReceding horizon in the full simulation, {n} seeded ±5 cm courses, x = 10 m, "
          "best_first_viability")
    for name, (lib, start) in libs.items():
        t0, ok, outcomes, errs = time.perf_counter(), 0, {}, []
        for seed in range(n):
            run = execute(lib, course(seed, 0.05, 0.05), start, Goal(x=10.0),
                          planner="best_first_viability", sample_dt=None,
                          plan_options={"time_limit": 5.0})
            ok += run.ok
            outcomes[run.status.value] = outcomes.get(run.status.value, 0) + 1
            if run.steps:
                errs.append(run.max_speed_error)
        print(f"  {name:38s} walked to the goal {ok}/{n} ({100 * ok / n:.0f} %); outcomes "
              f"{outcomes}; max |θ̇ predicted − simulated| / θ̇ = "
              f"{max(errs, default=float('nan')):.1e}; {time.perf_counter() - t0:.0f} s",
              flush=True)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--courses", type=int, default=20)
    parser.add_argument("--walkers", default="rabbit")
    parser.add_argument("--execute", type=int, default=100, help="courses for execution")
    args = parser.parse_args()
    libs = {}
    for name in args.walkers.split(","):
        lib = generate(name)
        c, z = flat_start(lib, 0.35)
        libs[f"{name} ({len(lib)} primitives)"] = (lib, PlanStart(0.1 - RUN_UP, c, z))
    compass = build_library(MODEL, LibrarySpec())
    libs["compass heavy_hip (3600, the default)"] = (compass, start_for(compass))
    courses_table(libs, args.courses)
    execution_table(libs, args.execute)


if __name__ == "__main__":
    main()
