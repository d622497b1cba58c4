"""The server under abuse, as a real process on a loopback port: abandoned requests,
smuggled requests, slow bodies, dropped event streams, and large downloads and error
bodies while the health check must stay quick.

The only timed assertions are the issue's own latency bound, asserted generously: the
health check answers within a second while the work runs (before: 2.7–31 s). The actual
figures are measured by ``benchmarks/bench_api.py``.
"""

from __future__ import annotations

import json
import socket
import threading
import time

import pytest

from tests.server.conftest import LONG_JOB
from tests.server.processes import ServerProcess

START = {"convention": "drake", "x": [0.0, 0.0, 0.4, -2.0]}
SLOPE = {"kind": "slope", "angle": 0.0525}
#: The issue's stiff VHC walk: tiny integration steps (minutes with the interpreted
#: simulator, about half a second compiled).
STIFF = {"model": "goswami", "steps": 100, "start": {"on_constraint": True},
         "controller": {"kind": "vhc", "constraint": {"kind": "gait", "name": "flat"},
                        "kp": 1e5, "kd": 1e3, "u_max": 1e5}}
#: Health latency bound of the issue (100 ms), with a 10× margin for a loaded 2-core box.
HEALTH_BOUND = 1.0


@pytest.fixture(scope="module")
def server(tmp_path_factory):
    srv = ServerProcess(tmp_path_factory.mktemp("data"), None, env={
        "GAIT_EXPLORER_REQUEST_TIME_LIMIT": "20", "GAIT_EXPLORER_BODY_TIMEOUT": "2",
        "GAIT_EXPLORER_COMPUTE_WORKERS": "1"}).start()
    yield srv
    if srv.proc is not None:
        srv.stop()


def raw(server: ServerProcess, data: bytes, timeout: float = 30) -> bytes:
    """Send ``data`` on a fresh connection; everything the server sends before closing."""
    with socket.create_connection(("127.0.0.1", server.port), timeout=timeout) as sock:
        sock.sendall(data)
        out = b""
        while chunk := sock.recv(65536):
            out += chunk
        return out


def post_bytes(path: str, body: bytes, extra: bytes = b"") -> bytes:
    return (f"POST {path} HTTP/1.1\r\nHost: localhost\r\nContent-Type: application/json\r\n"
            f"Content-Length: {len(body)}\r\n").encode() + extra + b"\r\n" + body


def health_latencies(server: ServerProcess, busy: threading.Event, n: int = 20) -> list[float]:
    """``n`` health checks' latencies [s] while ``busy`` is not set (at least one)."""
    out = []
    while len(out) < n and (not busy.is_set() or not out):
        t0 = time.perf_counter()
        assert server.request("GET", "/api/health")[0] == 200
        out.append(time.perf_counter() - t0)
        time.sleep(0.05)
    return out


def test_a_request_with_both_lengths_is_refused_and_nothing_smuggled(server):
    smuggled = b"GET /api/version HTTP/1.1\r\nHost: localhost\r\n\r\n"
    body = b"0\r\n\r\n" + smuggled
    reply = raw(server, post_bytes("/api/dynamics", body, b"Transfer-Encoding: chunked\r\n"))
    assert reply.startswith(b"HTTP/1.1 400") and reply.count(b"HTTP/1.1 ") == 1, reply
    assert b"connection: close" in reply.lower()


def test_abandoned_requests_are_stopped_and_do_not_delay_others(server):
    # Before: 8 abandoned stiff walks delayed a 10-step walk from 0.31 s to 118 s. The
    # compiled simulator walks one in about half a second, so with 8 sent to 2 workers and
    # dropped after 0.5 s some finish first; every other one must be stopped, at least one.
    socks = []
    for _ in range(8):
        s = socket.create_connection(("127.0.0.1", server.port))
        s.sendall(post_bytes("/api/simulate", json.dumps(STIFF).encode()))
        socks.append(s)
    time.sleep(0.5)
    for s in socks:
        s.close()
    t0 = time.perf_counter()
    status, walk = server.json("POST", "/api/simulate", {"state": START, "terrain": SLOPE,
                                                         "steps": 10}, timeout=60)
    waited = time.perf_counter() - t0
    assert status == 200 and walk["message"] == "completed 10 steps", walk
    print(f"10-step walk after 8 abandoned stiff walks: {waited:.2f} s")
    server.stop()
    try:
        stopped = server.log.count("client went away: stopped its simulate computation")
        answered = server.log.count('"POST /api/simulate HTTP/1.1" 200') - 1  # and ours
        assert stopped >= 1 and stopped + answered == 8, server.log
    finally:
        server.start()


def test_slow_bodies_are_cut_off(server):
    # Before: 3 000 half-sent bodies were held for over 55 s.
    partial = post_bytes("/api/dynamics", b"{" + b" " * 999)[:-990]
    socks = [socket.create_connection(("127.0.0.1", server.port), timeout=30)
             for _ in range(50)]
    for s in socks:
        s.sendall(partial)
    assert server.request("GET", "/api/health")[0] == 200
    replies = []
    for s in socks:
        with s:
            replies.append(s.recv(4096))
    assert all(r.startswith(b"HTTP/1.1 408") for r in replies), replies[:2]


def test_a_dropped_event_stream_logs_one_line(server):
    job = server.json("POST", "/api/jobs/simulate", LONG_JOB)[1]
    for _ in range(3):
        with socket.create_connection(("127.0.0.1", server.port)) as s:
            s.sendall(f"GET /api/jobs/{job['id']}/events HTTP/1.1\r\nHost: localhost\r\n"
                      "\r\n".encode())
            assert s.recv(4096).startswith(b"HTTP/1.1 200")
    time.sleep(0.5)
    server.json("DELETE", f"/api/jobs/{job['id']}")
    server.stop()
    lines = [line for line in server.log.splitlines() if "the client disconnected" in line]
    assert len(lines) == 3 and all(line.startswith("INFO:") for line in lines), server.log
    assert "Traceback" not in server.log and "unexpected error" not in server.log
    server.start()


def test_health_stays_quick_during_large_downloads(server):
    # Before: one 17.6 MB CSV download stalled /api/health for 2.7 s (8 at once: 10 s).
    status, walk = server.json("POST", "/api/simulate", {
        "state": START, "terrain": SLOPE, "steps": 100, "t_max": 100.0, "sample_dt": 0.001})
    assert status == 200, walk
    busy, sizes = threading.Event(), []

    def download() -> None:
        sizes.append(len(server.request("GET", f"/api/results/{walk['result_id']}.csv")[1]))

    threads = [threading.Thread(target=download) for _ in range(8)]
    for t in threads:
        t.start()
    waits = health_latencies(server, busy)
    for t in threads:
        t.join(120)
    busy.set()
    assert len(sizes) == 8 and min(sizes) > 5_000_000
    print(f"health during 8 CSV downloads of {sizes[0] / 1e6:.1f} MB: max "
          f"{max(waits) * 1e3:.0f} ms over {len(waits)} checks")
    assert max(waits) < HEALTH_BOUND


def test_health_stays_quick_while_a_huge_invalid_body_is_answered(server):
    # Before: a 979 kB body of 90 000 unknown keys made an 8 MB 422 and stalled the loop
    # for 2–31 s.
    body = json.dumps({f"{i:x}": 0 for i in range(90_000)}, separators=(",", ":")).encode()
    assert len(body) < 1 << 20
    busy, replies = threading.Event(), []

    def send() -> None:
        replies.append(server.request("POST", "/api/simulate", None, raw_body=body))

    threads = [threading.Thread(target=send) for _ in range(4)]
    for t in threads:
        t.start()
    waits = health_latencies(server, busy, n=10)
    for t in threads:
        t.join(120)
    assert all(code == 422 and len(text) < 20_000 for code, text in replies), replies[0]
    message = json.loads(replies[0][1])["message"]
    assert "has 90000 members, more than the 1000" in message
    print(f"health during 4 bodies of 90 000 unknown keys: max {max(waits) * 1e3:.0f} ms")
    assert max(waits) < HEALTH_BOUND
