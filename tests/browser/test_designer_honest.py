"""The designer shows only what holds for the walker and gait on screen.

Stale numbers are greyed while the walker is invalid; an empty interval is no gait (not
"stable"); Z* is one of the portrait's curves, sent unrounded; a singular constraint is
explained; a named gait brings its own ground slope; the θ axis has readable ticks; and
a drag keeps one analysis in flight, never abandoning requests the server is working on.
"""

import pytest

from tests.ui_helpers import (
    open_page,
    phone_shot,
    scenario,
    settled,
    shot,
    wait_for,
)

#: Served without the live 3D view (tests/browser/conftest.py).
VIZ = False


def _answered(page, seq: str | None) -> None:
    wait_for(lambda: page.get_attribute("#view-design", "data-seq") != seq
             and not page.get_attribute("#view-design", "data-busy"), timeout=60,
             what="the designer's answer")


def test_an_invalid_walker_greys_the_numbers_it_no_longer_has(browser, server):
    page, _ = open_page(browser, server)
    try:
        page.fill("#model-leg_com_from_foot", "1.5")
        page.wait_for_selector("#view-design[data-stale=true]", state="attached")
        assert "last valid walker" in page.text_content("#view-design .status[role=status]")
        opacity = page.evaluate("getComputedStyle(document.querySelector('#design-readout'))"
                                ".opacity")
        assert float(opacity) < 1
        shot(page, "fix7_stale_numbers_greyed_1280.png")
        page.fill("#model-leg_com_from_foot", "0.5")
        wait_for(lambda: page.get_attribute("#view-design", "data-stale") is None
                 and settled(page), timeout=60, what="fresh numbers")
    finally:
        page.close()


def test_an_empty_interval_is_no_gait_and_z_star_is_on_the_portrait(browser, server):
    page, _ = open_page(browser, server)
    try:
        star = page.get_attribute("#fixed-point", "data-value")
        speeds = page.get_attribute("#plot-portrait", "data-entry-speeds")
        assert star in [repr(float(v)) for v in speeds.strip("[]").split(",")]  # unrounded
        assert "Z* Z0" in page.text_content("#plot-portrait")     # the legend names it
        seq = page.get_attribute("#view-design", "data-seq")
        page.fill("#design-umax", "1")
        _answered(page, seq)
        assert page.get_attribute("#interval-message", "data-value") == "false"
        status = page.locator("#fixed-point-status")
        assert status.get_attribute("data-value") == "no_gait"
        assert "stable" not in status.text_content() and "no gait" in status.text_content()
        shot(page, "fix7_empty_interval_no_gait_1280.png")
        phone_shot(page, "fix7_empty_interval_no_gait_390.png")
    finally:
        page.close()


def test_singular_constraints_named_gaits_and_the_theta_axis(browser, server):
    page, _ = open_page(browser, server)
    try:
        assert page.locator(".bezier-editor .tick-x").count() >= 4
        # The "slope" gait is analysed on the slope it was designed for.
        status, out = server.post("/api/constraints/evaluate", {
            "model": "goswami", "constraint": {"kind": "gait", "name": "slope"}, "num": 2})
        assert status == 200 and out["gait"]["slope"] > 0
        page.select_option("#gait-source", "slope")
        wait_for(lambda: page.input_value("#design-slope") != "0", timeout=60,
                 what="the gait's slope")
        assert float(page.input_value("#design-slope")) == out["gait"]["slope"]
        wait_for(lambda: settled(page), timeout=60, what="the analysis on the slope")
        wait_for(lambda: scenario(page)["design"]["slope"] == out["gait"]["slope"],
                 what="the URL to follow (it is written 100 ms after an edit)")
        # A linear constraint too steep to solve for θ̈: said for a user.
        page.select_option("#gait-kind", "linear")
        page.fill("#gait-slope", "-8")
        page.wait_for_selector("#view-design[data-state=error]", state="attached")
        text = page.text_content("#design-error")
        assert text.startswith("This constraint cannot be walked") and "(3.1)" not in text
        assert "α = B⊥ M Φ' changes sign" in text
        shot(page, "fix7_singular_explained_1280.png")
    finally:
        page.close()


#: In the page: the designer's answers can be held back (a slow, loaded server) and
#: released; every request to its endpoints is counted.
GATE = """(() => {
  const send = window.fetch.bind(window);
  window.__gate = { hold: false, held: [], sent: 0 };
  window.fetch = (url, init) => {
    const answer = send(url, init);
    if (!/zero-dynamics|constraints\\/evaluate/.test(String(url))) return answer;
    window.__gate.sent += 1;
    if (!window.__gate.hold) return answer;
    return new Promise((ok, fail) => window.__gate.held.push(() => answer.then(ok, fail)));
  };
  window.__release = () => {
    window.__gate.hold = false;
    window.__gate.held.splice(0).forEach((f) => f());
  };
})()"""


def test_a_drag_keeps_one_analysis_in_flight_plus_the_latest(browser, server):
    page = browser.new_page()
    page.add_init_script(GATE)
    page.goto(server.url + "/")
    page.wait_for_selector("body[data-ready=true]", timeout=60_000)
    wait_for(lambda: settled(page), timeout=60, what="the designer's first analysis")
    try:
        handle = page.locator('.bezier-editor .handle[data-index="3"]')
        handle.scroll_into_view_if_needed()
        box = handle.bounding_box()
        x, y = box["x"] + box["width"] / 2, box["y"] + box["height"] / 2
        page.evaluate("window.__gate.hold = true; window.__gate.sent = 0")
        page.mouse.move(x, y)
        page.mouse.down()
        for k in range(1, 21):
            page.mouse.move(x, y - 2 * k)
            page.evaluate("new Promise((r) => requestAnimationFrame(() => setTimeout(r, 50)))")
        page.mouse.up()
        # 20 edits while the server has not answered: one analysis asked for, not 20.
        page.wait_for_function("() => window.__gate.held.length >= 1")
        during = page.evaluate("window.__gate.sent")
        final = page.evaluate("window.gaitExplorer.store.s.gait.constraint.coefficients")
        page.evaluate("window.__release()")
        wait_for(lambda: settled(page) and page.evaluate(
            "!document.querySelector('#view-design').dataset.busy"), timeout=60,
            what="the last analysis")
        after = page.evaluate("window.__gate.sent")
        assert during <= 2, during              # the in-flight one: a curve and an analysis
        assert after - during <= 3, after        # then the latest edit only
        # What is shown is the analysis of the final curve.
        s = scenario(page)
        assert s["gait"]["constraint"]["coefficients"] == final
        body = {"model": s["model"]["parameters"], "constraint": s["gait"]["constraint"]}
        status, zd = server.post("/api/zero-dynamics", body)
        assert status == 200
        assert float(page.get_attribute("#interval-lo", "data-value")) == pytest.approx(
            zd["admissible"]["z_lo"], rel=1e-12)
        print(f"\n20-move drag: {during} requests while the first was unanswered, "
              f"{after} in all")
    finally:
        page.close()
