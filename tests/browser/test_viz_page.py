"""The 3D view inside the explorer's page: each page its own view, and playback that
never blocks the page.

The view is viser's page in an iframe. Each explorer page makes up a session id, opens
its own viewer and names the session when it shows a walk, so a fresh page starts empty.
The viewer runs under another loopback site than the page (127.0.0.1 ↔ localhost), so
Chromium gives it a renderer process of its own and its WebGL drawing (slow under
software rendering, as here) cannot stall the page's main thread; while the page is
hidden or the view off-screen the server sends it no frames at all.

Frame cost is measured with a requestAnimationFrame gap probe in the page and written to
``test-artifacts/viz_frame_cost.json``; the assertions are on what does not depend on the
machine's speed: which process draws the view, and how many frames the server sends.
"""

import json
import time

from tests.ui_helpers import (
    ARTIFACTS,
    LAPTOP,
    PHONE,
    open_page,
    scene_box,
    shot,
    wait_for,
)
from tests.viz_helpers import hue_counts

#: The explorer's live playback rate (server.viz.viewer.APP_FPS).
APP_FPS = 30.0

PROBE = """() => { window.__gaps = []; let last = performance.now();
  const f = (t) => { window.__gaps.push(t - last); last = t; requestAnimationFrame(f); };
  requestAnimationFrame(f); }"""


class ViewerFrames:
    """Websocket frames the page's viewer receives from the 3D view's server."""

    def __init__(self, page, viz_port: int):
        self.count = 0
        self.port = viz_port
        page.on("websocket", self._socket)

    def _socket(self, ws) -> None:
        if f":{self.port}/" in ws.url:
            ws.on("framereceived", self._frame)

    def _frame(self, _payload) -> None:
        self.count += 1


def _until(page, predicate, what: str, timeout: float = 60.0) -> None:
    """Poll ``predicate`` while Playwright delivers the page's events (a readiness wait)."""
    deadline = time.monotonic() + timeout
    while not predicate():
        if time.monotonic() > deadline:
            raise AssertionError(f"timed out after {timeout} s waiting for {what}")
        page.wait_for_timeout(25)


def _simulated(page) -> None:
    page.click("#tab-simulate")
    page.wait_for_selector("#viz-frame")
    page.click("#sim-run")
    page.wait_for_selector("#viz-panel[data-shown]", timeout=120_000)


def _parent_frames(page, n: int) -> None:
    """Wait until the page has drawn ``n`` more animation frames (a span of the page's own
    time, long or short as the machine allows)."""
    start = page.evaluate("window.__gaps.length")
    _until(page, lambda: page.evaluate("window.__gaps.length") >= start + n,
           f"{n} animation frames of the page", timeout=120)


def test_a_fresh_page_has_its_own_empty_view(browser, server):
    a, rec_a = open_page(browser, server)
    b = None
    try:
        _simulated(a)
        b, rec_b = open_page(browser, server)
        b.click("#tab-simulate")
        frame_b = b.wait_for_selector("#viz-frame")
        assert a.get_attribute("#viz-frame", "src") != frame_b.get_attribute("src")
        viewer_b = b.frame_locator("#viz-frame")
        hint = viewer_b.get_by_text("Nothing to show yet")
        hint.wait_for(timeout=60_000)
        assert "POST" not in viewer_b.locator("body").text_content()
        shot(b, "fix3_fresh_page_empty_view_1280.png")
        counts = hue_counts(frame_b.screenshot(), scene_box(b))
        assert counts["stance"] < 50 and counts["terrain"] < 50, counts
        # The first page still plays its own walk.
        frame_a = a.locator("#viz-frame")
        wait_for(lambda: hue_counts(frame_a.screenshot(), scene_box(a))["stance"] > 300,
                 timeout=60, what="page A's walker")
        # Page B's own run reaches page B's view.
        b.click("#sim-run")
        b.wait_for_selector("#viz-panel[data-shown]", timeout=120_000)
        wait_for(lambda: hue_counts(frame_b.screenshot(), scene_box(b))["stance"] > 300,
                 timeout=60, what="page B's walker")
        assert a.get_attribute("#viz-panel", "data-shown") != b.get_attribute(
            "#viz-panel", "data-shown")
    finally:
        a.close()
        if b is not None:
            b.close()
    assert rec_a.errors == [] and rec_b.errors == []


def test_playback_never_blocks_the_page_and_pauses_when_unseen(browser, server):
    page, rec = open_page(browser, server)
    frames = ViewerFrames(page, server.viz_port)
    try:
        _simulated(page)
        page.wait_for_selector("#viz-panel[data-visible=true]")
        _until(page, lambda: frames.count > 10, "frames of the walk")
        # The viewer is drawn by a renderer process of its own: an out-of-process iframe.
        cdp = page.context.new_cdp_session(page)
        targets = cdp.send("Target.getTargets")["targetInfos"]
        assert any(t["type"] == "iframe" and f":{server.viz_port}/" in t["url"]
                   for t in targets), targets
        # Frame cost in the page while the walk plays (recorded, not asserted: it is the
        # machine's speed) and the server's frame rate (at most the playback rate).
        page.evaluate(PROBE)
        t0, c0 = time.monotonic(), frames.count
        _parent_frames(page, 180)
        rate = (frames.count - c0) / (time.monotonic() - t0)
        gaps = sorted(page.evaluate("window.__gaps"))
        cost = {"page_frames": len(gaps), "median_ms": gaps[len(gaps) // 2],
                "p95_ms": gaps[int(0.95 * len(gaps))], "max_ms": gaps[-1],
                "over_100_ms": sum(g > 100 for g in gaps), "viewer_frames_per_s": rate}
        ARTIFACTS.mkdir(exist_ok=True)
        (ARTIFACTS / "viz_frame_cost.json").write_text(json.dumps(cost, indent=2))
        assert rate <= 1.25 * APP_FPS, cost  # one websocket frame per tick, at most 30 a second
        shot(page, "fix2_view_playing_1280.png")

        def paused_while(hide, show, what: str) -> None:
            hide()
            page.wait_for_selector("#viz-panel[data-visible=false]", state="attached")
            before = frames.count
            _parent_frames(page, 60)
            assert frames.count - before <= 2, f"{frames.count - before} frames while {what}"
            show()
            page.wait_for_selector("#viz-panel[data-visible=true]")
            resumed = frames.count
            _until(page, lambda: frames.count > resumed + 5, f"frames after {what}")

        paused_while(lambda: page.click("#tab-design"), lambda: page.click("#tab-simulate"),
                     "on another tab")
        # From 900 px the view stays in sight beside the plots (sticky); on a phone it
        # scrolls away above them.
        page.set_viewport_size(PHONE)
        paused_while(lambda: page.locator("#step-table").scroll_into_view_if_needed(),
                     lambda: page.locator("#viz-frame").scroll_into_view_if_needed(),
                     "scrolled off-screen")
        page.set_viewport_size(LAPTOP)
        shot(page, "fix2_view_resumed_1280.png")
        hidden = """(h) => { Object.defineProperty(document, 'visibilityState',
                      { value: h ? 'hidden' : 'visible', configurable: true });
                    document.dispatchEvent(new Event('visibilitychange')); }"""
        paused_while(lambda: page.evaluate(hidden, True), lambda: page.evaluate(hidden, False),
                     "the page is hidden")
    finally:
        page.close()
    assert rec.errors == []
