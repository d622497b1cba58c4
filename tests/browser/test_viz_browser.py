"""The 3D view in a real browser: headless Debian Chromium driven by Playwright.

Screenshots go to ``test-artifacts/``. Pixels are counted by hue inside the 3D canvas,
away from the GUI panel (right) and viser's software-rendering notice (top left): blue is
the stance leg, orange the swing leg, green the terrain (see ``server.viz.scene``).
"""

import time

import numpy as np

from server.viz.service import VizService
from tests.viz_helpers import (
    ARTIFACTS,
    free_port,
    hue_counts,
    passive_walk,
    slope,
    stairs,
    wait_for,
)

VIEWPORT = {"width": 1280, "height": 720}
#: The part of the canvas that holds the scene: left of the GUI panel, below the notice,
#: above the playback bar of exported pages.
SCENE_BOX = (0, 160, 900, 670)


def _offline_context(browser):
    """A context that may load ``file://`` (and in-page blob/data) URLs and nothing else."""
    ctx = browser.new_context(viewport=VIEWPORT)
    blocked: list[str] = []

    def route(r):
        url = r.request.url
        if url.startswith(("file://", "blob:", "data:")):
            r.continue_()
        else:
            blocked.append(url)
            r.abort()

    ctx.route("**/*", route)
    return ctx, blocked


def _shot(page, name: str) -> bytes:
    ARTIFACTS.mkdir(exist_ok=True)
    png = page.screenshot()
    (ARTIFACTS / name).write_bytes(png)
    return png


def test_live_view_draws_the_walker_on_its_terrain(browser):
    model, sim = passive_walk(stairs(), steps=6)
    svc = VizService(port=free_port())
    svc.start()
    page = browser.new_page(viewport=VIEWPORT)
    try:
        page.goto(svc.url)
        (cid,) = wait_for(svc.client_ids, what="the page's websocket")
        wait_for(lambda: page.locator("canvas").count() > 0, what="canvas")
        time.sleep(1.0)
        empty = hue_counts(_shot(page, "viz_live_empty.png"), SCENE_BOX)
        svc.show(sim, terrain=stairs(), model=model, title="stairs")
        view = svc.view(cid)
        wait_for(lambda: view.frames > 20, what="playback frames")
        time.sleep(1.5)  # software WebGL: let a few frames render
        counts = []
        for k in range(3):
            counts.append(hue_counts(_shot(page, f"viz_live_walk_{k}.png"), SCENE_BOX))
            time.sleep(0.4)
    finally:
        page.close()
        svc.stop()
    assert empty["stance"] < 50 and empty["swing"] < 50 and empty["terrain"] < 50, empty
    _assert_walker_on_terrain(counts)


def _assert_walker_on_terrain(counts: list[dict[str, int]]) -> None:
    """The stance leg is drawn in front and always visible; the swing leg passes behind
    it at mid-stance, so it need only show in one of the shots."""
    assert all(c["stance"] > 300 for c in counts), counts
    assert max(c["swing"] for c in counts) > 300, counts
    assert all(c["terrain"] > 20_000 for c in counts), counts


def _playback_time(page) -> float | None:
    """The time shown in the exported page's playback bar (viser's own player)."""
    values = page.evaluate("Array.from(document.querySelectorAll('input')).map(i => i.value)")
    for v in values:
        try:
            return float(v)
        except ValueError:
            continue
    return None


def _exported_page(browser, tmp_path, steps: int):
    """A passive walk of ``steps`` steps exported as standalone HTML, written to disk, and
    a page of an offline context to open it in: ``(context, blocked requests, page)``."""
    model, sim = passive_walk(slope(), steps=steps)
    svc = VizService(port=free_port())
    try:
        html = svc.export_html(sim, terrain=slope(), model=model)
    finally:
        svc.stop()
    path = tmp_path / "walk.html"
    path.write_bytes(html)
    ctx, blocked = _offline_context(browser)
    return ctx, blocked, ctx.new_page()


def test_exported_html_plays_offline_from_disk(browser, tmp_path):
    ctx, blocked, page = _exported_page(browser, tmp_path, steps=6)
    try:
        page.goto((tmp_path / "walk.html").as_uri())
        wait_for(lambda: _playback_time(page) is not None, what="playback bar")
        # Nodes fade in when first created; wait until the scene is drawn once.
        wait_for(lambda: hue_counts(page.screenshot(), SCENE_BOX)["terrain"] > 20_000,
                 what="the scene to fade in")
        seen, shots = set(), []
        for k in range(3):
            seen.add(_playback_time(page))
            shots.append(_shot(page, f"viz_export_{k}.png"))
            time.sleep(0.7)
        seen.add(_playback_time(page))
    finally:
        ctx.close()
    assert blocked == []                       # it needed nothing from the network
    assert len(seen) >= 3, seen                # the clock advances (it loops at the end)
    _assert_walker_on_terrain([hue_counts(png, SCENE_BOX) for png in shots])
    # The walker moves: consecutive frames differ inside the scene.
    a, b = (np.frombuffer(s, dtype=np.uint8) for s in shots[:2])
    assert a.size != b.size or np.any(a != b)


def _dark_text(png: bytes) -> np.ndarray:
    """The readout line's band of the exported page (above the walker, right of viser's
    notice): a mask of its dark (text) pixels."""
    import io

    from PIL import Image

    grey = np.asarray(Image.open(io.BytesIO(png)).convert("L"), dtype=int)
    return grey[100:180, 400:1100] < 90


def test_exported_html_shows_the_readouts_as_it_plays(browser, tmp_path):
    """viser records no GUI panel, so the recording carries the readouts as a scene label
    (time, step, θ̇, energy) above the walker, changing as the walk plays."""
    ctx, blocked, page = _exported_page(browser, tmp_path, steps=4)
    try:
        page.goto((tmp_path / "walk.html").as_uri())
        first = wait_for(lambda: (m := _dark_text(page.screenshot())).sum() > 150 and [m],
                         timeout=60, what="the readout line")[0]
        wait_for(lambda: np.any(_dark_text(page.screenshot()) != first), timeout=60,
                 what="the readout to change as the walk plays")
        _shot(page, "fix10_export_readouts.png")
    finally:
        ctx.close()
    assert blocked == []
