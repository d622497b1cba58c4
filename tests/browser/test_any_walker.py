"""Any walker in the explorer, RABBIT end to end: pick it in the Walkers tab, find a gait,
"Simulate this gait", watch it walk in the 3D view, read its plots, export the scenario and
get the same walk from the API, restore the walker from a link; a bad start is refused
beside the field it names.

- The Simulate tab walks the Walkers tab's pick: RABBIT's five coordinates and four motors
  are fields labelled by their joints, with units; its controllers are passive, joint PD and
  HZD (no VHC, the compass gait's).
- "Simulate this gait" holds the optimum's constraint with the HZD controller, started on
  the gait, and walks it: the walk plays in the page's 3D view (its pixels change between
  frames) and the plots carry five joint angles, four torques, four tracking errors, the
  ground reaction and friction ratio, the gait's phase rate step to step and the orbit.
- The exported file is the request: posted to POST /api/simulate it answers the same walk
  (the same steps and samples: one deterministic simulation of one request).
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from tests.browser.rabbit_flow import find_a_fast_gait, scene_pixels
from tests.ui_helpers import open_page, scenario, scenario_url, scene_box, shot, wait_for
from tests.viz_helpers import hue_counts

RABBIT_JOINTS = 5
RABBIT_MOTORS = 4


def test_rabbit_from_a_found_gait_to_its_walk_plots_and_export(browser, server, tmp_path):
    page, rec = open_page(browser, server)
    try:
        # The Simulate tab follows the pick: RABBIT's coordinates, its motors, its controllers.
        page.click("#tab-simulate")
        page.select_option("#sim-terrain-kind", "flat")
        gait = find_a_fast_gait(page)
        body = rec.posted("/api/gaits/optimize")[-1]
        assert body["model"] == "rabbit" and body["num"] == 21 and body["degree"] == 4
        assert len(gait["constraint"]["H0"]) == RABBIT_MOTORS
        assert page.is_visible("#opt-simulate")
        shot(page, "any_walker_gait_found_1280.png")

        before = len(rec.posted("/api/simulate"))
        page.click("#opt-simulate")
        page.wait_for_selector("#view-simulate[data-state=steps_done]", timeout=300_000)
        sent = rec.posted("/api/simulate")[before:]
        assert len(sent) == 1
        request = sent[0]
        # The optimum's constraint as it came, held by the HZD controller, started on it.
        assert request["model"] == "rabbit"
        assert request["controller"]["kind"] == "hzd"
        assert request["controller"]["constraint"] == gait["constraint"]
        assert request["start"] == {"on_constraint": True}
        assert page.get_attribute("#view-simulate", "data-walker") == "rabbit"
        assert "rabbit" in page.text_content("#sim-walker")
        options = page.eval_on_selector_all("#sim-g-controller option",
                                            "os => os.map(o => o.value)")
        assert options == ["passive", "joint_pd", "hzd"]
        assert not page.is_visible("#sim-controller")  # the compass's (VHC) controls
        labels = [page.text_content(f"label[for=sim-q-{i}]") for i in range(RABBIT_JOINTS)]
        assert all("[rad]" in t for t in labels), labels

        # It walks in the page's 3D view: the walk shown is this one and the scene moves.
        result = page.evaluate("window.gaitExplorer.panels.simulate.result")
        page.wait_for_selector(f"#viz-panel[data-shown='{result['result_id']}']")
        page.locator("#viz-frame").scroll_into_view_if_needed()
        wait_for(lambda: hue_counts(page.locator("#viz-frame").screenshot(),
                                    scene_box(page))["stance"] > 150,
                 timeout=120, what="the walker in the 3D view")
        first = scene_pixels(page)
        wait_for(lambda: np.any(scene_pixels(page) != first), timeout=60,
                 what="the 3D view's next frame")
        shot(page, "any_walker_rabbit_walks_1280.png")

        # Plots: every joint, every motor and every output, labelled by name.
        names = result["walker"]
        assert len(names["joints"]) == RABBIT_JOINTS and len(names["motors"]) == RABBIT_MOTORS
        assert page.get_attribute("#plot-angles", "data-series") == str(RABBIT_JOINTS)
        assert page.get_attribute("#plot-torque", "data-series") == str(RABBIT_MOTORS)
        assert page.get_attribute("#plot-tracking", "data-series") == str(RABBIT_MOTORS)
        for motor in names["motors"]:
            assert motor in page.get_attribute("#plot-torque", "data-labels")
        for joint in names["joints"]:
            assert joint in page.get_attribute("#plot-angles", "data-labels")
        n = len(result["trajectory"]["t"])
        assert page.get_attribute("#plot-reaction", "data-points") == str(n)
        assert page.get_attribute("#plot-tracking", "data-points") == str(n)
        assert int(page.get_attribute("#plot-friction", "data-points")) > 0
        # Step to step: the gait's phase rate at each step's start, one point a step.
        assert page.get_attribute("#plot-iterates", "data-kind") == "phase"
        assert page.get_attribute("#plot-iterates", "data-points") == str(len(result["steps"]))
        assert int(page.get_attribute("#plot-phase canvas", "data-points")) == n
        page.locator("#plot-angles").scroll_into_view_if_needed()
        shot(page, "any_walker_rabbit_plots_1280.png")

        # The exported scenario is the request: posted, the same walk.
        with page.expect_download() as dl:
            page.click("#scenario-export")
        exported = json.loads(Path(dl.value.path()).read_text(encoding="utf-8"))
        assert exported["kind"] == "simulate"
        posted = {k: v for k, v in exported.items() if k != "kind"}
        assert posted == request
        status, again = server.post("/api/simulate", posted)
        assert status == 200, again
        for key in ("status", "steps", "trajectory", "walker", "final"):
            assert again[key] == result[key], key

        # A link restores the walker and its gait.
        link = scenario_url(server, scenario(page))
        other, _ = open_page(browser, server, url=link, settle=False)
        try:
            other.wait_for_selector("#view-simulate[data-walker=rabbit]", timeout=60_000)
            assert other.get_attribute("#sim-gait", "data-gait") == "yes"
            assert other.evaluate("JSON.stringify(window.gaitExplorer.panels.simulate.request())") \
                == json.dumps(request, separators=(",", ":"))
        finally:
            other.close()
    finally:
        page.close()
    assert rec.errors == [], rec.errors


def test_a_bad_start_is_named_beside_its_field_and_a_compass_preset_is_the_compass(
        browser, server):
    page, rec = open_page(browser, server)
    try:
        page.click("#tab-walkers")
        page.select_option("#walker-pick", "three_link")
        page.wait_for_selector("#view-simulate[data-walker=three_link]", state="attached")
        page.click("#tab-simulate")
        page.select_option("#sim-g-controller", "joint_pd")
        page.fill("#sim-q-1", "1e9")  # beyond any angle the API takes
        page.click("#sim-run")
        page.wait_for_selector("#sim-q-1-error:not([hidden])", timeout=60_000)
        assert page.get_attribute("#view-simulate", "data-state") == "error"
        assert page.text_content("#sim-q-1-error")
        assert page.is_visible("#sim-run")  # the page goes on
        shot(page, "any_walker_bad_start_1280.png")

        # Back to a compass preset: the side panel's walker and today's controls.
        page.click("#tab-walkers")
        page.select_option("#walker-pick", "heavy_hip")
        page.wait_for_selector("#view-simulate[data-walker-kind=compass]", state="attached")
        # The URL holds the scenario 100 ms after its last change.
        wait_for(lambda: scenario(page)["walker"] is None, timeout=30,
                 what="the link naming no walker but the side panel's")
        assert page.input_value("#model-preset") == "heavy_hip"
        page.click("#tab-simulate")
        assert page.is_visible("#sim-controller") and not page.is_visible("#sim-general")
    finally:
        page.close()
    assert [e for e in rec.errors if "status of 422" not in e] == [], rec.errors


@pytest.fixture(scope="module")
def rabbit_gait(server) -> dict:
    """A RABBIT gait from the API itself (the same fast search as above), for a walk that
    needs one but is not about finding it."""
    status, job = server.post("/api/gaits/optimize", {"model": "rabbit", "num": 21, "degree": 4})
    assert status == 202, job
    info = wait_for(lambda: (lambda j: j if j["status"] in ("succeeded", "failed", "cancelled")
                             else None)(server.get(f"/api/jobs/{job['id']}")),
                    timeout=600, what="the gait search")
    assert info["status"] == "succeeded", info
    result = server.get(f"/api/results/{info['result_id']}.json")
    assert result["status"] == "optimal", result["reason"]
    return result


def test_a_cancelled_rabbit_walk_keeps_what_it_walked(browser, server, rabbit_gait):
    s = {"format": "gait-explorer/scenario", "version": 1, "tab": "simulate", "walker": "rabbit",
         "simulate": {"terrain": {"generator": "flat", "ground_height": 0.0}, "steps": 10000,
                      "controller": {"kind": "vhc", "kp": 2500, "kd": 100, "u_max": None},
                      "start": {"z0": None, "drake": [-0.2, 0.3, 1.1, 0.4]}, "job": False,
                      "general": {"controller": "hzd", "gait": rabbit_gait["constraint"],
                                  "gaitSource": "the API's", "start": "gait", "z0": None,
                                  "hzd": {"kp": 400, "kd": 40, "u_max": None},
                                  "pd": {"target": None, "kp": 50, "kd": 5, "u_max": None},
                                  "q": None, "dq": None}}}
    page, rec = open_page(browser, server, url=scenario_url(server, s), settle=False)
    try:
        page.wait_for_selector("#view-simulate[data-walker=rabbit]", timeout=60_000)
        page.click("#sim-run")
        page.wait_for_selector("#view-simulate .job[data-status=running]", timeout=120_000)
        page.wait_for_function("""() => /: [1-9]\\d* \\/ 10000 steps/.test(
            document.querySelector('#view-simulate .job-text').textContent)""",
                               timeout=300_000)
        page.click("#view-simulate .job button")
        page.wait_for_selector("#view-simulate[data-state=cancelled]", timeout=300_000)
        body = rec.posted("/api/jobs/simulate")[-1]
        assert body["model"] == "rabbit" and body["controller"]["kind"] == "hzd"
        result = page.evaluate("window.gaitExplorer.panels.simulate.result")
        k = len(result["steps"])
        assert result["status"] == "stopped" and 1 <= k < 10000
        assert f"Cancelled after {k} step" in page.text_content("#sim-status")
        assert page.get_attribute("#plot-angles", "data-series") == str(RABBIT_JOINTS)
        assert page.get_attribute("#plot-torque", "data-series") == str(RABBIT_MOTORS)
        assert page.get_attribute("#plot-iterates", "data-points") == str(k)
        page.wait_for_selector(f"#viz-panel[data-shown='{result['result_id']}']", timeout=120_000)
        shot(page, "any_walker_rabbit_cancelled_1280.png")
    finally:
        page.close()
    assert rec.errors == [], rec.errors


def test_the_compass_gaits_searches_say_what_another_walker_uses(browser, server):
    """The limit-cycle search and the basin, bifurcation and shape analyses are the compass
    gait's (the API answers another walker with a 422): with RABBIT the page's walker their
    runs are disabled, saying why and what to use; a compass preset enables them again."""
    page, rec = open_page(browser, server)
    try:
        page.click("#tab-walkers")
        page.select_option("#walker-pick", "rabbit")
        page.wait_for_selector("#walker-panel[data-walker=rabbit]", state="attached")
        for tab, notice, run in (("cycle", "#cycle-compass-only", "#cycle-run"),
                                 ("analysis", "#analysis-compass-only", "#analysis-run")):
            page.click(f"#tab-{tab}")
            page.wait_for_selector(f"{notice}:not([hidden])")
            text = page.text_content(notice)
            assert "rabbit" in text and "compass gait" in text, text
            assert "Find a gait" in text and "Design" in text and "Simulate" in text, text
            assert page.is_disabled(run)
            assert page.get_attribute(run, "title") in text
            shot(page, f"any_walker_{tab}_is_the_compass_gaits_1280.png")
        page.click("#tab-walkers")
        page.select_option("#walker-pick", "goswami")
        page.wait_for_selector("#walker-panel[data-walker=goswami]", state="attached")
        for notice, run in (("#cycle-compass-only", "#cycle-run"),
                            ("#analysis-compass-only", "#analysis-run")):
            page.wait_for_selector(notice, state="hidden")
            assert page.is_enabled(run)
        assert not [u for u in rec.requests if "/api/jobs/limit-cycle" in u
                    or "/api/analysis/" in u]  # nothing was sent to be refused
    finally:
        page.close()
    assert rec.errors == [], rec.errors
