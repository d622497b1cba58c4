"""A walk and its 3D view in the Simulate tab: one request simulates and shows, the view
and the plots are seen together, the viewer logs no errors, and a cancelled long walk
keeps what it walked.

- The Simulate tab plots each sample's tracking error y = q2 − φ(q1) (the constraint
  controller) and the ground reaction on the stance foot, as the response gives them.
- "Simulate" is one request: ``POST /api/simulate?show=<session>`` answers with the walk
  and plays it in the page's own view; the page sends no ``POST /api/viz/show`` after it.
- At 1280×800 the 3D view stands beside the settings and plots and stays in sight while
  they scroll; at 390×844 everything stacks in one column with nothing sticking out, and
  the viewer's control sheet leaves the walker in view.
- viser's browser client logged "Tried to update non-existent component" when a new walk
  replaced the panel of the last (about 24 a session, up to hundreds on a slow viewer);
  over a session that simulates three times and switches tabs there must be none (the
  panel is now loaded with each walk, never replaced).
- A simulation job cancelled part-way keeps its walk (status ``stopped``) and the page
  shows it as "cancelled after k steps", with its plots, steps and partial downloads.
"""

import csv
import io
import re
import urllib.request

from tests.ui_helpers import (
    PHONE,
    SHEET_TOP,
    open_page,
    scenario,
    shot,
    wait_for,
    walker_in_view,
)
from tests.viz_helpers import hue_counts

NOT_FOUND = "non-existent component"


def _run(page, rec) -> str:
    """Run the simulation; returns the walk's state once the page shows it."""
    before = len(rec.posted("/api/simulate"))
    page.click("#sim-run")
    wait_for(lambda: len(rec.posted("/api/simulate")) > before, what="the request")
    page.wait_for_selector("#sim-run:not([disabled])", timeout=120_000)
    page.wait_for_selector("#view-simulate:not([data-state=running])")
    return page.get_attribute("#view-simulate", "data-state")


def _walker_in_view(page, box=None) -> bool:
    if box is None:
        return walker_in_view(page)
    return hue_counts(page.locator("#viz-frame").screenshot(), box)["stance"] > 150


def _in_viewport(box, height: int) -> float:
    """The fraction of ``box``'s height inside the viewport's rows [0, height)."""
    top, bottom = max(box["y"], 0.0), min(box["y"] + box["height"], float(height))
    return max(0.0, bottom - top) / box["height"]


def test_one_request_simulates_and_shows_the_walk(browser, server):
    page, rec = open_page(browser, server)
    try:
        page.click("#tab-simulate")
        page.wait_for_selector("#viz-panel[data-state=ready]")
        assert _run(page, rec) == "steps_done"
        # One request: the simulation names the page's view session, and nothing else is
        # posted to show the walk.
        session = page.get_attribute("#viz-panel", "data-session")
        sims = [u for u in rec.requests if "/api/simulate" in u]
        assert sims and all(u.endswith(f"/api/simulate?show={session}") for u in sims), sims
        assert rec.posted("/api/viz/show") == []
        result_id = page.evaluate("window.gaitExplorer.panels.simulate.result.result_id")
        assert page.get_attribute("#viz-panel", "data-shown") == result_id
        wait_for(lambda: _walker_in_view(page), timeout=60, what="the walker in the 3D view")
        # Every sample's tracking error (the constraint controller's) and ground reaction.
        n = page.evaluate("window.gaitExplorer.panels.simulate.result.trajectory.t.length")
        assert page.get_attribute("#plot-tracking", "data-points") == str(n)
        assert page.get_attribute("#plot-reaction", "data-points") == str(n)
        assert page.is_visible("#plot-tracking")
        page.locator("#plot-reaction").scroll_into_view_if_needed()
        shot(page, "fix17_tracking_error_and_ground_reaction_1280.png")
    finally:
        page.close()
    assert rec.errors == []


def test_the_view_beside_the_plots_and_stacked_on_a_phone(browser, server):
    page, rec = open_page(browser, server)
    try:
        page.click("#tab-simulate")
        page.wait_for_selector("#viz-panel[data-state=ready]")
        assert _run(page, rec) == "steps_done"
        wait_for(lambda: _walker_in_view(page), timeout=60, what="the walker in the 3D view")
        # The view beside the plots, both in sight once the plots are scrolled to.
        view, plots = page.locator("#viz-frame"), page.locator("#plot-energy")
        plots.scroll_into_view_if_needed()
        page.wait_for_timeout(300)
        vb, pb = view.bounding_box(), plots.bounding_box()
        assert _in_viewport(pb, 800) == 1.0
        assert _in_viewport(vb, 800) > 0.9, vb
        assert vb["x"] >= pb["x"] + pb["width"] - 1, (vb, pb)  # beside, not above
        shot(page, "fix17_view_beside_plots_1280.png")
        # Phone: one column, nothing sideways, the view full width above the settings, the
        # viewer's control sheet below the walker.
        page.set_viewport_size(PHONE)
        page.wait_for_function(f"document.documentElement.scrollWidth <= {PHONE['width']}")
        page.evaluate("window.scrollTo(0, 0)")
        vb = page.locator("#viz-frame").bounding_box()
        run = page.locator("#sim-run").bounding_box()
        assert vb["width"] > 0.85 * PHONE["width"] and run["y"] > vb["y"] + vb["height"]
        assert _run(page, rec) == "steps_done"
        viewer = page.frame_locator("#viz-frame")
        top = wait_for(lambda: viewer.locator("body").evaluate(SHEET_TOP), timeout=60,
                       what="the viewer's control sheet")
        above = (0, 0, int(vb["width"]), int(top))
        wait_for(lambda: _walker_in_view(page, above), timeout=60,
                 what="the walker above the viewer's control sheet")
        page.locator("#viz-panel").screenshot(path=str(_artifact("fix17_view_390.png")))
        page.screenshot(path=str(_artifact("fix17_simulate_390.png")), full_page=True)
    finally:
        page.close()
    assert rec.errors == []


def test_no_viewer_errors_over_walks_and_tab_switches(browser, server):
    page, rec = open_page(browser, server)
    try:
        page.click("#tab-simulate")
        page.wait_for_selector("#viz-panel[data-state=ready]")
        # Three walks (each replaces the last in the viewer) with tab switches between.
        for tab in ("simulate", "design", "simulate", "design", "simulate"):
            page.click(f"#tab-{tab}")
            page.wait_for_timeout(500)
            if tab == "simulate":
                assert _run(page, rec) == "steps_done"
                page.wait_for_timeout(3000)  # the viewer plays the walk (readouts, plots)
        wait_for(lambda: _walker_in_view(page), timeout=60, what="the last walk in the view")
        page.wait_for_timeout(2000)  # console messages still on their way arrive
        shot(page, "fix17_viewer_after_three_walks_1280.png")
    finally:
        page.close()
    assert [e for e in rec.errors if NOT_FOUND in e] == []
    assert rec.errors == []


def _artifact(name: str):
    from tests.ui_helpers import ARTIFACTS

    ARTIFACTS.mkdir(exist_ok=True)
    return ARTIFACTS / name


def test_a_cancelled_simulation_keeps_what_it_walked(browser, server):
    page, rec = open_page(browser, server)
    try:
        page.click("#tab-simulate")
        # A job on flat ground (the designed gait walks it for ever): seconds of walking.
        page.select_option("#sim-terrain-kind", "flat")
        page.fill("#sim-steps", "10000")
        wait_for(lambda: scenario(page)["simulate"]["steps"] == 10000
                 and scenario(page)["simulate"]["terrain"]["generator"] == "flat",
                 what="the URL")
        page.click("#sim-run")
        page.wait_for_selector("#view-simulate .job[data-status=running]", timeout=120_000)
        page.wait_for_function("""() => /: [1-9]\\d* \\/ 10000 steps/.test(
            document.querySelector('#view-simulate .job-text').textContent)""",
                               timeout=120_000)
        page.click("#view-simulate .job button")
        page.wait_for_selector("#view-simulate[data-state=cancelled]", timeout=120_000)
        text = page.text_content("#sim-status")
        m = re.search(r"Cancelled after (\d+) steps?", text)
        assert m, text
        k = int(m.group(1))
        assert 1 <= k < 10000
        assert page.get_attribute("#view-simulate", "data-partial") == "true"
        assert page.text_content("#step-table caption").startswith(f"{k} foot strikes")
        assert page.get_attribute("#plot-iterates", "data-points") == str(k)
        links = page.locator("#sim-downloads a")
        assert links.count() == 2 and all("partial" in t for t in links.all_text_contents())
        # The kept walk is the stored result: stopped where the cancel came, k steps.
        result = page.evaluate("window.gaitExplorer.panels.simulate.result")
        assert result["status"] == "stopped" and len(result["steps"]) == k
        href = links.first.get_attribute("href")
        with urllib.request.urlopen(server.url + href.removeprefix(server.url),
                                    timeout=60) as r:
            rows = list(csv.reader(io.StringIO(r.read().decode())))
        assert len(rows) - 1 == len(result["trajectory"]["t"]) > k
        page.wait_for_selector(f"#viz-panel[data-shown='{result['result_id']}']")
        shot(page, "fix17_cancelled_simulation_1280.png")
    finally:
        page.close()
    assert rec.errors == []
