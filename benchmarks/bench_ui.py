"""Benchmark: the gait designer in Chromium, from an edit to the redrawn analysis.

Drives the explorer (a real server on a free loopback port, no 3D view) with Debian's
chromium through Playwright and prints:

- edit → redraw: median time from a handle's edit (one ↑ keypress, the page idle before)
  to the designer's redrawn readout and plots (its ``analysed`` event) [ms];
- a drag of 20 pointer moves 16 ms apart: the edits it made, the requests it sent, the
  most in flight at once (all requests, and zero-dynamics analyses: the designer's rule is
  one analysis — φ's samples and the zero dynamics of one edit — in flight, plus the
  latest edit waiting), and the time from the last move to its redraw [ms];
- the baseline, measured in the same run: one ``POST /api/zero-dynamics`` of the same body
  straight from Python (the server's own time, no browser), and the ratio.

Run: ``python benchmarks/bench_ui.py [--fast]`` (``--fast``: fewer repeats).
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import signal
import socket
import statistics
import subprocess
import sys
import time
import urllib.request
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
CHROMIUM_ARGS = ["--headless", "--no-sandbox", "--disable-gpu",
                 "--disable-background-networking", "--disable-quic", "--no-first-run",
                 "--disable-component-update", "--disable-sync"]

#: Every API request's start and end in the page, and the most in flight at once.
PROBE = """(() => {
  const log = window.__requests = []; let open = 0; window.__maxOpen = 0;
  const fetch0 = window.fetch.bind(window);
  window.fetch = async (url, init) => {
    const r = { path: String(url).replace(location.origin, ''), t0: performance.now() };
    log.push(r); open += 1; window.__maxOpen = Math.max(window.__maxOpen, open);
    try { return await fetch0(url, init); } finally { open -= 1; r.t1 = performance.now(); }
  };
})();"""

#: Edit and redraw times of the designer, once the page is ready.
MARKS = """() => { const d = window.gaitExplorer.panels.designer;
  window.__edits = []; window.__redraws = [];
  d.editor.addEventListener('edit', () => window.__edits.push(performance.now()));
  d.addEventListener('analysed', () => window.__redraws.push(performance.now())); }"""

ANALYSES = ("/api/zero-dynamics", "/api/constraints/evaluate")


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _serve() -> tuple[subprocess.Popen, str]:
    port = _free_port()
    proc = subprocess.Popen([sys.executable, "-m", "server.cli.main", "serve", "--port",
                             str(port), "--no-viz", "--log-level", "warning"], cwd=ROOT,
                            stdout=subprocess.DEVNULL, stderr=subprocess.STDOUT,
                            start_new_session=True)
    url = f"http://127.0.0.1:{port}"
    for _ in range(1200):
        try:
            with urllib.request.urlopen(url + "/api/health", timeout=1):
                return proc, url
        except OSError:
            time.sleep(0.1)
    os.killpg(proc.pid, signal.SIGKILL)
    raise RuntimeError("the server did not start")


def _settled(page) -> None:
    page.wait_for_function("""() => { const r = document.querySelector('#view-design');
        return !r.dataset.busy && r.dataset.state === 'ok'; }""", timeout=120_000)


def _isolated_edits(page, n: int) -> list[float]:
    """Edit → redraw [ms] of ``n`` single keypresses, each from an idle page."""
    handle = page.locator('.bezier-editor .handle[data-index="2"]')
    out = []
    for i in range(n):
        before = page.evaluate("window.__redraws.length")
        handle.focus()
        page.keyboard.press("ArrowUp" if i % 2 == 0 else "ArrowDown")
        page.wait_for_function(f"window.__redraws.length > {before}", timeout=120_000)
        _settled(page)
        page.wait_for_timeout(150)
        edit, redraws = page.evaluate("[window.__edits.at(-1), window.__redraws]")
        out.append(min(t for t in redraws if t > edit) - edit)
    return out


def _drag(page, moves: int = 20) -> dict[str, float]:
    """One drag of a handle by ``moves`` pointer moves 16 ms apart."""
    page.evaluate("window.__requests.length = 0; window.__maxOpen = 0")
    start = page.evaluate("performance.now()")
    handle = page.locator('.bezier-editor .handle[data-index="3"]')
    handle.scroll_into_view_if_needed()
    page.evaluate("window.scrollBy(0, 200)")
    box = handle.bounding_box()
    x, y = box["x"] + box["width"] / 2, box["y"] + box["height"] / 2
    page.mouse.move(x, y)
    page.mouse.down()
    for k in range(1, moves + 1):
        page.mouse.move(x, y - 2 * k)
        page.wait_for_timeout(16)
    page.mouse.up()
    last_edit = page.evaluate("window.__edits.at(-1)")
    page.wait_for_function(f"window.__redraws.at(-1) > {last_edit}", timeout=120_000)
    _settled(page)
    page.wait_for_timeout(300)
    requests, most, redraws = page.evaluate(
        "[window.__requests, window.__maxOpen, window.__redraws]")
    redraw = min(t for t in redraws if t > last_edit)
    sent = [r for r in requests if r["path"].split("?")[0] in ANALYSES]
    zd = [r for r in sent if r["path"] == "/api/zero-dynamics"]
    return {"edits": page.evaluate(f"window.__edits.filter((t) => t > {start}).length"),
            "requests": len(sent), "zero_dynamics": len(zd),
            "max_in_flight": most, "max_zero_dynamics_in_flight": _most_open(zd),
            "last_move_to_redraw_ms": redraw - last_edit}


def _most_open(requests: list[dict]) -> int:
    """The most of ``requests`` open at one time (from their start and end times)."""
    ends = sorted([(r["t0"], 1) for r in requests] + [(r["t1"], -1) for r in requests])
    most = open_ = 0
    for _, step in ends:
        open_ += step
        most = max(most, open_)
    return most


def _server_baseline(url: str, body: dict, n: int) -> list[float]:
    data = json.dumps(body).encode()
    out = []
    for _ in range(n):
        req = urllib.request.Request(url + "/api/zero-dynamics", data=data, method="POST",
                                     headers={"content-type": "application/json"})
        t0 = time.perf_counter()
        with urllib.request.urlopen(req, timeout=60) as r:
            r.read()
        out.append(1e3 * (time.perf_counter() - t0))
    return out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--fast", action="store_true", help="fewer repeats")
    args = parser.parse_args()
    edits, drags = (5, 1) if args.fast else (15, 3)
    from playwright.sync_api import sync_playwright

    proc, url = _serve()
    try:
        with sync_playwright() as p:
            browser = p.chromium.launch(executable_path=shutil.which("chromium"),
                                        args=CHROMIUM_ARGS, headless=True)
            page = browser.new_page(viewport={"width": 1280, "height": 800})
            page.add_init_script(PROBE)
            page.goto(url + "/")
            page.wait_for_selector("body[data-ready=true]", timeout=120_000)
            _settled(page)
            page.evaluate(MARKS)
            body = page.evaluate("window.gaitExplorer.panels.designer.zeroDynamicsRequest("
                                 "window.gaitExplorer.panels.designer._entrySpeeds("
                                 "window.gaitExplorer.panels.designer.result))")
            _isolated_edits(page, 2)  # warm-up
            iso = _isolated_edits(page, edits)
            drag = [_drag(page) for _ in range(drags)]
            browser.close()
        base = _server_baseline(url, body, edits)
    finally:
        os.killpg(proc.pid, signal.SIGINT)
        proc.wait(30)
    med, base_med = statistics.median(iso), statistics.median(base)
    print(f"{'measure':52s} {'median':>10s}")
    print(f"{'edit → redraw (one keypress, idle page) [ms]':52s} {med:10.1f}")
    print(f"{'baseline: POST /api/zero-dynamics from Python [ms]':52s} {base_med:10.1f}")
    print(f"{'ratio edit→redraw / baseline':52s} {med / base_med:10.2f}")
    for key in ("edits", "requests", "zero_dynamics", "max_in_flight",
                "max_zero_dynamics_in_flight", "last_move_to_redraw_ms"):
        print(f"{'drag of 20 moves: ' + key:52s} "
              f"{statistics.median(d[key] for d in drag):10.1f}")


if __name__ == "__main__":
    main()
