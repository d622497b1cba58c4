"""Benchmark: optimal HZD gaits found from a generic initial guess, by the closed form.

Targets: RABBIT at 0.75 m/s, μ = 0.6, ≥ 0.1 m swing clearance at mid-step, |u| ≤ 150 N·m,
found in ≤ 10 s; then walked 50 steps in the full simulation from ``Z*``, converging to
the predicted fixed point within 1e-6. Also the three-link torso walker (0.5 m/s, sextic
outputs: its straight swing leg needs the extra shape to clear the ground ahead of the
stance foot) and the compass gait (0.3 m/s, 0.3 m steps).

Baseline, measured in the same run: one closed-form evaluation (the 61-point zero
dynamics, δ and every constraint) and one simulated step of the same gait
(``gaitcore.simulate``, compiled, rtol 1e-12, the HZD controller in the kernel): the
optimiser's time is quoted as a number of each. The 50-step check is ``gaitcore.simulate``
too.

Run: ``PYTHONPATH=. python benchmarks/bench_optimize.py [--repeats N]``.
"""

from __future__ import annotations

import argparse
import statistics
import time

import numpy as np

from benchmarks._timing import median_seconds
from gaitcore.hybrid.simulate import GuardRule, simulate
from gaitcore.model.presets import walker_preset
from gaitcore.vhc.hzd_controller import HZDController
from gaitcore.vhc.invariance import hzd_impact_factor
from gaitcore.vhc.optimize import GaitLimits, _Problem, optimize_gait

CASES = {
    "rabbit": (dict(speed=0.75), GaitLimits(mu=0.6, min_clearance=0.1, torque_limits=150.0)),
    "three_link": (dict(speed=0.5, degree=6), GaitLimits(mu=0.6, min_clearance=None)),
    "goswami": (dict(speed=0.3, step_length=0.3), GaitLimits(mu=0.6, min_clearance=None)),
}
#: The torso walker's straight swing leg grazes the ground just past the stance foot: the
#: guard counts strikes only 0.15 m ahead.
RULES = {"three_link": GuardRule(min_step_length=0.15)}


def timed_optimize(name: str, repeats: int):
    walker = walker_preset(name)
    kw, limits = CASES[name]
    times, gait = [], None
    for _ in range(repeats):
        t0 = time.perf_counter()
        gait = optimize_gait(walker, limits=limits, **kw)
        times.append(time.perf_counter() - t0)
    return walker, gait, statistics.median(times)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=3)
    args = parser.parse_args()
    optimize_gait(walker_preset("rabbit"), speed=0.75, max_iter=1)  # compile the kernels
    for name in CASES:
        walker, gait, t = timed_optimize(name, args.repeats)
        print(f"{name}: {gait.status.value} in {t:.2f} s (median of {args.repeats}); "
              f"{gait.iterations} SLSQP iterations, {gait.evaluations} evaluations; "
              f"{gait.optimizer_message}")
        if not gait.ok:
            print(f"  {gait.reason}")
            continue
        print(f"  Z* = {gait.z_star:.6g} rad²/s², δ²Γ = {gait.multiplier:.4f}, speed "
              f"{gait.speed:.4f} m/s, step {gait.step_length:.4f} m, cost {gait.cost:.4g}, "
              f"binding {gait.binding}")
        vc = gait.constraint
        kw, limits = CASES[name]
        problem = _Problem(walker, vc.c, vc.degree, kw.get("speed"), kw.get("step_length"),
                           "torque²", limits, 61)
        design = _design_of(walker, vc, gait.z_star)
        counter = iter(range(10**9))

        def one_eval(problem=problem, design=design, counter=counter):
            d = design.copy()
            d[-1] *= 1.0 + 1e-12 * next(counter)  # defeat the cache
            problem.evaluate(d)

        t_eval = median_seconds(one_eval, repeats=50)
        ctrl = HZDController(walker, vc, kp=2500.0, kd=100.0)
        q0, dq0 = vc.state(vc.theta_plus, np.sqrt(gait.z_star))
        run = dict(controller=ctrl, sample_dt=None, rule=RULES.get(name, GuardRule()),
                   rtol=1e-12, atol=1e-12, engine="compiled")
        t_step = median_seconds(lambda w=walker, q0=q0, dq0=dq0, run=run: simulate(
            w, q0, dq0, steps=1, **run), repeats=3)
        print(f"  baseline: one closed-form evaluation {1e3 * t_eval:.2f} ms, one simulated "
              f"step {1e3 * t_step:.1f} ms; the optimisation = {t / t_eval:.0f} evaluations "
              f"= {t / t_step:.0f} simulated steps")
        sim = simulate(walker, q0, dq0, steps=50, **run)
        steps, status = sim.steps, sim.status.value
        delta = hzd_impact_factor(walker, vc).delta
        z_minus = np.array([float(vc.c @ s.dq_pre) ** 2 for s in steps])
        err = np.max(np.abs(z_minus - gait.z_star / delta**2)) / gait.z_star
        print(f"  full simulation: {len(steps)} steps ({status}), max |Z⁻ − Z*⁻|/Z* = "
              f"{err:.2e}")


def _design_of(walker, vc, z_star):
    """The design vector of an optimal constraint (its q⁻, α_{M−1}, inner columns, Z*)."""
    inner = vc.coefficients[:, 2:vc.degree - 1].T.ravel()
    return np.concatenate([vc.end, vc.coefficients[:, -2], inner, [z_star]])


if __name__ == "__main__":
    main()
