"""Benchmark: aggregate walking steps per second over a basin-of-attraction grid.

A 100 × 100 grid of post-impact ``(q̇1, q̇2)`` around the passive Goswami gait on the
0.0525 rad slope (``--quick``: 20 × 20), 10 steps each, walked by the batched simulator
in blocks of rows: in one process, on every local core (``ProcessPoolExecutor`` through
``gaitcore.sweep``) and on a 2-worker Dask ``LocalCluster`` (if dask is installed).
Baseline, same run: ``gaitcore.simulate`` in a loop over a sample of the grid's cases.
"""

from __future__ import annotations

import argparse
import os
import time

import numpy as np

from gaitcore import CompassGait, Slope, find_limit_cycle, from_drake, simulate
from gaitcore.analysis import basin_of_attraction

MODEL = CompassGait.goswami()
ANGLE, STEPS = 0.0525, 10


def timed(fn):
    t0 = time.perf_counter()
    out = fn()
    return out, time.perf_counter() - t0


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--quick", action="store_true", help="20 × 20 cases instead of 100 × 100")
    args = parser.parse_args()
    side = 20 if args.quick else 100
    cycle = find_limit_cycle(MODEL, *from_drake([-0.2188, 0.3238, 1.0929, 0.3761]),
                             terrain=Slope(ANGLE))
    dq1 = cycle.dq[0] + np.linspace(-0.6, 0.6, side)
    dq2 = cycle.dq[1] + np.linspace(-2.0, 2.0, side)
    cores = os.cpu_count() or 1

    def run(**kw):
        return basin_of_attraction(MODEL, cycle, ANGLE, dq1, dq2, steps=STEPS,
                                   rows_per_task=max(1, side // (4 * cores)), **kw)

    rows = []
    single, t1 = timed(lambda: run(workers=1))
    steps = int(single.steps_taken.sum())
    rows.append(("batch, 1 process", t1, 1))
    pooled, tp = timed(lambda: run(workers=cores))
    assert (pooled.status == single.status).all()
    rows.append((f"batch + sweep, ProcessPool {cores} workers", tp, cores))
    try:
        import distributed
    except ImportError:
        distributed = None
    if distributed is not None:
        with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                                      dashboard_address=None) as cluster, \
                distributed.Client(cluster) as client:
            dask_run, td = timed(lambda: run(executor=client.get_executor()))
        assert (dask_run.status == single.status).all()
        rows.append(("batch + sweep, Dask LocalCluster 2 workers", td, 2))
    # Baseline: the single-run simulator in a loop on every 50th case.
    rng = np.random.default_rng(0)
    sample = rng.choice(side * side, size=max(8, side * side // 50), replace=False)
    q = np.array([cycle.q[0], 2 * ANGLE - 2 * cycle.q[0]])

    def baseline():
        n = 0
        for c in sample:
            i, j = divmod(int(c), side)
            n += len(simulate(MODEL, q, np.array([dq1[i], dq2[j]]), terrain=Slope(ANGLE),
                              steps=STEPS, sample_dt=None).steps)
        return n

    base_steps, tb = timed(baseline)
    base_rate = base_steps / tb
    print(f"{side * side} cases × up to {STEPS} steps = {steps} walking steps; "
          f"{single.fraction:.1%} converge; {cores} cores")
    print(f"{'mode':46s} {'wall s':>8s} {'steps/s':>9s} {'× baseline':>10s} {'efficiency':>10s}")
    print(f"{'baseline: simulate() loop, ' + str(sample.size) + ' cases':46s} {tb:8.2f} "
          f"{base_rate:9.0f} {1.0:10.2f} {'':>10s}")
    for name, t, workers in rows:
        rate = steps / t
        eff = t1 / (t * workers)
        print(f"{name:46s} {t:8.2f} {rate:9.0f} {rate / base_rate:10.2f} {eff:10.0%}")


if __name__ == "__main__":
    main()
