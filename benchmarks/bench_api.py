"""Benchmark: the HTTP API under load, against a server this script starts and stops.

Starts ``gait-explorer serve`` on a free loopback port, then for each endpoint and each
number of concurrent clients (1 and 16; each client a thread with a keep-alive
connection, all of them in a process of their own that parses no more of HTTP than these
responses need, so that the clients take little of the cores the server shares) sends a
bounded number of requests (or stops after a time bound), and prints p50/p99 latency,
throughput and errors, and the CPU time per request of the server's event loop, its
other threads, its worker processes and the clients (from ``/proc``: where the cost is).
Requests vary the start slightly so that no two are the same. A baseline measured in the
same run, the direct gaitcore call (model + conversion for dynamics, ``simulate`` for the
walk), shows the HTTP overhead.

The zero-dynamics row is the gait designer's request (sent on every drag): a quintic
perturbed per request, 501 grid points, torque/force/friction limits, 8 step times and
8 phase-portrait curves; its baseline is the same task function called in-process.

The plan row asks POST /api/plan for 100 footsteps (``goal: {steps: 100}``) on flat
ground with ``best_first_viability`` and the server's default library (heavy_hip, 3600
primitives; built at the server's first start, then read from its data directory); the
start's x varies per request. Its baseline is gaitcore.plan on the same library file,
loaded in this process (with its search caches warm, as in a worker).

Every row prints the 1-minute load average of the machine beside its latencies (the
server, the clients and anything else running share the cores).

Then the server under abuse (the promises of ``tests/server/test_abuse.py``, measured):
``/api/health`` latency (median and max of 20 checks) while 8 clients download a
17.6 MB CSV and while 4 clients send bodies of 90 000 unknown keys (target: < 100 ms),
and a 10-step walk right after 8 clients abandoned a stiff VHC walk each (before the
fix: 118 s; it should take about what it takes alone).

The server runs on a temporary data directory (its SQLite database and stored results),
with the default library copied in from the user's data directory when it was built
there before (else built at start-up, once).

``--baseline TREE`` measures a second source tree's server (another checkout, e.g. the
main branch, each tree run by the interpreter of its own ``.venv`` when it has one) in the
same run, alternating with this one ``--rounds`` times (each round
starts each server afresh), and prints both and their ratios: machine load changes
between runs, so only figures from one run compare. ``--only simulate,dynamics`` limits
the endpoints; ``--no-abuse`` skips the abuse figures.

Targets on the 2-core reference machine: zero errors; p99 of a 10-step simulation
≤ 50 ms at 16 clients; /api/dynamics ≥ 500 requests/s; /api/zero-dynamics p50 ≤ 50 ms
for one client (the round trip of one drag).
"""

from __future__ import annotations

import argparse
import asyncio
import http.client
import json
import os
import shutil
import signal
import socket
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _timing import median_seconds

ROOT = Path(__file__).resolve().parents[1]
#: Per scenario: at most this many requests, and at most this many seconds.
MAX_REQUESTS = {"dynamics": 3000, "simulate": 400, "zero_dynamics": 1500, "plan": 600}
MAX_SECONDS = 20.0
CLIENTS = (1, 16)


def dynamics_body(i: int) -> dict:
    return {"model": "goswami", "u": 0.5,
            "state": {"convention": "drake", "x": [0.1, -0.2, 0.3 + 1e-6 * i, -0.4]}}


def simulate_body(i: int) -> dict:
    return {"model": "goswami", "steps": 10, "terrain": {"kind": "slope", "angle": 0.0525},
            "state": {"convention": "drake", "x": [0.0, 0.0, 0.4 + 1e-6 * (i % 1000), -2.0]}}


#: The 'flat' HZD gait's quintic (rounded); requests nudge ϑ_3, as a drag would.
DESIGN = {"kind": "bezier", "theta0": 1.4587, "thetaf": 1.6828,
          "coefficients": [-3.1415, -3.2357, -3.3998, -3.7658, -3.2861, -3.4243]}
SPEEDS = [0.2, 0.3, 0.4, 0.6, 0.8, 1.0, 1.5, 2.0]


def zero_dynamics_body(i: int) -> dict:
    coeffs = list(DESIGN["coefficients"])
    coeffs[3] += 1e-4 * (i % 200)
    return {"model": "goswami", "constraint": {**DESIGN, "coefficients": coeffs},
            "num": 501, "u_max": 40.0, "min_normal_force": 0.0, "mu": 0.6,
            "step_time_z0": SPEEDS, "portrait_z0": SPEEDS}


PLANNER = "best_first_viability"


def plan_body(i: int) -> dict:
    return {"terrain": {"kind": "flat"}, "goal": {"steps": 100}, "planner": PLANNER,
            "start": {"x": -0.9 + 1e-6 * (i % 1000)}}


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def data_dir() -> Path:
    """A temporary data directory holding the default library, if one was built before."""
    from server.settings import Settings
    from server.state.libraries import DEFAULT_MODEL, cache_name

    settings = Settings.from_env()
    name = cache_name(DEFAULT_MODEL(), settings.library_spec)
    directory = Path(tempfile.mkdtemp(prefix="gait-explorer-bench-"))
    if (settings.library_dir / name).is_file():
        shutil.copy2(settings.library_dir / name, directory / name)
    return directory


def python_of(tree: Path) -> str:
    """The interpreter of the source tree ``tree``: its own ``.venv`` when it has one (the
    packages that tree's ``pyproject.toml`` installs), else this one."""
    own = tree / ".venv" / "bin" / "python"
    return str(own) if own.is_file() else sys.executable


def start_server(directory: Path, tree: Path = ROOT) -> tuple[subprocess.Popen, int]:
    """The server of the source tree ``tree`` (run by :func:`python_of`) on a free port,
    once it answers."""
    port = _free_port()
    path = [str(tree), *filter(None, [os.environ.get("PYTHONPATH")])]  # the tree's code first
    env = {**os.environ, "PYTHONPATH": os.pathsep.join(path)}
    proc = subprocess.Popen([python_of(tree), "-m", "server.cli.main", "serve", "--port", str(port),
                             "--no-viz", "--log-level", "warning", "--data-dir", str(directory)],
                            cwd=tree, env=env, stdout=subprocess.DEVNULL, start_new_session=True)
    deadline = time.monotonic() + 600  # a first start builds the default library
    while time.monotonic() < deadline:
        try:
            conn = http.client.HTTPConnection("127.0.0.1", port, timeout=1)
            conn.request("GET", "/api/health")
            if conn.getresponse().status == 200:
                return proc, port
        except OSError:
            time.sleep(0.1)
    stop_server(proc)
    raise SystemExit("the server did not start within 600 s")


def stop_server(proc: subprocess.Popen) -> None:
    os.killpg(proc.pid, signal.SIGINT)
    try:
        proc.wait(30)
    except subprocess.TimeoutExpired:
        os.killpg(proc.pid, signal.SIGKILL)
        proc.wait()


def _request_bytes(path: str, body: bytes) -> bytes:
    return (f"POST {path} HTTP/1.1\r\nHost: 127.0.0.1\r\nContent-Type: application/json\r\n"
            f"Content-Length: {len(body)}\r\n\r\n").encode() + body


def _exchange(sock: socket.socket, request: bytes, buf: bytearray) -> tuple[int, bool]:
    """Send one request on a keep-alive connection and read its whole response: its status
    and whether the server keeps the connection open. Only what these responses need
    (a Content-Length, no chunking) is parsed, so that the client costs little CPU."""
    sock.sendall(request)
    n = 0
    while (end := buf.find(b"\r\n\r\n", 0, n)) < 0:
        n += _receive(sock, buf, n)
    head = bytes(buf[:end]).lower()
    total = end + 4 + int(head.split(b"content-length:", 1)[1].split(b"\r\n", 1)[0])
    if total > len(buf):
        buf.extend(bytes(total - len(buf)))
    while n < total:
        n += _receive(sock, buf, n)
    return int(head[9:12]), b"connection: close" not in head


def _receive(sock: socket.socket, buf: bytearray, n: int) -> int:
    with memoryview(buf) as view:
        got = sock.recv_into(view[n:])
    if not got:
        raise ConnectionError("the server closed the connection")
    return got


def _connect(port: int) -> socket.socket:
    sock = socket.create_connection(("127.0.0.1", port), timeout=60)
    sock.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
    return sock


def client_load(port: int, name: str, clients: int, total: int) -> dict:
    """``total`` requests of scenario ``name`` from ``clients`` threads, each with its own
    keep-alive connection: latencies [s], error statuses, wall time and this process's
    CPU time [s]. Runs in a process of its own (:func:`load`)."""
    path, make_body, _ = SCENARIOS[name]
    latencies: list[float] = []
    errors: list[str] = []
    counter = iter(range(total))
    lock = threading.Lock()
    stop_at = time.monotonic() + MAX_SECONDS

    def client() -> None:
        sock, buf = _connect(port), bytearray(1 << 20)
        while time.monotonic() < stop_at:
            with lock:
                i = next(counter, None)
            if i is None:
                break
            request = _request_bytes(path, json.dumps(make_body(i)).encode())
            t0 = time.perf_counter()
            try:
                status, keep = _exchange(sock, request, buf)
            except OSError as exc:
                status, keep = exc, False
            dt = time.perf_counter() - t0
            with lock:
                latencies.append(dt)
                if status != 200:
                    errors.append(str(status))
            if not keep:
                sock.close()
                sock = _connect(port)
        sock.close()

    threads = [threading.Thread(target=client) for _ in range(clients)]
    cpu0, t0 = time.process_time(), time.perf_counter()
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    return {"latencies": latencies, "errors": errors, "wall": time.perf_counter() - t0,
            "cpu": time.process_time() - cpu0}


def _session_cpu(session: int) -> dict[str, float]:
    """CPU time [s] so far of the server started in session ``session``: its event loop
    (the main thread), its other threads (the result store's writer, blocking reads) and
    its child processes (the workers and their forkserver)."""
    tick = os.sysconf("SC_CLK_TCK")
    out = {"loop": 0.0, "threads": 0.0, "workers": 0.0}

    def fields(stat: str) -> list[str]:
        return stat[stat.rindex(")") + 2:].split()

    for entry in os.listdir("/proc"):
        if not entry.isdigit():
            continue
        try:
            with open(f"/proc/{entry}/stat") as f:
                f_ = fields(f.read())
        except OSError:
            continue
        if int(f_[3]) != session:  # field 6 of stat: the session id
            continue
        if int(entry) != session:
            out["workers"] += (int(f_[11]) + int(f_[12])) / tick
            continue
        for tid in os.listdir(f"/proc/{entry}/task"):
            try:
                with open(f"/proc/{entry}/task/{tid}/stat") as f:
                    t_ = fields(f.read())
            except OSError:
                continue
            out["loop" if tid == entry else "threads"] += (int(t_[11]) + int(t_[12])) / tick
    return out


def load(proc: subprocess.Popen, port: int, name: str, clients: int, total: int) -> dict:
    """:func:`client_load` in a process of its own (so that the clients share no
    interpreter with anything else), with the CPU time the server spent meanwhile."""
    before = _session_cpu(proc.pid)
    run = subprocess.run([sys.executable, __file__, "--client", f"{port},{name},{clients},"
                          f"{total}"], capture_output=True, check=True, text=True)
    after = _session_cpu(proc.pid)
    got = json.loads(run.stdout)
    cpu = {k: after[k] - before[k] for k in after} | {"clients": got["cpu"]}
    return summarise(got["latencies"], len(got["errors"]), got["wall"], cpu)


def summarise(latencies: list[float], errors: int, wall: float, cpu: dict[str, float]) -> dict:
    lat = np.array(latencies)
    return {"n": lat.size, "errors": errors, "p50": np.percentile(lat, 50),
            "p99": np.percentile(lat, 99), "rate": lat.size / wall, "load": os.getloadavg()[0],
            "latencies": latencies, "wall": wall, "cpu": cpu}


def pooled(rows: list[dict]) -> dict:
    """One row from several rounds: percentiles of all their requests, the total rate."""
    return {**summarise([x for r in rows for x in r["latencies"]],
                        sum(r["errors"] for r in rows), sum(r["wall"] for r in rows),
                        {k: sum(r["cpu"][k] for r in rows) for k in rows[0]["cpu"]}),
            "load": max(r["load"] for r in rows)}


def _zero_dynamics_direct() -> None:
    from server.api.routes.zero_dynamics import analyse_args
    from server.api.schemas.zero_dynamics import ZeroDynamicsRequest
    from server.compute.tasks.walks import run_zero_dynamics

    body = ZeroDynamicsRequest.model_validate_json(json.dumps(zero_dynamics_body(0)))
    # A compass gait's arguments need no worker (services builds only other walkers).
    run_zero_dynamics(*asyncio.run(analyse_args(None, body)))


def baselines() -> dict[str, float]:
    from gaitcore import CompassGait, Slope, from_drake, simulate
    from server.api.convert import dynamics_result

    model = CompassGait.goswami()
    q, dq = from_drake(np.array([0.1, -0.2, 0.3, -0.4]))
    slope = Slope(0.0525)
    start = from_drake(np.array([0.0, 0.0, 0.4, -2.0]))
    return {
        "dynamics": median_seconds(lambda: dynamics_result(model, q, dq, 0.5, [0.0, 0.0]),
                                   repeats=201),
        "simulate": median_seconds(lambda: simulate(model, *start, terrain=slope, steps=10),
                                   repeats=15),
        "zero_dynamics": median_seconds(_zero_dynamics_direct, repeats=101),
    }


def plan_baseline(directory: Path) -> float:
    """gaitcore.plan on the server's default library file (after the server made it)."""
    from gaitcore import Flat, Goal, PlanStart, PrimitiveLibrary, plan
    from server.settings import Settings
    from server.state.libraries import DEFAULT_MODEL, cache_name

    settings = Settings.from_env()
    lib = PrimitiveLibrary.load(directory / cache_name(DEFAULT_MODEL(), settings.library_spec))
    c = lib.configuration_of(0.3, 0.0)
    k = np.flatnonzero((lib.start == c) & (lib.end == c) & lib.feasible)
    start = PlanStart(-0.9, c, float(0.5 * (lib.z_lo[k].max() + lib.z_hi[k].min())))
    p = plan(lib, Flat(), start, Goal(steps=100), planner=PLANNER)
    assert p.ok and p.steps == 100, p.message
    return median_seconds(lambda: plan(lib, Flat(), start, Goal(steps=100), planner=PLANNER),
                          repeats=31)


def _check_plan(port: int) -> None:
    conn = http.client.HTTPConnection("127.0.0.1", port, timeout=60)
    conn.request("POST", "/api/plan", json.dumps(plan_body(0)),
                 {"content-type": "application/json"})
    body = json.loads(conn.getresponse().read())
    conn.close()
    if body.get("status") != "success" or len(body["primitives"]) != 100:
        raise SystemExit(f"the benchmark plan did not succeed: {body.get('message', body)}")


def _request(port: int, method: str, path: str, body: bytes | None = None,
             timeout: float = 120) -> tuple[int, bytes]:
    conn = http.client.HTTPConnection("127.0.0.1", port, timeout=timeout)
    try:
        conn.request(method, path, body, {"content-type": "application/json"})
        r = conn.getresponse()
        return r.status, r.read()
    finally:
        conn.close()


def health_during(port: int, work, clients: int) -> tuple[float, float]:
    """Median and max /api/health latency [s] (20 checks, 50 ms apart) while ``clients``
    threads run ``work()``."""
    threads = [threading.Thread(target=work) for _ in range(clients)]
    for t in threads:
        t.start()
    waits = []
    for _ in range(20):
        t0 = time.perf_counter()
        _request(port, "GET", "/api/health")
        waits.append(time.perf_counter() - t0)
        time.sleep(0.05)
    for t in threads:
        t.join()
    return float(np.median(waits)), max(waits)


STIFF = {"model": "goswami", "steps": 100, "start": {"on_constraint": True},
         "controller": {"kind": "vhc", "constraint": {"kind": "gait", "name": "flat"},
                        "kp": 1e5, "kd": 1e3, "u_max": 1e5}}


def abuse(port: int) -> list[tuple[str, str]]:
    """The abuse figures, as (what, figure) lines."""
    out = []
    status, raw = _request(port, "POST", "/api/simulate", json.dumps(
        {"state": {"convention": "drake", "x": [0.0, 0.0, 0.4, -2.0]}, "steps": 100,
         "terrain": {"kind": "slope", "angle": 0.0525}, "t_max": 100.0,
         "sample_dt": 0.001}).encode())
    rid = json.loads(raw)["result_id"]
    size = len(_request(port, "GET", f"/api/results/{rid}.csv")[1])
    p50, top = health_during(port, lambda: _request(port, "GET", f"/api/results/{rid}.csv"), 8)
    out.append((f"health during 8 downloads of a {size / 1e6:.1f} MB CSV",
                f"median {p50 * 1e3:.1f} ms, max {top * 1e3:.1f} ms"))
    crowded = json.dumps({f"{i:x}": 0 for i in range(90_000)}, separators=(",", ":")).encode()
    p50, top = health_during(port, lambda: _request(port, "POST", "/api/simulate", crowded), 4)
    out.append((f"health during 4 bodies of 90 000 unknown keys ({len(crowded) // 1000} kB)",
                f"median {p50 * 1e3:.1f} ms, max {top * 1e3:.1f} ms"))
    socks = []
    for _ in range(8):
        s = socket.create_connection(("127.0.0.1", port))
        body = json.dumps(STIFF).encode()
        s.sendall(b"POST /api/simulate HTTP/1.1\r\nHost: localhost\r\nContent-Type: "
                  b"application/json\r\nContent-Length: %d\r\n\r\n" % len(body) + body)
        socks.append(s)
    time.sleep(2.0)
    for s in socks:
        s.close()
    t0 = time.perf_counter()
    status, _ = _request(port, "POST", "/api/simulate", json.dumps(simulate_body(0)).encode())
    out.append(("10-step walk after 8 abandoned stiff walks",
                f"{(time.perf_counter() - t0) * 1e3:.0f} ms (status {status})"))
    return out


SCENARIOS = {"dynamics": ("/api/dynamics", dynamics_body, "POST /api/dynamics"),
             "simulate": ("/api/simulate", simulate_body, "POST /api/simulate (10 steps)"),
             "zero_dynamics": ("/api/zero-dynamics", zero_dynamics_body,
                               "POST /api/zero-dynamics (501)"),
             "plan": ("/api/plan", plan_body, "POST /api/plan (100 steps)")}


def measure(tree: Path, names: list[str], base: dict[str, float], with_abuse: bool
            ) -> tuple[dict[tuple[str, int], dict], list[tuple[str, str]]]:
    """The rows of one server (of source tree ``tree``) on a fresh data directory."""
    directory = data_dir()
    proc, port = start_server(directory, tree)
    rows: dict[tuple[str, int], dict] = {}
    abused: list[tuple[str, str]] = []
    try:
        if "plan" in names:
            _check_plan(port)
            if "plan" not in base:
                base["plan"] = plan_baseline(directory)
        for name in names:
            load(proc, port, name, 4, 20)  # warm up
            for clients in CLIENTS:
                rows[name, clients] = load(proc, port, name, clients, MAX_REQUESTS[name])
        if with_abuse:
            abused = abuse(port)
    finally:
        stop_server(proc)
        shutil.rmtree(directory, ignore_errors=True)
    return rows, abused


def arguments(argv: list[str] | None) -> argparse.Namespace:
    p = argparse.ArgumentParser(description="The HTTP API under load (module docstring).")
    p.add_argument("--only", default=",".join(SCENARIOS),
                   help=f"comma-separated endpoints among {', '.join(SCENARIOS)} (default all)")
    p.add_argument("--baseline", type=Path, default=None,
                   help="another source tree whose server is measured in the same run")
    p.add_argument("--rounds", type=int, default=1,
                   help="with --baseline: alternate the two servers this many times")
    p.add_argument("--no-abuse", action="store_true", help="skip the abuse figures")
    p.add_argument("--client", default=None, help=argparse.SUPPRESS)  # port,name,clients,total
    args = p.parse_args(argv)
    args.names = [n.strip() for n in args.only.split(",") if n.strip()]
    unknown = sorted(set(args.names) - set(SCENARIOS))
    if unknown or not args.names:
        p.error(f"--only takes endpoints among {', '.join(SCENARIOS)}, got {args.only!r}")
    if args.rounds < 1:
        p.error("--rounds must be at least 1")
    return args


def main(argv: list[str] | None = None) -> None:
    args = arguments(argv)
    if args.client is not None:  # the clients' process of one row (load)
        port, name, clients, total = args.client.split(",")
        print(json.dumps(client_load(int(port), name, int(clients), int(total))))
        return
    base = baselines()
    trees = [("this", ROOT)]
    if args.baseline is not None:
        trees.append(("baseline", args.baseline.resolve()))
    runs: dict[str, list[dict[tuple[str, int], dict]]] = {label: [] for label, _ in trees}
    abused: list[tuple[str, str]] = []
    for round_ in range(args.rounds):
        order = trees if round_ % 2 == 0 else trees[::-1]  # neither always goes first
        for label, tree in order:
            rows, out = measure(tree, args.names, base,
                                with_abuse=not args.no_abuse and label == "this" and not abused)
            runs[label].append(rows)
            abused = abused or out
    print(f"HTTP API on 127.0.0.1, {os.cpu_count()} cores; server and clients share them.")
    if args.baseline is not None:
        print(f"this: {ROOT}; baseline: {args.baseline.resolve()}; {args.rounds} round(s), "
              "alternating; percentiles over the requests of every round.")
    print(f"{'endpoint':<31}{'server':>9}{'clients':>8}{'requests':>10}{'errors':>8}"
          f"{'p50 ms':>9}{'p99 ms':>9}{'req/s':>9}{'direct ms':>11}{'load':>7}")
    total_errors = 0
    for name in args.names:
        for clients in CLIENTS:
            summary = {label: pooled([rows[name, clients] for rows in runs[label]])
                       for label, _ in trees}
            for label, _ in trees:
                r = summary[label]
                total_errors += r["errors"]
                print(f"{SCENARIOS[name][2]:<31}{label:>9}{clients:>8}{r['n']:>10}"
                      f"{r['errors']:>8}{r['p50'] * 1e3:>9.2f}{r['p99'] * 1e3:>9.2f}"
                      f"{r['rate']:>9.1f}{base[name] * 1e3:>11.3f}{r['load']:>7.2f}")
            if args.baseline is not None:
                this, ref = summary["this"], summary["baseline"]
                print(f"{'':<31}{'ratio':>9}{clients:>8}{'':>18}{this['p50'] / ref['p50']:>9.2f}"
                      f"{this['p99'] / ref['p99']:>9.2f}{this['rate'] / ref['rate']:>9.2f}")
    print("CPU time per request [ms] (user + system, over the whole row):")
    print(f"{'endpoint':<31}{'server':>9}{'clients':>8}{'loop':>8}{'threads':>9}"
          f"{'workers':>9}{'clients':>9}{'total':>8}")
    for name in args.names:
        for clients in CLIENTS:
            for label, _ in trees:
                r = pooled([rows[name, clients] for rows in runs[label]])
                cpu = {k: v / r["n"] * 1e3 for k, v in r["cpu"].items()}
                print(f"{SCENARIOS[name][2]:<31}{label:>9}{clients:>8}{cpu['loop']:>8.2f}"
                      f"{cpu['threads']:>9.2f}{cpu['workers']:>9.2f}{cpu['clients']:>9.2f}"
                      f"{sum(cpu.values()):>8.2f}")
    print("loop: the server's main thread (HTTP, routing, validation, pipes to the workers); "
          "threads: its other threads (the result store's writer, blocking reads); workers: "
          "its worker processes; clients: the benchmark's client process.")
    print("direct ms: baseline, the same gaitcore call in this process (median; for "
          "zero-dynamics the whole task, JSON included).")
    if args.baseline is not None:
        print("ratio: this server's figure over the baseline server's (p50, p99: lower is "
              "better; req/s: higher is better).")
    if "plan" in args.names:
        print(f"plan: flat ground, goal 100 footsteps, {PLANNER}, the default library "
              "(heavy_hip, 3600 primitives); checked to succeed with 100 steps before timing.")
    print("load: the 1-minute load average when the row finished (the highest of the rounds).")
    if abused:
        print("under abuse:")
        for what, figure in abused:
            print(f"  {what}: {figure}")
    print(f"errors: {total_errors}")
    if total_errors:
        raise SystemExit(1)


if __name__ == "__main__":
    main()
