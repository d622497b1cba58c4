"""Benchmark: the compiled simulator against its baselines, all measured in this run.

1. Passive Goswami walk, 100 steps at rtol 1e-10, impacts only: ``simulate`` with the
   compiled engine, with the scipy engine (``solve_ivp`` DOP853 + Python right-hand side,
   the baseline) and, when a Python with ``pydrake`` is given (``--drake-python``, or
   pydrake importable here), Drake's C++ ``CompassGait`` at accuracy 1e-10 for the same
   100 periods under two of its integrators: RK5 (error-controlled, the order closest to
   DOP853) and the simulator's default RK3 (on this walk the faster of the two at this
   accuracy). Target: ≥ 50× both baselines. Accuracy is compared too: each simulator's
   state at 99½ periods (mid-swing, so no foot strike can fall on either side of the
   instant) against the compiled engine at rtol 1e-13; Drake's integrators do not reach
   that accuracy at any setting here, so the compiled engine is also timed at equal
   accuracy (the loosest rtol, decades from 1e-4, whose state is no farther off than
   Drake's). Then what the method
   itself costs: DOP853's steps and right-hand-side evaluations per walking step at
   rtol 1e-10 (scipy's count on one period) and the compiled right-hand side's time per
   evaluation, i.e. the integration's share of a walking step.
2. The VHC-controlled HZD gait ("flat"), 100 steps: compiled vs scipy.
   With ``--against REV`` rows 1 and 2 (compiled engine) are also timed on the sources of
   git revision ``REV`` in the same run: ``git archive REV`` is unpacked once into the
   temporary folder (``gaitcore-<sha>``) with its own ``NUMBA_CACHE_DIR``, and a
   subprocess importing those sources times them, after this tree's rows (compiled
   before timing; the first run compiles them): the compass gait's speed before and after
   a change, e.g. ``--against 6be4632``.
2b. The five-link RABBIT: a joint PD law (6 steps, flat) and its optimised 0.75 m/s HZD
   gait (``optimize_gait``, 50 steps from the fixed point): compiled vs scipy.
3. A basin of 10 000 initial conditions (100 × 100 grid of post-impact rates around the
   passive cycle) × 20 steps: ``simulate_batch`` on one core and on all, against the
   fixed-step RK4 batch it replaced (its code read from this repository's history and
   run here). Target: ≥ 5×.
4. Compilation: ``warm_up()`` in a fresh process with an empty ``NUMBA_CACHE_DIR``
   (compiles every kernel) and again in a second process (loads them from the cache).

``--quick`` shrinks the basin to 30 × 30 and the repeats to 3. The machine's load
average is printed at the start and the end: the medians are only as good as the
machine was quiet.
"""

from __future__ import annotations

import argparse
import importlib.util
import os
import re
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
from gaitcore.hybrid import kernel
from gaitcore.hybrid.compiled import problem
from gaitcore.hybrid.swing import GuardRule
from gaitcore.model.compass import to_drake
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

    def run(scheme):
        plant = CompassGait()
        sim = Simulator(plant)
        ctx = sim.get_mutable_context()
        ctx.SetAccuracy(1e-10)
        if scheme != "default":
            ResetIntegratorFromFlags(sim, scheme, 0.1)
        ctx.get_mutable_continuous_state_vector().SetFromVector({DRAKE_FIXED})
        sim.Initialize()
        sim.AdvanceTo({STEPS - 0.5} * {PERIOD})
        mid = ctx.get_continuous_state_vector().CopyToVector()
        sim.AdvanceTo({STEPS} * {PERIOD})
        return mid

    scheme = sys.argv[2]
    run(scheme)
    times, cpu = [], []
    for _ in range(int(sys.argv[1])):
        t0, c0 = time.perf_counter(), time.process_time()
        mid = run(scheme)
        times.append(time.perf_counter() - t0)
        cpu.append(time.process_time() - c0)
    print(statistics.median(times), statistics.median(cpu), *mid)
""")
#: Drake's integrators timed: RK5 (error-controlled, the closest to DOP853) and the
#: simulator's default (RK3), both at accuracy 1e-10.
DRAKE_SCHEMES = (("runge_kutta5", "RK5"), ("default", "RK3, its default"))



def best_and_median(fn, repeats: int, clock=time.perf_counter) -> tuple[float, float]:
    """Best and median time of ``fn()`` over ``repeats`` runs (after one warm-up), by
    ``clock``: wall time, or ``time.process_time`` (this process's CPU seconds: on a
    machine shared with other work, what the code costs rather than the share of the
    cores it got)."""
    fn()
    times = []
    for _ in range(repeats):
        t0 = clock()
        fn()
        times.append(clock() - t0)
    return min(times), float(np.median(times))


def cpu_median(fn, repeats: int, warmup: bool = True) -> float:
    """Median CPU seconds of ``fn()`` in this process (see :func:`best_and_median`),
    after one warm-up run unless ``warmup`` is False."""
    if warmup:
        return best_and_median(fn, repeats, time.process_time)[1]
    times = []
    for _ in range(repeats):
        t0 = time.process_time()
        fn()
        times.append(time.process_time() - t0)
    return float(np.median(times))


def method_budget() -> tuple[int, int, float]:
    """DOP853's accepted steps and right-hand-side evaluations over one passive period at
    rtol 1e-10 (scipy's solve_ivp, from the fixed point), and the compiled compass
    field's CPU seconds per evaluation (best of 7 loops of 100 000 calls)."""
    from numba import njit
    from scipy.integrate import solve_ivp

    from gaitcore.hybrid.compiled import problem
    from gaitcore.hybrid.integrator import field
    from gaitcore.hybrid.swing import GuardRule

    f = MODEL.vector_field()

    def rhs(t, x):
        a1, a2 = f(x[0], x[1], x[2], x[3], 0.0)
        return [x[2], x[3], a1, a2]

    sol = solve_ivp(rhs, (0.0, PERIOD), np.r_[START[0], START[1]], method="DOP853",
                    rtol=1e-10, atol=1e-12)

    @njit
    def loop(P, x, k):
        mp, cf = P[0], P[1]
        out, y, acc = np.empty(4), x.copy(), 0.0
        for i in range(k):
            y[0] = x[0] + 1e-9 * (i & 1023)
            field(mp, cf, 0, 0.0, y, out)
            acc += out[2]
        return acc

    P = problem(MODEL, SLOPE, None, GuardRule())
    x = np.r_[START[0], START[1]]
    loop(P, x, 10)
    best = best_and_median(lambda: loop(P, x, 100_000), 7, time.process_time)[0]
    return sol.t.size - 1, int(sol.nfev), best / 100_000


def dp54_at_equal_accuracy() -> tuple[float, int, int, float]:
    """Whether Dormand–Prince 5(4) (scipy's ``RK45``) is cheaper at the same accuracy:
    DOP853's end-of-period error at rtol 1e-10 (against DOP853 at rtol 1e-13), the
    loosest RK45 rtol (half decades from 1e-10 down) whose error is as small, and both
    methods' right-hand-side evaluations over the period."""
    from scipy.integrate import solve_ivp

    f = MODEL.vector_field()

    def rhs(t, x):
        a1, a2 = f(x[0], x[1], x[2], x[3], 0.0)
        return [x[2], x[3], a1, a2]

    x0 = np.r_[START[0], START[1]]

    def run(method: str, rtol: float):
        return solve_ivp(rhs, (0.0, PERIOD), x0, method=method, rtol=rtol, atol=rtol * 1e-2)

    ref = run("DOP853", 1e-13).y[:, -1]
    dop = run("DOP853", 1e-10)
    err = float(np.max(np.abs(dop.y[:, -1] - ref)))
    for rtol in 10.0 ** -np.arange(10.0, 14.0, 0.5):
        rk = run("RK45", rtol)
        if np.max(np.abs(rk.y[:, -1] - ref)) <= err:
            break
    return err, int(dop.nfev), int(rk.nfev), float(rtol)


def load() -> str:
    one, five, fifteen = os.getloadavg()
    return f"load average {one:.2f} {five:.2f} {fifteen:.2f} on {os.cpu_count()} cores"


def passive(engine: str, rtol: float = 1e-10) -> None:
    sim = simulate(MODEL, *START, terrain=SLOPE, steps=STEPS, rtol=rtol, atol=rtol * 1e-2,
                   sample_dt=None, engine=engine)
    assert sim.ok and len(sim.steps) == STEPS


def mid_swing(rtol: float) -> np.ndarray:
    """The compiled simulator's state (Drake's coordinates) at ``STEPS − ½`` periods,
    half a swing from any foot strike, where a state compares without ambiguity."""
    sim = simulate(MODEL, *START, terrain=SLOPE, steps=2 * STEPS, t_max=(STEPS - 0.5) * PERIOD,
                   rtol=rtol, atol=rtol * 1e-2, sample_dt=None, engine="compiled")
    assert sim.status.value == "time_limit", sim.message
    return to_drake(sim.q_final, sim.dq_final)


def drake_seconds(python: str | None, repeats: int, reference: np.ndarray
                  ) -> list[tuple[str, float, float, float]] | str:
    """Per Drake integrator (:data:`DRAKE_SCHEMES`): its label, median wall and CPU
    seconds for the 100 periods and its state's largest difference from ``reference``
    at ``STEPS − ½`` periods; or why Drake was not run."""
    if python is None:
        if importlib.util.find_spec("pydrake") is None:
            return "pydrake not importable and no --drake-python given"
        python = sys.executable
    rows = []
    for scheme, label in DRAKE_SCHEMES:
        out = subprocess.run([python, "-c", _DRAKE, str(repeats), scheme], capture_output=True,
                             text=True, timeout=1800)
        if out.returncode != 0:
            return f"the Drake run failed: {out.stderr.strip().splitlines()[-1:]}"
        sec, cpu, *state = map(float, out.stdout.split())
        rows.append((label, sec, cpu, float(np.max(np.abs(np.array(state) - reference)))))
    return rows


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
        c = cpu_median(lambda fn=fn: fn("compiled"), reps)
        sp = cpu_median(lambda fn=fn: fn("scipy"), 3, warmup=False)
        rows.append((name, c, sp, steps))
    print("\n2b. Five-link RABBIT, rtol 1e-10, impacts only (baseline: scipy engine; median "
          "CPU seconds)")
    print(f"{'case':30s} {'compiled [s]':>13s} {'steps/s':>9s} {'scipy [s]':>10s} "
          f"{'steps/s':>9s} {'ratio':>7s}")
    for name, c, sp, steps in rows:
        print(f"{name + f', {steps} steps':30s} {c:13.4f} {steps / c:9.0f} {sp:10.4f} "
              f"{steps / sp:9.0f} {sp / c:6.0f}x")


_AGAINST = textwrap.dedent("""
    import sys, time
    import numpy as np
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
    def cpu_median(fn, reps):
        fn()
        times = []
        for _ in range(reps):
            t0 = time.process_time()
            fn()
            times.append(time.process_time() - t0)
        return float(np.median(times))
    reps = int(sys.argv[2])
    print(cpu_median(passive, reps), cpu_median(vhc, reps))
""")


def against_tree(rev: str) -> Path:
    """Revision ``rev``'s sources, exported once into the temporary folder and kept with
    their numba cache (its kernels compile on the first run only)."""
    sha = subprocess.run(["git", "-C", str(ROOT), "rev-parse", rev], check=True,
                         capture_output=True, text=True).stdout.strip()
    tree = Path(tempfile.gettempdir()) / f"gaitcore-{sha[:12]}"
    if not (tree / "gaitcore").is_dir():
        tree.mkdir(exist_ok=True)
        archive = subprocess.run(["git", "-C", str(ROOT), "archive", sha], check=True,
                                 capture_output=True).stdout
        subprocess.run(["tar", "-x", "-C", str(tree)], input=archive, check=True)
    return tree


def against(rev: str, reps: int) -> tuple[float, float]:
    """Rows 1 and 2 (compiled) timed on revision ``rev``'s sources, in a subprocess that
    imports them (``git archive`` of ``rev``, its own ``NUMBA_CACHE_DIR``), interleaved
    with this tree's runs by the caller."""
    tree = against_tree(rev)
    env = dict(os.environ, NUMBA_CACHE_DIR=str(tree / "cache"), PYTHONPATH=str(tree))
    out = subprocess.run([sys.executable, "-P", "-c", _AGAINST,
                          str(Path(__file__).resolve().parent), str(reps)],
                         capture_output=True, text=True, env=env, cwd=tree, timeout=3600)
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
        src = re.sub(r"\bStatus\b", "WalkStatus", src)  # the status enum, renamed since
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


def basin_rows(side: int) -> None:
    """Row 3: the basin grid by simulate_batch on one core and on all, and by the old
    RK4 batch."""
    q, dq = basin_states(side)
    cores = numba.config.NUMBA_NUM_THREADS
    one = simulate_batch(MODEL, q, dq, terrain=SLOPE, steps=20, threads=1)
    n_steps = int(one.steps_taken.sum())
    t_one = cpu_median(lambda: simulate_batch(MODEL, q, dq, terrain=SLOPE, steps=20,
                                              threads=1), 3, warmup=False)
    # CPU seconds add up over threads: the parallel run is timed on the wall clock.
    t_all = median_seconds(lambda: simulate_batch(MODEL, q, dq, terrain=SLOPE, steps=20),
                           repeats=3, warmup=0)
    old = old_batch()
    t0, c0 = time.perf_counter(), time.process_time()
    rk4 = old.simulate_batch(MODEL, q, dq, terrain=SLOPE, steps=20)
    t_old, c_old = time.perf_counter() - t0, time.process_time() - c0
    same = float(np.mean(rk4.status == one.status))
    table(f"3. Basin: {side * side} initial conditions × 20 steps = {n_steps} walking steps "
          f"(baseline: the old RK4 batch, dt = {old.DT_PASSIVE * 1e3:g} ms, one run; 1 core: "
          "CPU seconds against the old batch's CPU seconds)",
          [("simulate_batch, compiled, 1 core (rtol 1e-10)", t_one, n_steps),
           ("old RK4 batch (numpy, vectorised)", c_old, int(rk4.steps_taken.sum()))], c_old)
    table(f"   {cores} cores: wall seconds against the old batch's wall seconds",
          [(f"simulate_batch, compiled, {cores} cores (rtol 1e-10)", t_all, n_steps),
           ("old RK4 batch (numpy, vectorised)", t_old, int(rk4.steps_taken.sum()))], t_old)
    print(f"   statuses equal to the old batch's on {same:.2%} of the grid")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--quick", action="store_true")
    parser.add_argument("--drake-python", default=None,
                        help="a Python interpreter with pydrake (a separate environment)")
    parser.add_argument("--against", default=None, metavar="REV",
                        help="also time rows 1 and 2 on this git revision's sources")
    parser.add_argument("--only", default=None, choices=("compass", "rabbit", "basin"),
                        help="run only rows 1–2 (with --against), only row 2b or only row 3")
    args = parser.parse_args()
    reps = 3 if args.quick else 7
    if args.only == "rabbit":
        rabbit_rows(reps)
        return
    if args.only == "basin":
        print(f"start: {load()}")
        basin_rows(30 if args.quick else 100)
        print(f"\nend: {load()}")
        return
    print(f"start: {load()}")
    passive("compiled")  # load the kernels before timing
    best, compiled = best_and_median(lambda: passive("compiled"), 3 * reps)
    compiled_cpu = cpu_median(lambda: passive("compiled"), 3 * reps)
    scipy_s = median_seconds(lambda: passive("scipy"), repeats=3)
    scipy_cpu = cpu_median(lambda: passive("scipy"), 3, warmup=False)
    reference = mid_swing(1e-13)
    own_gap = float(np.max(np.abs(mid_swing(1e-10) - reference)))
    drake = drake_seconds(args.drake_python, reps, reference)
    rows = [("simulate, compiled engine", compiled, STEPS),
            ("simulate, scipy engine (solve_ivp DOP853)", scipy_s, STEPS)]
    if not isinstance(drake, str):
        rows += [(f"Drake CompassGait (C++, {label}, accuracy 1e-10)", sec, STEPS)
                 for label, sec, _cpu, _gap in drake]
    table(f"1. Passive Goswami walk, {STEPS} steps, rtol 1e-10, impacts only "
          "(baseline: scipy engine)", rows, scipy_s)
    print(f"   compiled vs scipy: {scipy_s / compiled:.0f}x")
    print(f"   median CPU seconds: compiled {compiled_cpu:.4f}, scipy {scipy_cpu:.4f} "
          f"({scipy_cpu / compiled_cpu:.0f}x)")
    print(f"   accuracy: the state at {STEPS - 0.5:g} periods against the compiled engine at "
          f"rtol 1e-13: compiled at rtol 1e-10 {own_gap:.1e}")
    if isinstance(drake, str):
        print(f"   Drake: {drake}")
    for label, sec, cpu, gap in drake if not isinstance(drake, str) else ():
        print(f"   compiled vs Drake {label}: {sec / compiled:.1f}x wall (best compiled run "
              f"{best:.4f} s: {sec / best:.1f}x), {cpu / compiled_cpu:.1f}x CPU "
              f"({compiled_cpu:.4f} vs {cpu:.4f} s); Drake's state {gap:.1e} off")
        # Work at equal accuracy: the loosest rtol (decades from 1e-4) at which the compiled
        # engine's state is no farther off than Drake's.
        for rtol in 10.0 ** -np.arange(4.0, 11.0):
            rtol_gap = float(np.max(np.abs(mid_swing(rtol) - reference)))
            if rtol_gap <= gap:
                break
        eq_cpu = cpu_median(lambda rtol=rtol: passive("compiled", rtol), 3 * reps)
        print(f"     at equal accuracy: compiled at rtol {rtol:.0e} ({rtol_gap:.1e} off) "
              f"takes {eq_cpu:.4f} s CPU: {cpu / eq_cpu:.1f}x Drake {label}")
    P = problem(MODEL, SLOPE, None, GuardRule())
    x0 = np.r_[START[0], START[1]]
    kernel_cpu = cpu_median(lambda: kernel.walk(P, x0, 0.0, 0.0, STEPS, 1000.0, 1e-10, 1e-12,
                                                -1.0), 3 * reps)
    print(f"   of the compiled run's {compiled_cpu * 1e3:.2f} ms CPU, the kernel call alone "
          f"(kernel.walk) takes {kernel_cpu * 1e3:.2f} ms; checks and building the result "
          f"{(compiled_cpu - kernel_cpu) * 1e3:.2f} ms")
    n_rk, n_f, per_f = method_budget()
    print(f"   the method: {n_rk} DOP853 steps and {n_f} right-hand sides per walking step "
          f"(rtol 1e-10); the compiled field takes {per_f * 1e9:.0f} ns, so integration "
          f"alone is {STEPS * n_f * per_f * 1e3:.2f} ms of the {STEPS} steps "
          f"({compiled * 1e6 / STEPS:.0f} µs a walking step all told)")
    err, n_dop, n_rk45, rtol_rk45 = dp54_at_equal_accuracy()
    print(f"   Dormand–Prince 5(4) at the same accuracy: DOP853 at rtol 1e-10 ends one period "
          f"{err:.1e} from the reference; RK45 needs rtol {rtol_rk45:.1e} for as small an "
          f"error, {n_rk45} right-hand sides against DOP853's {n_dop} "
          f"({n_rk45 / n_dop:.1f}x as many)")

    gait = hzd_gait("flat")
    q0, dq0 = gait.initial_state()
    vc = cpu_median(lambda: vhc("compiled", gait, q0, dq0), reps)
    vs = cpu_median(lambda: vhc("scipy", gait, q0, dq0), 3)
    table(f"2. VHC-controlled HZD gait 'flat', {STEPS} steps (baseline: scipy engine; median "
          "CPU seconds)",
          [("simulate, compiled engine", vc, STEPS), ("simulate, scipy engine", vs, STEPS)], vs)
    print(f"   compiled vs scipy: {vs / vc:.0f}x")
    if args.against:
        # Three rounds, this tree then the other, so that both see the same load.
        print(f"\n   compass gait, compiled engine, this tree vs {args.against} "
              "(median CPU seconds of each round, both in processes of their own kind; "
              "ratio > 1: this tree is faster)")
        ratios = []
        for r in range(3):
            new_p = cpu_median(lambda: passive("compiled"), reps)
            new_v = cpu_median(lambda: vhc("compiled", gait, q0, dq0), reps)
            old_p, old_v = against(args.against, reps)
            ratios.append((old_p / new_p, old_v / new_v))
            print(f"   round {r + 1}: passive {new_p:.4f} s vs {old_p:.4f} s "
                  f"({old_p / new_p:.2f}x), VHC {new_v:.4f} s vs {old_v:.4f} s "
                  f"({old_v / new_v:.2f}x)")
        med = np.median(np.array(ratios), axis=0)
        print(f"   median ratio: passive {med[0]:.2f}x, VHC {med[1]:.2f}x")
    if args.only == "compass":
        return
    rabbit_rows(reps)

    basin_rows(30 if args.quick else 100)
    print(f"\nend of the timed rows: {load()}")
    first, cached = compile_times()
    print(f"\n4. warm_up(): {first:.1f} s in a fresh cache (compiles every kernel), "
          f"{cached:.2f} s from the on-disk cache")


if __name__ == "__main__":
    main()
