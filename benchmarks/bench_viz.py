"""Benchmark: the live 3D view's cost per frame and the server's CPU while a walk plays.

Prints a table: median cost of one frame update (poses, impacts/trail, follow camera,
readouts, all inside ``client.atomic()``) with 1 and 8 connected websocket clients, and
the viser server process's CPU use while one client plays at 60 Hz; the baseline is the
pose computation alone (``Track.state``), measured in the same run. The websocket
clients run in a child process (``--clients N --port P``), so only the server is measured.

Run: ``python benchmarks/bench_viz.py [--fast]``.
"""

from __future__ import annotations

import argparse
import asyncio
import socket
import statistics
import subprocess
import sys
import time

import numpy as np

from gaitcore import CompassGait, Slope, from_drake, simulate
from server.viz.service import VizService
from server.viz.track import Track, walk_from

PASSIVE = [-0.21877462, 0.32377462, 1.09286681, 0.37613459]


async def _clients(port: int, n: int) -> None:
    """n bare viser clients that report a camera once and then drain every frame."""
    import msgspec
    import viser
    import websockets
    from viser._messages import ViewerCameraMessage

    camera = msgspec.msgpack.encode(ViewerCameraMessage(
        wxyz=(1.0, 0.0, 0.0, 0.0), position=(0.0, 0.5, 3.0), fov=1.0, near=0.01, far=100.0,
        image_height=480, image_width=640, look_at=(0.0, 0.5, 0.0),
        up_direction=(0.0, 1.0, 0.0)).as_serializable_dict())

    async def one() -> None:
        async with websockets.connect(f"ws://127.0.0.1:{port}", max_size=None,
                                      subprotocols=[f"viser-v{viser.__version__}"]) as ws:
            await ws.send(camera)
            async for _ in ws:
                pass

    tasks = [asyncio.create_task(one()) for _ in range(n)]
    await asyncio.get_running_loop().run_in_executor(None, sys.stdin.read)  # until closed
    for t in tasks:
        t.cancel()


def _spawn_clients(port: int, n: int) -> subprocess.Popen:
    return subprocess.Popen([sys.executable, __file__, "--clients", str(n), "--port", str(port)],
                            stdin=subprocess.PIPE)


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _wait(predicate, timeout: float = 60.0) -> None:
    deadline = time.monotonic() + timeout
    while not predicate():
        if time.monotonic() > deadline:
            raise RuntimeError("clients did not connect")
        time.sleep(0.05)


def _median_us(fn, n: int) -> float:
    times = []
    for _ in range(n):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return 1e6 * statistics.median(times)


def playback(sim, model, terrain, n_clients: int, seconds: float) -> dict[str, float]:
    """Let ``n_clients`` play the walk at 60 Hz for ``seconds``; time every frame update.

    Returns the median µs of one frame update (one client), the frames per second each
    client got, and the server process's CPU use [% of one core] over the interval.
    """
    svc = VizService(port=_free_port(), fps=60.0)
    svc.start()
    proc = _spawn_clients(svc.port, n_clients)
    durations: list[float] = []
    try:
        _wait(lambda: len(svc.client_ids()) == n_clients)
        svc.show(sim, terrain=terrain, model=model)
        views = [svc.view(c) for c in svc.client_ids()]
        for view in views:
            inner = view.tick

            def timed(dt: float, inner=inner):
                t0 = time.perf_counter()
                out = inner(dt)
                durations.append(time.perf_counter() - t0)
                return out

            view.tick = timed  # the playback thread calls self.tick
        time.sleep(1.0)
        durations.clear()
        f0, c0, w0 = sum(v.frames for v in views), time.process_time(), time.perf_counter()
        time.sleep(seconds)
        f1, c1, w1 = sum(v.frames for v in views), time.process_time(), time.perf_counter()
        return {"frame_us": 1e6 * statistics.median(durations),
                "fps": (f1 - f0) / (w1 - w0) / n_clients,
                "cpu": 100.0 * (c1 - c0) / (w1 - w0)}
    finally:
        svc.stop()  # before the clients go, so no frame races their disconnect
        proc.stdin.close()
        proc.wait(30)


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--fast", action="store_true", help="fewer frames (for CI)")
    parser.add_argument("--clients", type=int, help=argparse.SUPPRESS)
    parser.add_argument("--port", type=int, help=argparse.SUPPRESS)
    args = parser.parse_args(argv)
    if args.clients:
        asyncio.run(_clients(args.port, args.clients))
        return
    frames, seconds = (500, 2.0) if args.fast else (5000, 5.0)
    model, terrain = CompassGait.goswami(), Slope(0.0525)
    q0, dq0 = from_drake(PASSIVE)
    sim = simulate(model, q0, dq0, terrain=terrain, steps=20)
    track = Track(walk_from(sim, terrain, model))
    ts = iter(np.random.default_rng(0).uniform(track.t0, track.t1, 10 * frames))
    base = _median_us(lambda: track.state(next(ts)), frames)
    runs = {n: playback(sim, model, terrain, n, seconds) for n in (1, 8)}
    print(f"bench_viz: 20-step passive walk ({track.walk.t.size} samples), playback at 60 Hz "
          f"for {seconds:g} s per row; clients in a child process")
    print(f"{'':44s} {'median µs':>10s} {'vs base':>8s} {'frames/s':>9s} {'server CPU':>11s}")
    print(f"{'baseline: pose computation (Track.state)':44s} {base:10.1f} {1.0:7.1f}×")
    for n, r in runs.items():
        name = f"frame update, {n} client{'s' if n > 1 else ''} connected"
        print(f"{name:44s} {r['frame_us']:10.1f} {r['frame_us'] / base:7.1f}× "
              f"{r['fps']:9.1f} {r['cpu']:10.1f}%")
    print("(frame update = one client's poses, impacts/trail, follow camera and readouts in "
          "client.atomic(); server CPU = this process, % of one core, all clients)")


if __name__ == "__main__":
    main()
