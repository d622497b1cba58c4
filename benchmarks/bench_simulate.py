"""Benchmark: the compiled simulator against its baselines, all measured in this run.

1. Passive Goswami walk, 100 steps at rtol 1e-10, impacts only: ``simulate`` with the
   compiled engine, with the scipy engine (``solve_ivp`` DOP853 + Python right-hand side,
   the baseline) and, when a Python with ``pydrake`` is given (``--drake-python``, or
   pydrake importable here), Drake's C++ ``CompassGait`` under its RK5 integrator at
   accuracy 1e-10 for the same 100 periods. Target: ≥ 50× both.
2. The VHC-controlled HZD gait ("flat"), 100 steps: compiled vs scipy.
   With ``--against REV`` rows 1 and 2 (compiled engine) are also timed on the sources of
   git revision ``REV`` (exported to a temporary folder, its own numba cache, compiled
   before timing) in the same run: the compass gait's speed before and after a change.
2b. The five-link RABBIT: a joint PD law (6 steps, flat) and its optimised 0.75 m/s HZD
   gait (``optimize_gait``, 50 steps from the fixed point): compiled vs scipy.
3. A basin of 10 000 initial conditions (100 × 100 grid of post-impact rates around the
   passive cycle) × 20 steps: ``simulate_batch`` on one core and on all, against the
   fixed-step RK4 batch it replaced (its code read from this repository's history and
   run here). Target: ≥ 5×.
4. Compilation: ``warm_up()`` in a fresh process with an empty ``NUMBA_CACHE_DIR``
   (compiles every kernel) and again in a second process (loads them from the cache).

``--quick`` shrinks the basin to 30 × 30 and the repeats to 3.
"""

from __future__ import annotations

import argparse
import importlib.util
import os
import subprocess
import sys
import tempfile
import textwrap
import time
import types
from pathlib import Path

import numba
import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _timing import median_seconds

from gaitcore import (
    CompassGait,
    JointPD,
    Slope,
    from_drake,
    hzd_gait,
    simulate,
    simulate_batch,
    walker_preset,
)
from gaitcore.vhc.hzd_controller import HZDController
from gaitcore.vhc.optimize import GaitLimits, optimize_gait

STEPS = 100
MODEL = CompassGait.goswami()
SLOPE = Slope(0.0525)
DRAKE_FIXED = [-0.21877462, 0.32377462, 1.09286681, 0.37613459]
START = from_drake(DRAKE_FIXED)
PERIOD = 0.73446062
ROOT = Path(__file__).resolve().parents[1]

_DRAKE = textwrap.dedent(f"""
    import statistics, sys, time
    from pydrake.examples import CompassGait
    from pydrake.systems.analysis import ResetIntegratorFromFlags, Simulator

    def run():
        plant = CompassGait()
        sim = Simulator(plant)
        ctx = sim.get_mutable_context()
        ctx.SetAccuracy(1e-10)
        ResetIntegratorFromFlags(sim, "runge_kutta5", 0.1)
        ctx.get_mutable_continuous_state_vector().SetFromVector({DRAKE_FIXED})
        sim.Initialize()
        sim.AdvanceTo({STEPS} * {PERIOD})
        return ctx

    run()
    times = []
    for _ in range(int(sys.argv[1])):
        t0 = time.perf_counter()
        ctx = run()
        times.append(time.perf_counter() - t0)
    x = ctx.get_continuous_state_vector().CopyToVector()
    print(statistics.median(times), *x)
""")


def passive(engine: str) -> None:
    sim = simulate(MODEL, *START, terrain=SLOPE, steps=STEPS, rtol=1e-10, atol=1e-12,
                   sample_dt=None, engine=engine)
    assert sim.ok and len(sim.steps) == STEPS


def drake_seconds(python: str | None, repeats: int) -> tuple[float | None, str]:
    if python is None:
        if importlib.util.find_spec("pydrake") is None:
            return None, "pydrake not importable and no --drake-python given"
        python = sys.executable
    out = subprocess.run([python, "-c", _DRAKE, str(repeats)], capture_output=True,
                         text=True, timeout=1800)
    if out.returncode != 0:
        return None, f"the Drake run failed: {out.stderr.strip().splitlines()[-1:]}"
    sec, *state = map(float, out.stdout.split())
    gap = np.max(np.abs(np.array(state) - DRAKE_FIXED))
    return sec, f"Drake's state after {STEPS} periods is {gap:.1e} from the fixed point"


def vhc(engine: str, gait, q0, dq0) -> None:
    ctl = gait.controller()
    sim = simulate(gait.model, q0, dq0, terrain=gait.terrain, controller=ctl, steps=STEPS,
                   sample_dt=None, engine=engine)
    assert sim.ok, sim.message


#: A start on RABBIT's 0.75 m/s gait and a PD law that walks it six steps on flat ground.
RABBIT_START = (np.array([1.17623637, 0.4398121, -3.08699952, 3.33014533, -0.01716519]),
                np.array([2.93974809, -3.79116181, 1.10894159, -0.94909095, 2.91325827]))
RABBIT_PD = JointPD((-0.36, -3.196, 3.096, -0.51), kp=(160.0, 226.0, 274.0, 464.0),
                    kd=(49.0, 17.6, 13.8, 38.3))
PD_STEPS, HZD_STEPS = 6, 50


def rabbit_rows(reps: int) -> None:
    walker = walker_preset("rabbit")
    gait = optimize_gait(walker, speed=0.75,
                         limits=GaitLimits(mu=0.6, min_clearance=0.1, torque_limits=150.0))
    vc = gait.constraint
    start = vc.state(vc.theta_plus, np.sqrt(gait.z_star))

    def pd(engine: str) -> None:
        sim = simulate(walker, *RABBIT_START, controller=RABBIT_PD, steps=PD_STEPS,
                       sample_dt=None, engine=engine)
        assert sim.ok, sim.message

    def hzd(engine: str) -> None:
        ctl = HZDController(walker, vc, kp=2500.0, kd=100.0, u_max=150.0)
        sim = simulate(walker, *start, controller=ctl, steps=HZD_STEPS, sample_dt=None,
                       engine=engine)
        assert sim.ok, sim.message

    rows = []
    for name, fn, steps in (("joint PD", pd, PD_STEPS), ("HZD gait 0.75 m/s", hzd, HZD_STEPS)):
        fn("compiled")
        c = median_seconds(lambda fn=fn: fn("compiled"), repeats=reps)
        sp = median_seconds(lambda fn=fn: fn("scipy"), repeats=3, warmup=0)
        rows.append((name, c, sp, steps))
    print("\n2b. Five-link RABBIT, rtol 1e-10, impacts only (baseline: scipy engine)")
    print(f"{'case':30s} {'compiled [s]':>13s} {'steps/s':>9s} {'scipy [s]':>10s} "
          f"{'steps/s':>9s} {'ratio':>7s}")
    for name, c, sp, steps in rows:
        print(f"{name + f', {steps} steps':30s} {c:13.4f} {steps / c:9.0f} {sp:10.4f} "
              f"{steps / sp:9.0f} {sp / c:6.0f}x")


_AGAINST = textwrap.dedent("""
    import sys, numpy as np
    sys.path.insert(0, sys.argv[1])
    from _timing import median_seconds
    from gaitcore import CompassGait, Slope, from_drake, hzd_gait, simulate
    model, slope = CompassGait.goswami(), Slope(0.0525)
    start = from_drake([-0.21877462, 0.32377462, 1.09286681, 0.37613459])
    gait = hzd_gait("flat")
    q0, dq0 = gait.initial_state()
    def passive():
        simulate(model, *start, terrain=slope, steps=100, rtol=1e-10, atol=1e-12,
                 sample_dt=None, engine="compiled")
    def vhc():
        simulate(gait.model, q0, dq0, terrain=gait.terrain, controller=gait.controller(),
                 steps=100, sample_dt=None, engine="compiled")
    reps = int(sys.argv[2])
    print(median_seconds(passive, repeats=reps), median_seconds(vhc, repeats=reps))
""")


def against(rev: str, reps: int) -> tuple[float, float]:
    """Rows 1 and 2 (compiled) timed on revision ``rev``'s sources, in a subprocess."""
    with tempfile.TemporaryDirectory() as tmp:
        archive = subprocess.run(["git", "-C", str(ROOT), "archive", rev], check=True,
                                 capture_output=True).stdout
        subprocess.run(["tar", "-x", "-C", tmp], input=archive, check=True)
        env = dict(os.environ, NUMBA_CACHE_DIR=str(Path(tmp) / "cache"), PYTHONPATH=tmp)
        out = subprocess.run([sys.executable, "-P", "-c", _AGAINST,
                              str(Path(__file__).resolve().parent), str(reps)],
                             capture_output=True, text=True, env=env, cwd=tmp, timeout=3600)
        if out.returncode != 0:
            raise RuntimeError(out.stderr.strip().splitlines()[-1])
        passive_s, vhc_s = map(float, out.stdout.split())
    return passive_s, vhc_s


def old_batch() -> types.ModuleType:
    """The fixed-step RK4 batch as it was before the compiled simulator replaced it."""
    path = "gaitcore/hybrid/batch_dynamics.py"
    gone = subprocess.run(["git", "-C", str(ROOT), "rev-list", "-n", "1", "HEAD", "--", path],
                          capture_output=True, text=True, check=True).stdout.strip()
    mods = {}
    for name in ("batch_dynamics", "batch"):
        src = subprocess.run(["git", "-C", str(ROOT), "show",
                              f"{gone}^:gaitcore/hybrid/{name}.py"],
                             capture_output=True, text=True, check=True).stdout
        src = src.replace("gaitcore.hybrid.batch_dynamics", "_old_batch_dynamics")
        mod = types.ModuleType(f"_old_{name}")
        sys.modules[mod.__name__] = mod
        exec(compile(src, f"<old {name}.py>", "exec"), mod.__dict__)
        mods[name] = mod
    return mods["batch"]


def basin_states(side: int) -> tuple[np.ndarray, np.ndarray]:
    q1 = START[0][0]
    d1, d2 = np.meshgrid(START[1][0] + np.linspace(-0.6, 0.6, side),
                         START[1][1] + np.linspace(-2.0, 2.0, side), indexing="ij")
    n = d1.size
    q = np.column_stack([np.full(n, q1), np.full(n, 2 * SLOPE.angle - 2 * q1)])
    return q, np.column_stack([d1.ravel(), d2.ravel()])


def compile_times() -> tuple[float, float]:
    code = "import gaitcore; print(gaitcore.warm_up())"
    with tempfile.TemporaryDirectory() as cache:
        env = dict(os.environ, NUMBA_CACHE_DIR=cache)
        secs = []
        for _ in range(2):
            out = subprocess.run([sys.executable, "-c", code], capture_output=True,
                                 text=True, env=env, cwd=ROOT, timeout=1800, check=True)
            secs.append(float(out.stdout.split()[-1]))
    return secs[0], secs[1]


def table(title: str, rows: list[tuple[str, float | None, float]], base: float) -> None:
    print(f"\n{title}")
    print(f"{'case':52s} {'median [s]':>11s} {'steps/s':>10s} {'vs baseline':>12s}")
    for name, sec, steps in rows:
        if sec is None:
            continue
        print(f"{name:52s} {sec:11.4f} {steps / sec:10.0f} {base / sec:11.1f}x")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--quick", action="store_true")
    parser.add_argument("--drake-python", default=None,
                        help="a Python interpreter with pydrake (a separate environment)")
    parser.add_argument("--against", default=None, metavar="REV",
                        help="also time rows 1 and 2 on this git revision's sources")
    parser.add_argument("--only", default=None, choices=("compass", "rabbit"),
                        help="run only rows 1–2 (with --against) or only row 2b")
    args = parser.parse_args()
    reps = 3 if args.quick else 7
    if args.only == "rabbit":
        rabbit_rows(reps)
        return
    passive("compiled")  # load the kernels before timing
    compiled = median_seconds(lambda: passive("compiled"), repeats=reps)
    scipy_s = median_seconds(lambda: passive("scipy"), repeats=3)
    drake, note = drake_seconds(args.drake_python, 3)
    table(f"1. Passive Goswami walk, {STEPS} steps, rtol 1e-10, impacts only "
          "(baseline: scipy engine)",
          [("simulate, compiled engine", compiled, STEPS),
           ("simulate, scipy engine (solve_ivp DOP853)", scipy_s, STEPS),
           ("Drake CompassGait (C++, RK5, accuracy 1e-10)", drake, STEPS)], scipy_s)
    print(f"   compiled vs scipy: {scipy_s / compiled:.0f}x"
          + ("" if drake is None else f"; compiled vs Drake: {drake / compiled:.0f}x")
          + f" — {note}")

    gait = hzd_gait("flat")
    q0, dq0 = gait.initial_state()
    vc = median_seconds(lambda: vhc("compiled", gait, q0, dq0), repeats=reps)
    vs = median_seconds(lambda: vhc("scipy", gait, q0, dq0), repeats=3)
    table(f"2. VHC-controlled HZD gait 'flat', {STEPS} steps (baseline: scipy engine)",
          [("simulate, compiled engine", vc, STEPS), ("simulate, scipy engine", vs, STEPS)], vs)
    print(f"   compiled vs scipy: {vs / vc:.0f}x")
    if args.against:
        old_p, old_v = against(args.against, reps)
        print(f"\n   compass gait, compiled engine, this tree vs {args.against}: passive "
              f"{compiled:.4f} s vs {old_p:.4f} s ({old_p / compiled:.2f}x), VHC {vc:.4f} s "
              f"vs {old_v:.4f} s ({old_v / vc:.2f}x)")
    if args.only == "compass":
        return
    rabbit_rows(reps)

    side = 30 if args.quick else 100
    q, dq = basin_states(side)
    cores = numba.config.NUMBA_NUM_THREADS
    one = simulate_batch(MODEL, q, dq, terrain=SLOPE, steps=20, threads=1)
    n_steps = int(one.steps_taken.sum())
    t_one = median_seconds(lambda: simulate_batch(MODEL, q, dq, terrain=SLOPE, steps=20,
                                                  threads=1), repeats=3, warmup=0)
    t_all = median_seconds(lambda: simulate_batch(MODEL, q, dq, terrain=SLOPE, steps=20),
                           repeats=3, warmup=0)
    old = old_batch()
    t0 = time.perf_counter()
    rk4 = old.simulate_batch(MODEL, q, dq, terrain=SLOPE, steps=20)
    t_old = time.perf_counter() - t0
    same = float(np.mean(rk4.status == one.status))
    table(f"3. Basin: {side * side} initial conditions × 20 steps = {n_steps} walking steps "
          f"(baseline: the old RK4 batch, dt = {old.DT_PASSIVE * 1e3:g} ms, one run)",
          [("simulate_batch, compiled, 1 core (rtol 1e-10)", t_one, n_steps),
           (f"simulate_batch, compiled, {cores} cores (rtol 1e-10)", t_all, n_steps),
           ("old RK4 batch (numpy, vectorised)", t_old, int(rk4.steps_taken.sum()))], t_old)
    print(f"   statuses equal to the old batch's on {same:.2%} of the grid")

    first, cached = compile_times()
    print(f"\n4. warm_up(): {first:.1f} s in a fresh cache (compiles every kernel), "
          f"{cached:.2f} s from the on-disk cache")


if __name__ == "__main__":
    main()
