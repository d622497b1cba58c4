"""Helpers for the browser UI tests: the real server as a subprocess on free loopback ports
(API and 3D view), Debian Chromium through Playwright, the scenario in the URL, polling."""

from __future__ import annotations

import base64
import json
import os
import shutil
import signal
import subprocess
import sys
import time
import urllib.error
import urllib.request
from collections.abc import Iterator
from contextlib import contextmanager, suppress
from dataclasses import dataclass
from pathlib import Path

from tests.viz_helpers import free_port, wait_for

ROOT = Path(__file__).resolve().parents[2]
ARTIFACTS = ROOT / "test-artifacts"
CHROMIUM_ARGS = ["--headless", "--no-sandbox", "--disable-gpu",
                 "--disable-background-networking", "--disable-quic", "--no-first-run",
                 "--disable-component-update", "--disable-sync"]
LAPTOP = {"width": 1280, "height": 800}
PHONE = {"width": 390, "height": 844}


def chromium() -> str | None:
    return shutil.which("chromium")


@dataclass(frozen=True)
class Server:
    url: str
    viz_port: int

    def get(self, path: str):
        with urllib.request.urlopen(self.url + path, timeout=60) as r:
            return json.loads(r.read())

    def post(self, path: str, body) -> tuple[int, dict]:
        req = urllib.request.Request(self.url + path, data=json.dumps(body).encode(),
                                     method="POST", headers={"content-type": "application/json"})
        try:
            with urllib.request.urlopen(req, timeout=60) as r:
                return r.status, json.loads(r.read())
        except urllib.error.HTTPError as e:
            return e.code, json.loads(e.read())


@contextmanager
def running_server(viz: bool = True) -> Iterator[Server]:
    """``gait-explorer serve`` on a free port with the 3D view on another (or none),
    stopped after."""
    port, viz_port = free_port(), free_port()
    view = ["--viz-port", str(viz_port)] if viz else ["--no-viz"]
    proc = subprocess.Popen(
        [sys.executable, "-m", "server.cli.main", "serve", "--port", str(port), *view,
         "--log-level", "warning"], cwd=ROOT, stdout=subprocess.PIPE,
        stderr=subprocess.STDOUT, text=True, start_new_session=True)
    url = f"http://127.0.0.1:{port}"
    try:
        for _ in range(600):  # start-up warms worker processes: up to 60 s
            if proc.poll() is not None:
                raise RuntimeError(f"server exited: {proc.stdout.read()}")
            try:
                with urllib.request.urlopen(f"{url}/api/health", timeout=1) as r:
                    if r.status == 200:
                        break
            except OSError:
                time.sleep(0.1)
        else:
            raise RuntimeError("server did not start")
        yield Server(url, viz_port)
    finally:
        os.killpg(proc.pid, signal.SIGINT)
        try:
            proc.wait(30)
        except subprocess.TimeoutExpired:
            os.killpg(proc.pid, signal.SIGKILL)
            proc.wait(10)


def scenario(page) -> dict:
    """The scenario the page keeps in its URL hash (``#s=`` base64url JSON)."""
    hash_ = page.evaluate("location.hash")
    assert hash_.startswith("#s="), hash_
    raw = hash_[3:]
    return json.loads(base64.urlsafe_b64decode(raw + "=" * (-len(raw) % 4)))


def settled(page, root: str = "#view-design") -> bool:
    """The designer has answered the latest edit and the URL holds it."""
    return page.evaluate(
        """(sel) => { const r = document.querySelector(sel);
                      return !r.dataset.busy && r.dataset.state === 'ok'; }""", root)


def shot(target, name: str) -> bytes:
    ARTIFACTS.mkdir(exist_ok=True)
    png = target.screenshot()
    (ARTIFACTS / name).write_bytes(png)
    return png


def scenario_url(server: Server, s: dict) -> str:
    """A link to the page holding scenario ``s`` (what the page writes into its URL)."""
    raw = base64.urlsafe_b64encode(json.dumps(s).encode()).decode().rstrip("=")
    return f"{server.url}/#s={raw}"


class Recorder:
    """Every request the page (and its 3D-view iframe) makes, with the JSON bodies it
    posts, and every console error."""

    def __init__(self, page):
        self.requests: list[str] = []
        self.posts: list[tuple[str, object]] = []
        self.errors: list[str] = []
        page.on("request", self._request)
        page.on("console", lambda m: m.type == "error" and self.errors.append(m.text))
        page.on("pageerror", lambda e: self.errors.append(f"page error: {e}"))

    def _request(self, r) -> None:
        self.requests.append(r.url)
        if r.method == "POST" and r.post_data:
            with suppress(ValueError):
                self.posts.append((r.url, json.loads(r.post_data)))

    def posted(self, path: str) -> list[object]:
        """The bodies posted to ``path`` (e.g. ``/api/simulate``), oldest first."""
        return [body for url, body in self.posts if url.split("?")[0].endswith(path)]


def open_page(browser, server: Server, viewport=LAPTOP, url: str | None = None,
              settle: bool = True):
    """A new page on the explorer, ready (and the designer's first answer in, if
    ``settle``); returns ``(page, recorder)``."""
    page = browser.new_page(viewport=viewport)
    rec = Recorder(page)
    page.goto(url or server.url + "/")
    page.wait_for_selector("body[data-ready=true]", timeout=60_000)
    if settle:
        wait_for(lambda: settled(page), timeout=60, what="the designer's first analysis")
    return page, rec


def phone_shot(page, name: str) -> None:
    """The page at phone width (nothing sticking out sideways), whole, into
    ``test-artifacts/``."""
    page.set_viewport_size(PHONE)
    page.wait_for_function(f"document.documentElement.scrollWidth <= {PHONE['width']}")
    ARTIFACTS.mkdir(exist_ok=True)
    (ARTIFACTS / name).write_bytes(page.screenshot(full_page=True))


#: The top edge of the viewer's control sheet (viser's layout for a narrow viewer: a fixed
#: panel at the bottom), in the viewer's own pixels; null when it has none.
SHEET_TOP = """() => { for (const e of document.querySelectorAll('body *')) {
    const s = getComputedStyle(e);
    if (s.position === 'fixed' && s.bottom === '0px' && e.getBoundingClientRect().height > 40)
      return e.getBoundingClientRect().top; }
  return null; }"""


def scene_box(page) -> tuple[int, int, int, int]:
    """The part of the page's 3D view its controls leave uncovered: above the viewer's
    control sheet when it has one (a narrow viewer), else the whole view."""
    box = page.locator("#viz-frame").bounding_box()
    top = page.frame_locator("#viz-frame").locator("body").evaluate(SHEET_TOP)
    return (0, 0, int(box["width"]), int(top) if top else int(box["height"]))


def walker_in_view(page, min_pixels: int = 150) -> bool:
    """The 3D view shows the walker's stance leg where its controls leave it uncovered."""
    from tests.viz_helpers import hue_counts

    png = page.locator("#viz-frame").screenshot()
    return hue_counts(png, scene_box(page))["stance"] > min_pixels
