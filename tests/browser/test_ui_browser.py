"""The browser UI (static/) against the real server, in headless Debian Chromium.

One server process (API and 3D view on free loopback ports) and one browser serve the
module. Numbers the page shows are compared with the API's own answers to the same
request, made by the test. Screenshots of every view go to ``test-artifacts/``.
"""

import csv
import io
import json
from urllib.parse import urlparse

import numpy as np
import pytest

from tests.reference import PASSIVE_PERIOD
from tests.ui_helpers import (
    ARTIFACTS,
    LAPTOP,
    PHONE,
    scenario,
    scene_box,
    settled,
    shot,
    wait_for,
)
from tests.viz_helpers import hue_counts

LOCAL_HOSTS = {"127.0.0.1", "localhost"}


class Recorder:
    """Every request the page (and its 3D-view iframe) makes, and every console error."""

    def __init__(self, page):
        self.requests: list[str] = []
        self.errors: list[str] = []
        page.on("request", lambda r: self.requests.append(r.url))
        page.on("console", lambda m: m.type == "error" and self.errors.append(m.text))
        page.on("pageerror", lambda e: self.errors.append(f"page error: {e}"))

    def hosts(self) -> set[str]:
        return {urlparse(u).hostname for u in self.requests if urlparse(u).scheme in
                ("http", "https", "ws", "wss")}


def open_page(browser, server, viewport=LAPTOP, url=None):
    page = browser.new_page(viewport=viewport)
    rec = Recorder(page)
    page.goto(url or server.url + "/")
    page.wait_for_selector("body[data-ready=true]", timeout=60_000)
    wait_for(lambda: settled(page), what="the designer's first analysis")
    return page, rec


def zero_dynamics_body(s: dict) -> dict:
    """What the page asks POST /api/zero-dynamics for the scenario (portraits aside)."""
    body = {"model": s["model"]["parameters"], "constraint": s["gait"]["constraint"],
            "num": 501, "max_points": 251}
    for k in ("u_max", "mu", "min_normal_force"):
        if s["design"][k] is not None:
            body[k] = s["design"][k]
    if s["design"]["slope"]:
        body["slope"] = s["design"]["slope"]
    return body


def dom_value(page, selector: str) -> str:
    return page.get_attribute(selector, "data-value")


def test_page_loads_with_no_console_errors_and_stays_on_localhost(browser, server):
    page, rec = open_page(browser, server)
    try:
        # The 3D view is embedded from the address the API gives, and connects once shown.
        page.click("#tab-simulate")
        frame = page.wait_for_selector("#viz-frame")
        assert urlparse(frame.get_attribute("src")).port == server.viz_port
        wait_for(lambda: server.get("/api/viz")["clients"], what="the iframe's viser client")
        assert page.text_content("#interval-lo")  # the designer's numbers arrived
    finally:
        page.close()
    assert rec.errors == []
    assert rec.requests, "recorded no requests at all"
    assert rec.hosts() <= LOCAL_HOSTS, rec.hosts()
    assert any(urlparse(u).port == server.viz_port for u in rec.requests)


def test_invalid_parameter_shows_the_servers_message_beside_the_field(browser, server):
    page, _ = open_page(browser, server)
    try:
        params = scenario(page)["model"]["parameters"]
        page.fill("#model-leg_com_from_foot", "1.5")
        error = page.wait_for_selector("#model-leg_com_from_foot-error:not([hidden])")
        status, body = server.post("/api/dynamics", {
            "model": {**params, "leg_com_from_foot": 1.5},
            "state": {"convention": "seed", "q": [1.8, -3.6], "dq": [0.0, 0.0]}})
        assert status == 422
        assert error.text_content() == body["detail"][0]["msg"]
        assert "leg_com_from_foot" in error.text_content()
        assert page.get_attribute("#model-leg_com_from_foot", "aria-invalid") == "true"
        # A field bound: the pydantic message goes beside leg_mass, not elsewhere.
        page.fill("#model-leg_com_from_foot", "0.5")
        page.wait_for_selector("#model-leg_com_from_foot-error", state="hidden")
        page.fill("#model-leg_mass", "-1")
        error = page.wait_for_selector("#model-leg_mass-error:not([hidden])")
        status, body = server.post("/api/dynamics", {
            "model": {**params, "leg_mass": -1.0},
            "state": {"convention": "seed", "q": [1.8, -3.6], "dq": [0.0, 0.0]}})
        assert status == 422 and error.text_content() == body["detail"][0]["msg"]
        assert page.is_hidden("#model-hip_mass-error")
    finally:
        page.close()


def _interval(page) -> dict:
    return {k: dom_value(page, f"#{k}") for k in ("interval-lo", "interval-hi",
                                                   "interval-lower-limit", "fixed-point")}


def _curves(page) -> str:
    return page.get_attribute("#plot-portrait", "data-curves")


def _wait_settled(page, before_seq: str | None) -> None:
    wait_for(lambda: settled(page) and page.get_attribute("#view-design", "data-seq") != before_seq,
             what="the designer to answer the edit")
    # The URL follows edits within 100 ms; wait until it holds the constraint on screen.
    wait_for(lambda: scenario(page)["gait"]["constraint"]["coefficients"] == page.evaluate(
        "window.gaitExplorer.store.s.gait.constraint.coefficients"), what="the URL")


def _check_against_api(page, server) -> dict:
    s = scenario(page)
    status, zd = server.post("/api/zero-dynamics", zero_dynamics_body(s))
    assert status == 200, zd
    shown = _interval(page)
    assert float(shown["interval-lo"]) == pytest.approx(zd["admissible"]["z_lo"], rel=1e-12)
    hi = zd["admissible"]["z_hi"]
    assert (shown["interval-hi"] == "") if hi is None else (
        float(shown["interval-hi"]) == pytest.approx(hi, rel=1e-12))
    assert shown["interval-lower-limit"] == zd["admissible"]["lower_limit"]
    assert float(shown["fixed-point"]) == pytest.approx(zd["fixed_point"]["z_star"], rel=1e-12)
    return zd


def test_dragging_a_control_point_updates_the_portrait_and_the_interval(browser, server):
    page, _ = open_page(browser, server)
    try:
        _check_against_api(page, server)
        before, curves = _interval(page), _curves(page)
        coefficients = scenario(page)["gait"]["constraint"]["coefficients"]
        seq = page.get_attribute("#view-design", "data-seq")
        handle = page.locator('.bezier-editor .handle[data-index="3"]')
        handle.scroll_into_view_if_needed()
        box = handle.bounding_box()
        x, y = box["x"] + box["width"] / 2, box["y"] + box["height"] / 2
        page.mouse.move(x, y)
        page.mouse.down()
        for k in range(1, 6):
            page.mouse.move(x, y - 8 * k)
        page.mouse.up()
        _wait_settled(page, seq)
        after = scenario(page)["gait"]["constraint"]["coefficients"]
        assert after[3] > coefficients[3] and after[:3] == coefficients[:3]
        assert _interval(page) != before and _curves(page) != curves
        _check_against_api(page, server)
        shot(page, "ui_design_after_drag_1280.png")

        # Keyboard: a focused handle moves by 0.01 rad per arrow key.
        seq = page.get_attribute("#view-design", "data-seq")
        page.focus('.bezier-editor .handle[data-index="2"]')
        for _ in range(3):
            page.keyboard.press("ArrowDown")
        _wait_settled(page, seq)
        moved = scenario(page)["gait"]["constraint"]["coefficients"]
        assert moved[2] == pytest.approx(after[2] - 0.03, abs=1e-6)  # handles keep 1e-6 rad
        zd = _check_against_api(page, server)

        # The URL reproduces the scenario: a reload shows the same constraint and numbers.
        url, shown = page.url, _interval(page)
        page.close()
        page, _ = open_page(browser, server, url=url)
        assert scenario(page)["gait"]["constraint"]["coefficients"] == moved
        assert _interval(page) == shown
        assert float(shown["interval-lo"]) == pytest.approx(zd["admissible"]["z_lo"], rel=1e-12)
    finally:
        page.close()


#: Inside the iframe's screenshot: right of viser's software-rendering notice (top left)
#: and left of its GUI panel (right).
def test_simulate_on_blocks_plays_the_walk_in_the_3d_view(browser, server):
    page, rec = open_page(browser, server)
    try:
        page.click("#tab-simulate")
        assert page.input_value("#sim-terrain-kind") == "random_blocks"
        page.click("#sim-run")
        page.wait_for_selector("#step-table tbody tr", timeout=60_000)
        page.wait_for_selector("#viz-panel[data-shown]")
        rows = page.locator("#step-table tbody tr").count()
        href = page.get_attribute("#sim-downloads a[href$='.json']", "href")
        result = server.get(urlparse(href).path)
        assert rows == len(result["steps"]) >= 1
        assert result["terrain"]["kind"] == "blocks"
        status = page.text_content("#sim-status")
        assert result["message"] in status and result["status"] in status
        frame = page.locator("#viz-frame")
        frame.scroll_into_view_if_needed()
        def walker_drawn():
            c = hue_counts(frame.screenshot(), scene_box(page))
            return c if c["stance"] > 300 and c["terrain"] > 5000 else None

        counts = wait_for(walker_drawn, timeout=45, what="the walker in the 3D view")
        shot(frame, "ui_viz_walk.png")
        assert counts["stance"] > 300 and counts["terrain"] > 5000
        # The swing leg passes behind the stance leg at mid-stance: seen in some frame.
        wait_for(lambda: hue_counts(frame.screenshot(), scene_box(page))["swing"] > 100,
                 timeout=30, what="the orange swing leg")
        shot(page, "ui_simulate_1280.png")
    finally:
        page.close()
    assert rec.errors == []
    assert rec.hosts() <= LOCAL_HOSTS, rec.hosts()


def plan_body(s: dict, planner: str) -> dict:
    """What the plan panel asks POST /api/plan for the scenario and one planner."""
    p = s["plan"]
    body = {"terrain": p["terrain"], "planner": planner, "cost": p["cost"],
            "goal": {"x": p["goal_x"]}}
    if p["library"]:
        body["library"] = p["library"]
    if p["z0"] is not None:
        body["start"] = {"z": p["z0"]}
    return body


def test_plan_and_execute(browser, server):
    page, rec = open_page(browser, server)
    try:
        page.click("#tab-plan")
        page.wait_for_selector("#plan-library option", state="attached", timeout=60_000)
        assert page.input_value("#plan-library") == "default"
        # The page's walker is goswami, the default library heavy_hip's: the tab says so
        # and picks the library's walker in one click (never plans for another silently).
        page.wait_for_selector("#plan-library-walker[data-match=false]", timeout=60_000)
        page.click("#plan-pick-walker")
        page.wait_for_selector("#plan-library-walker[data-match=true]", timeout=60_000)
        page.click("#plan-run")
        page.wait_for_selector("#view-plan[data-state]", timeout=60_000)
        assert page.get_attribute("#view-plan", "data-state") == "planned"
        s = scenario(page)
        # The page draws the plan of the first planner that found one: the API's answer.
        planners = [r.get_attribute("data-planner")
                    for r in page.locator("#plan-compare tbody tr").all()]
        assert planners == s["plan"]["planners"]
        first = next(p for p in planners if page.get_attribute(
            f'#plan-compare tr[data-planner="{p}"]', "data-status") == "success")
        status, api_plan = server.post("/api/plan", plan_body(s, first))
        assert status == 200 and api_plan["status"] == "success"
        drawn = int(page.get_attribute("#plan-profile", "data-footholds"))
        assert drawn == len(api_plan["footholds"]) >= 2
        assert page.locator("#plan-profile .foothold").count() == drawn
        assert page.locator("#plan-profile .band").count() == len(api_plan["z_plus"])
        assert api_plan["message"] in page.text_content("#plan-status")
        page.click("#plan-execute")
        page.wait_for_selector("#exec-status", timeout=120_000)
        assert page.get_attribute("#exec-status", "data-status") == "success"
        assert int(page.get_attribute("#plan-execution", "data-footholds")) >= 2
        page.wait_for_selector("#viz-panel[data-shown]", timeout=60_000)
        shown = page.get_attribute("#viz-panel", "data-shown")
        walked = server.get(f"/api/results/{shown}.json")
        assert walked["status"] == "success" and walked["planner"] == s["plan"]["exec_planner"]
        assert walked["horizon"] == s["plan"]["horizon"]
        shot(page, "ui_plan_1280.png")
        url, s = page.url, scenario(page)
        page.reload()
        page.wait_for_selector("body[data-ready=true]")
        assert scenario(page)["plan"] == s["plan"] and page.url == url
        assert page.input_value("#plan-cost") == s["plan"]["cost"]
        assert page.input_value("#plan-horizon") == str(s["plan"]["horizon"])
    finally:
        page.close()
    assert rec.errors == []


def test_screenshots_of_each_view_and_the_phone_layout(browser, server):
    ARTIFACTS.mkdir(exist_ok=True)
    page, rec = open_page(browser, server)
    try:
        shot(page, "ui_design_1280.png")
        page.click("#tab-cycle")
        page.click("#cycle-run")
        page.wait_for_selector("#cycle-period[data-value]", timeout=60_000)
        # The passive Goswami gait on the 0.0525 rad slope: the published step period.
        assert float(page.get_attribute("#cycle-period", "data-value")) == pytest.approx(
            PASSIVE_PERIOD, abs=1e-6)
        assert page.locator("#cycle-eigenvalues .eigenvalue").count() == 3
        shot(page, "ui_cycle_1280.png")
        page.click("#tab-plan")
        shot(page, "ui_plan_tab_1280.png")
        # Keyboard: the tabs move with the arrow keys and show a focus ring.
        page.focus("#tab-plan")
        page.keyboard.press("ArrowLeft")
        assert page.get_attribute("#tab-cycle", "aria-selected") == "true"
        assert page.evaluate("getComputedStyle(document.activeElement).outlineStyle") != "none"
    finally:
        page.close()
    page, _ = open_page(browser, server, viewport=PHONE)
    try:
        for tab in ("design", "simulate", "cycle", "plan", "analysis"):
            page.click(f"#tab-{tab}")
            # Nothing sticks out sideways at phone width.
            assert page.evaluate("document.documentElement.scrollWidth") <= PHONE["width"], tab
            (ARTIFACTS / f"ui_{tab}_390.png").write_bytes(page.screenshot(full_page=True))
    finally:
        page.close()
    assert rec.errors == []


def test_every_input_has_a_label(browser, server):
    page, _ = open_page(browser, server)
    try:
        for tab in ("design", "simulate", "cycle", "plan", "analysis"):
            page.click(f"#tab-{tab}")
        unlabeled = page.evaluate("""() => [...document.querySelectorAll('input, select')]
            .filter(i => i.type !== 'hidden' && !(i.labels && i.labels.length)
                         && !i.getAttribute('aria-label'))
            .map(i => i.id || i.name || i.outerHTML)""")
        assert unlabeled == []
    finally:
        page.close()


def _canvas_pixels(png: bytes) -> dict[str, int]:
    """Pixels of a canvas screenshot: all, not the white background, and the heat map's
    converged blue (#1f5fbf, hue 216°) and walked-but-not-converged yellow (#fcc419, 45°)."""
    from PIL import Image

    rgb = np.asarray(Image.open(io.BytesIO(png)).convert("RGB"), dtype=int)
    hsv = np.asarray(Image.open(io.BytesIO(png)).convert("HSV"), dtype=float)
    hue, sat = hsv[..., 0] * 360.0 / 255.0, hsv[..., 1] / 255.0
    return {"all": rgb.shape[0] * rgb.shape[1],
            "painted": int(np.count_nonzero((rgb < 250).any(axis=2))),
            "blue": int(np.count_nonzero((sat > 0.45) & (np.abs(hue - 216.0) < 10))),
            "yellow": int(np.count_nonzero((sat > 0.45) & (np.abs(hue - 45.0) < 10)))}


def _downloaded(page, selector: str) -> str:
    with page.expect_download() as info:
        page.click(selector)
    return info.value.path().read_text()


def test_analysis_basin_draws_a_heat_map_and_exports_it(browser, server):
    page, rec = open_page(browser, server)
    try:
        page.click("#tab-analysis")
        assert page.input_value("#analysis-kind") == "basin"
        # Over a cap: the server's sentence goes beside the field, and nothing runs.
        page.fill("#analysis-basin-dq1-num", "102")
        page.click("#analysis-run")
        error = page.wait_for_selector("#analysis-basin-dq1-num-error:not([hidden])")
        status, body = server.post("/api/analysis/basin",
                                   {"dq1": {"start": -0.6, "stop": 0.6, "num": 102}})
        assert status == 422 and error.text_content() == body["detail"][0]["msg"]
        assert page.get_attribute("#analysis-basin-dq1-num", "aria-invalid") == "true"
        # A tiny basin: 7 × 7 states, 8 steps each.
        for name, value in (("dq1-num", "7"), ("dq2-num", "7"), ("steps", "8")):
            page.fill(f"#analysis-basin-{name}", value)
        page.click("#analysis-run")
        page.wait_for_selector("#view-analysis[data-state=succeeded]", timeout=120_000)
        assert page.is_hidden("#analysis-basin-dq1-num-error")
        canvas = page.locator("#analysis-canvas")
        assert canvas.get_attribute("data-drawn") == "heatmap"
        assert canvas.get_attribute("data-cells") == "49"
        result = server.get(urlparse(page.get_attribute("#analysis-json", "href")).path)
        assert result["steps"] == 8 and len(result["dq1"]) == len(result["dq2"]) == 7
        converged = sum(map(sum, result["converged"]))
        assert 0 < converged < 49  # the fixed point converges, the corners do not
        legend = page.text_content("#analysis-legend")
        assert f"converged to the cycle: {converged} (" in legend
        assert result["message"] in page.text_content("#analysis-status")
        # The cells are on screen: most of the canvas is painted, blue where converged.
        outcome = canvas.screenshot()
        px = _canvas_pixels(outcome)
        assert px["painted"] > 0.5 * px["all"], px
        assert px["blue"] > 200 * converged and px["yellow"] + px["blue"] > 0, px
        shot(page, "ui_analysis_basin_1280.png")
        # The exports are the stored result: the JSON as is, the CSV a row per state.
        assert json.loads(_downloaded(page, "#analysis-json")) == result
        rows = list(csv.DictReader(io.StringIO(_downloaded(page, "#analysis-csv"))))
        assert len(rows) == 49
        assert [float(r["converged"]) for r in rows] == [
            float(c) for row in result["converged"] for c in row]
        # Another view of the same result: the distance to the fixed point, a colour bar.
        page.select_option("#analysis-view", "distance")
        legend = page.text_content("#analysis-legend")
        assert "fell or failed" in legend and "converged to the cycle" not in legend
        assert canvas.get_attribute("data-drawn") == "heatmap"
        assert canvas.screenshot() != outcome
        # Phone width: the heat map follows the column, nothing sticks out.
        page.set_viewport_size(PHONE)
        wait_for(lambda: canvas.bounding_box()["width"] < PHONE["width"], what="the redraw")
        assert page.evaluate("document.documentElement.scrollWidth") <= PHONE["width"]
        assert _canvas_pixels(canvas.screenshot())["painted"] > 0
        (ARTIFACTS / "ui_analysis_basin_390.png").write_bytes(page.screenshot(full_page=True))
    finally:
        page.close()
    # The browser logs the one 422 asked for above; nothing else.
    assert [e for e in rec.errors if "status of 422" not in e] == []
    assert rec.hosts() <= LOCAL_HOSTS, rec.hosts()


def test_analysis_shape_sweep_and_bifurcation_from_the_ui(browser, server):
    page, rec = open_page(browser, server)
    try:
        page.click("#tab-analysis")
        page.select_option("#analysis-kind", "shape")
        for axis in ("offset1", "offset2"):
            page.fill(f"#analysis-shape-{axis}-num", "5")
        page.click("#analysis-run")
        page.wait_for_selector("#view-analysis[data-state=succeeded]", timeout=120_000)
        canvas = page.locator("#analysis-canvas")
        assert canvas.get_attribute("data-cells") == "25"
        result = server.get(urlparse(page.get_attribute("#analysis-json", "href")).path)
        assert len(result["offset1"]) == 5 and result["model"] == scenario(page)["model"][
            "parameters"]
        px = _canvas_pixels(canvas.screenshot())
        assert px["painted"] > 0.5 * px["all"], px
        shot(page, "ui_analysis_shape_1280.png")
        # A two-slope diagram across the first period doubling: 1 point, then 2.
        page.select_option("#analysis-kind", "bifurcation")
        for name, value in (("slopes-start", "0.07"), ("slopes-stop", "0.079"),
                            ("slopes-num", "2"), ("transient", "40"), ("record", "4")):
            page.fill(f"#analysis-bifurcation-{name}", value)
        page.click("#analysis-run")
        page.wait_for_selector("#view-analysis[data-state=succeeded]", timeout=120_000)
        assert canvas.get_attribute("data-drawn") == "scatter"
        diagram = server.get(urlparse(page.get_attribute("#analysis-json", "href")).path)
        assert diagram["branches"] == [1, 2]
        assert canvas.get_attribute("data-points") == "3"
        shot(page, "ui_analysis_bifurcation_1280.png")
        # A basin at the caps (64 × 64 states, 24 steps) runs for a while: cancel it.
        page.select_option("#analysis-kind", "basin")
        for name, value in (("dq1-num", "64"), ("dq2-num", "64"), ("steps", "24")):
            page.fill(f"#analysis-basin-{name}", value)
        page.click("#analysis-run")
        page.wait_for_selector("#view-analysis .job-text:text('/ 4096 states')", timeout=60_000)
        page.click("#view-analysis .job button")
        # Cancelled before its first batch ends it keeps nothing; after, the rows walked
        # (a partial result, test_runs_and_results.py).
        page.wait_for_selector("#view-analysis[data-state=cancelled], "
                               "#view-analysis[data-state=partial]", timeout=60_000)
        partial = page.get_attribute("#view-analysis", "data-state") == "partial"
        assert ("Basin of attraction cancelled — partial: " if partial else
                "cancelled by request") in page.text_content("#analysis-status")
        job = server.get(f"/api/jobs/{page.get_attribute('#view-analysis .job', 'data-job-id')}")
        assert job["status"] == "cancelled" and job["kind"] == "basin"
        assert job["partial"] == partial and job["message"].startswith("cancelled by request")
    finally:
        page.close()
    assert rec.errors == []
