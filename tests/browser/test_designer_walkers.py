"""The designer for a general walker: RABBIT (the Walkers tab's pick) gets one curve editor
per motor, labelled by joint, and dragging a control point moves the interval and δ the
page shows to the API's answer for the dragged constraint; the compass designer is back
with one pick. The outputs are the scenario's: undo and redo step through their edits, and
a link opens them in a fresh page, which asks the API the same question to the bit."""

import pytest

from tests.ui_helpers import ARTIFACTS, open_page, scenario, shot, wait_for

#: Served without the live 3D view (tests/browser/conftest.py).
VIZ = False
RABBIT_MOTORS = ["left_knee", "left_hip", "right_hip", "right_knee"]


def _answered(page, seq: str | None) -> str:
    wait_for(lambda: page.get_attribute("#view-design", "data-seq") not in (seq, None)
             and not page.get_attribute("#view-design", "data-busy")
             and page.get_attribute("#view-design", "data-state") == "ok", timeout=120,
             what="the designer's answer")
    return page.get_attribute("#view-design", "data-seq")


def _readout(page) -> dict[str, str]:
    return {k: page.get_attribute(f"#{k}", "data-value")
            for k in ("interval-lo", "interval-hi", "impact-delta", "fixed-point")}


def _drag(page, motor: str, index: int, dy: float) -> None:
    """Drag output ``motor``'s handle ``index`` by ``dy`` pixels (up: negative), in steps."""
    handle = page.locator(f'#output-editors figure[data-output="{motor}"] '
                          f'.handle[data-index="{index}"]')
    handle.scroll_into_view_if_needed()
    box = handle.bounding_box()
    x, y = box["x"] + box["width"] / 2, box["y"] + box["height"] / 2
    page.mouse.move(x, y)
    page.mouse.down()
    for k in range(1, 11):
        page.mouse.move(x, y + dy * k / 10)
    page.mouse.up()


def _shows(page, outputs: dict) -> None:
    """Wait until the designer holds ``outputs`` (the scenario's and the editors') and has
    answered for them."""
    held = """() => { const g = window.gaitExplorer;
                      return [g.store.s.outputs, g.panels.designer.outputs.constraint]; }"""
    wait_for(lambda: page.evaluate(held) == [outputs, outputs]
             and not page.get_attribute("#view-design", "data-busy")
             and page.get_attribute("#view-design", "data-state") == "ok",
             timeout=120, what="the designer's answer for the outputs")


def _design_rabbit(page, still_clock: bool = False) -> None:
    """Pick RABBIT in the Walkers tab and design for it (the first design answered);
    ``still_clock``: the page's ``performance.now`` stands still from then on, so every
    change looks instant to the undo history."""
    page.click("#tab-walkers")
    page.select_option("#walker-pick", "rabbit")
    page.wait_for_selector("#walker-panel[data-walker=rabbit]", state="attached")
    page.click("#tab-design")
    if still_clock:
        page.evaluate("() => { const t = performance.now(); performance.now = () => t; }")
    seq = page.get_attribute("#view-design", "data-seq")
    page.select_option("#design-family", "walker")
    _answered(page, seq)


def test_rabbits_outputs_survive_a_link_and_undo_steps_through_them(browser, server):
    page, rec = open_page(browser, server)
    try:
        _design_rabbit(page)
        initial = page.evaluate("window.gaitExplorer.store.s.outputs")
        assert initial["kind"] == "outputs" and len(initial["coefficients"]) == 4
        first = _readout(page)
        assert page.is_enabled("#gait-undo")  # from the compass designer, one step
        assert page.is_visible("#outputs-designer #design-history")

        _drag(page, "left_knee", 2, -30)
        wait_for(lambda: page.evaluate("window.gaitExplorer.store.s.outputs") != initial,
                 timeout=60, what="the drag in the scenario")
        dragged = page.evaluate("window.gaitExplorer.store.s.outputs")
        _shows(page, dragged)
        assert dragged["coefficients"][0][2] > initial["coefficients"][0][2]
        assert dragged["coefficients"][1:] == initial["coefficients"][1:]
        edited = _readout(page)
        assert edited != first

        # One drag is one step back and one step forward, with the API's numbers of each.
        page.click("#gait-undo")
        _shows(page, initial)
        assert _readout(page) == first
        page.click("#gait-redo")
        _shows(page, dragged)
        assert _readout(page) == edited
        assert page.is_disabled("#gait-redo")

        # The link: the outputs and limits as they were, the same request to the bit.
        wait_for(lambda: scenario(page)["outputs"] == dragged, timeout=30,
                 what="the link holding the outputs")
        link = page.url
        print(f"link length with RABBIT's 4 outputs of degree 5: {len(link)} characters")
        assert len(link) < 8000  # tests/server/test_scenario_exchange.py says why
        wait_for(lambda: rec.posted("/api/zero-dynamics")[-1]["portrait_z0"], timeout=60,
                 what="the refined portrait")
        asked = rec.posted("/api/zero-dynamics")[-1]
        assert asked["constraint"] == dragged and asked["model"] == "rabbit"
        other, other_rec = open_page(browser, server, url=link, settle=False)
        try:
            other.wait_for_selector("#view-design[data-family=walker]", state="attached",
                                    timeout=60_000)
            _shows(other, dragged)
            wait_for(lambda: other_rec.posted("/api/zero-dynamics")[-1] == asked, timeout=120,
                     what="the fresh page's request, the same as the first page's")
            _shows(other, dragged)
            assert _readout(other) == edited
            assert other.locator("#output-editors figure.output-editor").count() == 4
            shot(other, "designer_rabbit_outputs_from_a_link_1280.png")
        finally:
            other.close()
    finally:
        page.close()
    assert rec.errors == [], rec.errors


def test_a_drag_at_once_after_the_first_design_is_a_step_of_its_own(browser, server):
    """A burst of edits within 400 ms is one undo step, but a design the server loaded is a
    step of its own: a drag made at once after it (here: the page's clock stands still, so
    every change looks instant) is undone back to that design, not past it to the compass
    gait."""
    page, rec = open_page(browser, server)
    try:
        _design_rabbit(page, still_clock=True)
        initial = page.evaluate("window.gaitExplorer.store.s.outputs")
        _drag(page, "left_knee", 2, -30)
        wait_for(lambda: page.evaluate("window.gaitExplorer.store.s.outputs") != initial,
                 timeout=60, what="the drag in the scenario")
        dragged = page.evaluate("window.gaitExplorer.store.s.outputs")
        _shows(page, dragged)
        page.click("#gait-undo")
        _shows(page, initial)
        assert page.get_attribute("#view-design", "data-family") == "walker"
        page.click("#gait-undo")  # and one more step back: the compass designer
        wait_for(lambda: page.get_attribute("#view-design", "data-family") == "compass",
                 timeout=60, what="the compass designer")
        assert page.evaluate("window.gaitExplorer.store.s.outputs") is None
        assert page.is_disabled("#gait-undo")
    finally:
        page.close()
    assert rec.errors == [], rec.errors


def test_rabbit_gets_one_editor_per_motor_and_a_drag_moves_the_apis_numbers(browser, server):
    page, _ = open_page(browser, server)
    try:
        page.click("#tab-walkers")
        page.select_option("#walker-pick", "three_link")
        page.select_option("#walker-pick", "rabbit")
        page.wait_for_selector("#walker-panel[data-walker=rabbit]", state="attached")
        page.click("#tab-design")
        seq = page.get_attribute("#view-design", "data-seq")
        page.select_option("#design-family", "walker")
        seq = _answered(page, seq)
        editors = page.locator("#output-editors figure.output-editor")
        assert editors.count() == 4
        assert [editors.nth(i).get_attribute("data-output") for i in range(4)] == RABBIT_MOTORS
        assert "left_knee [rad]" in page.text_content("#output-editors")
        assert page.locator("#outputs-designer .bezier-editor .handle").count() == 4 * 6
        assert page.is_hidden("#gait-coefficients")  # the compass editor is put away
        before = _readout(page)
        assert before["impact-delta"]
        start = page.evaluate("window.gaitExplorer.panels.designer.outputs.constraint")

        handle = page.locator('#output-editors figure[data-output="left_hip"] '
                              '.handle[data-index="3"]')
        handle.scroll_into_view_if_needed()
        box = handle.bounding_box()
        x, y = box["x"] + box["width"] / 2, box["y"] + box["height"] / 2
        page.mouse.move(x, y)
        page.mouse.down()
        for k in range(1, 11):
            page.mouse.move(x, y - 3 * k)
        page.mouse.up()
        wait_for(lambda: _readout(page) != before and not page.get_attribute(
            "#view-design", "data-busy"), timeout=120, what="the dragged curve's numbers")
        _answered(page, seq)
        constraint = page.evaluate("window.gaitExplorer.panels.designer.outputs.constraint")
        # The drag moved left_hip's ϑ3 up, and only it.
        assert constraint["coefficients"][1][3] > start["coefficients"][1][3]
        assert [r for i, r in enumerate(constraint["coefficients"]) if i != 1] == [
            r for i, r in enumerate(start["coefficients"]) if i != 1]
        status, zd = server.post("/api/zero-dynamics", {"model": "rabbit",
                                                        "constraint": constraint})
        assert status == 200
        after = _readout(page)
        assert after != before
        # What is shown is the API's answer for the constraint on screen.
        assert float(after["impact-delta"]) == pytest.approx(zd["impact"]["delta"], rel=1e-12)
        if zd["admissible"]["z_lo"] is not None:
            assert float(after["interval-lo"]) == pytest.approx(zd["admissible"]["z_lo"],
                                                                rel=1e-12)
        # The portrait is shaded by the API's pointwise band at every θ it answered.
        shown = page.evaluate("window.gaitExplorer.panels.designer.result")
        assert page.get_attribute("#plot-portrait", "data-band") == str(len(shown["theta"]))
        assert any(v is not None for v in shown["feasible_band"]["z_hi"])
        shade = page.evaluate("window.gaitExplorer.panels.designer.portraitShade")
        assert shade[0]["hi"] == [v or 0 for v in shown["feasible_band"]["z_lo"]]
        ARTIFACTS.mkdir(exist_ok=True)
        page.screenshot(path=str(ARTIFACTS / "designer_rabbit_four_outputs_1280.png"),
                        full_page=True)

        page.select_option("#design-family", "compass")
        page.wait_for_selector("#gait-coefficients", state="visible")
        assert page.is_hidden("#outputs-designer")
    finally:
        page.close()
