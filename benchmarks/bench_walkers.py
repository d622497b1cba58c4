"""Benchmark: drawing any walker — one 3D-view pose update and one walker description.

Prints medians of: ``Track.state`` (interpolation and every node's pose) for the compass
gait (the baseline, its three closed-form nodes) and for the three-link and RABBIT
walkers (a capsule per segment and a sphere per mass from gaitcore's drawing), with the
ratio to the baseline; and the description ``POST /api/walkers/describe`` computes in its
worker (build, mid-stride posture, drawing, parameters) per preset, against building the
walker alone. A 60 Hz view has 16.7 ms a frame.

Run: ``PYTHONPATH=. python benchmarks/bench_walkers.py [--repeats N]``.
"""

from __future__ import annotations

import argparse
from types import SimpleNamespace

import numpy as np

from benchmarks._timing import median_seconds
from gaitcore import CompassGait, Flat, as_walker, walker_preset
from gaitcore.vhc.gait_design import standing_configuration
from server.compute.tasks.gaits import run_describe_walker
from server.viz.track import Track, walk_from


def track_of(model, n: int) -> Track:
    walker = as_walker(model)
    stand = standing_configuration(walker)
    q = stand + np.linspace(0.0, 0.3, 200)[:, None] * np.ones(n)
    sim = SimpleNamespace(t=np.linspace(0.0, 2.0, 200), q=q, dq=np.zeros_like(q),
                          step=np.zeros(200), stance_foot=np.zeros((200, 2)),
                          energy=np.zeros(200), status="", message="")
    return Track(walk_from(sim, Flat(), model))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=200)
    args = parser.parse_args()
    rng = np.random.default_rng(0)
    times = rng.uniform(0.0, 2.0, 64)

    def frames(track: Track):
        return lambda: [track.state(float(t)) for t in times]

    base = median_seconds(frames(track_of(CompassGait.goswami(), 2)), args.repeats) / 64
    print(f"{'pose update (Track.state)':40s} {'median [µs]':>12s} {'ratio':>7s}")
    print(f"{'compass gait (baseline)':40s} {base * 1e6:12.1f} {1.0:7.2f}")
    for name in ("three_link", "rabbit"):
        w = walker_preset(name)
        t = median_seconds(frames(track_of(w, w.n)), args.repeats) / 64
        print(f"{name:40s} {t * 1e6:12.1f} {t / base:7.2f}")
    print(f"\n{'describe (worker task)':40s} {'median [ms]':>12s} {'× build':>7s}")
    for name in ("goswami", "three_link", "rabbit"):
        build = median_seconds(lambda n=name: walker_preset(n), 21)
        desc = median_seconds(lambda n=name: run_describe_walker(n, None), 7)
        print(f"{name:40s} {desc * 1e3:12.1f} {desc / build:7.0f}")


if __name__ == "__main__":
    main()
