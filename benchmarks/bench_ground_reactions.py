"""Benchmark: the compass gait's ground reactions over the HTTP API walk's samples.

The walk is ``bench_api.py``'s ``simulate_body`` (Goswami walker, slope 0.0525, Drake
state ``[0, 0, 0.4, −2]``, 10 steps, the default ``sample_dt``). Rows, alternating in
one run: ``ground_reactions`` on the compass gait (its closed form) and on the same
model as a general walker (``general(model)``, the model kernel's ``stance_forces``, the
path the compass gait took before). CPU time (``time.process_time``), medians over
``--rounds`` rounds of ``--calls`` calls each; the load average is printed at the start
and the end.
"""

from __future__ import annotations

import argparse
import os
import statistics
import time

from gaitcore import CompassGait, Slope, from_drake, simulate
from gaitcore.hybrid.walk_data import general, ground_reactions


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--rounds", type=int, default=21)
    parser.add_argument("--calls", type=int, default=200)
    args = parser.parse_args()
    print("load average {:.2f} {:.2f} {:.2f}".format(*os.getloadavg()))
    model = CompassGait.goswami()
    sim = simulate(model, *from_drake([0.0, 0.0, 0.4, -2.0]), terrain=Slope(0.0525), steps=10)
    q, dq, u = sim.q, sim.dq, sim.torques
    rows = {"closed form": model, "general kernel": general(model)}
    times: dict[str, list[float]] = {name: [] for name in rows}
    for m in rows.values():
        ground_reactions(m, q, dq, u)  # compile / load the cache
    for _ in range(args.rounds):
        for name, m in rows.items():
            t0 = time.process_time()
            for _ in range(args.calls):
                ground_reactions(m, q, dq, u)
            times[name].append((time.process_time() - t0) / args.calls)
    med = {name: statistics.median(ts) for name, ts in times.items()}
    print(f"{q.shape[0]} samples")
    for name, t in med.items():
        print(f"  {name:15s} {t * 1e6:8.1f} µs  ({t * 1e9 / q.shape[0]:6.1f} ns/sample)")
    print(f"  ratio           {med['general kernel'] / med['closed form']:8.1f}x")
    print("load average {:.2f} {:.2f} {:.2f}".format(*os.getloadavg()))


if __name__ == "__main__":
    main()
