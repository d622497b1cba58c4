"""What a walking researcher expects besides: plots of the step-to-step iterates and the
hip torque, "simulate from this cycle", undo/redo in the designer, labels in error
messages instead of raw API paths, and a clean label for the centre-of-mass field.
"""


from tests.ui_helpers import (
    open_page,
    scenario,
    settled,
    shot,
    wait_for,
)

#: Served without the live 3D view (tests/browser/conftest.py).
VIZ = False


def test_labels_and_error_messages_speak_of_fields_not_paths(browser, server):
    page, _ = open_page(browser, server)
    try:
        label = page.text_content("label[for=model-leg_com_from_foot]")
        assert label == "foot to leg centre of mass, < leg_length [m]"
        page.click("#tab-simulate")
        page.fill("#model-hip_mass", "-1")
        page.wait_for_selector("#model-hip_mass-error:not([hidden])")
        page.click("#sim-run")
        page.wait_for_selector("#view-simulate[data-state=error]", state="attached")
        status = page.text_content("#sim-status")
        assert "point mass at the hip (walker)" in status and "body." not in status, status
    finally:
        page.close()


def test_iterates_torque_and_simulate_from_this_cycle(browser, server):
    page, rec = open_page(browser, server)
    try:
        page.click("#tab-simulate")
        page.click("#sim-run")
        page.wait_for_selector("#view-simulate[data-state=steps_done]", timeout=120_000)
        steps = scenario(page)["simulate"]["steps"]
        assert page.get_attribute("#plot-iterates", "data-points") == str(steps)
        assert page.locator("#plot-torque canvas").count() == 1
        shot(page.locator("#plot-iterates"), "also_iterates_1280.png")
        # The walk's orbit on the designer's phase portrait: its last two steps' samples.
        page.click("#tab-design")
        href = page.get_attribute("#sim-downloads a[href$='.json']", "href")
        walk = server.get("/api/results/" + href.rsplit("/", 1)[1])
        last = walk["trajectory"]["step"][-1]
        samples = sum(1 for k in walk["trajectory"]["step"] if k >= last - 1)
        assert page.get_attribute("#plot-portrait", "data-orbit-points") == str(samples)
        assert "last simulated walk" in page.text_content("#portrait-orbit")
        shot(page.locator("#plot-portrait"), "also_orbit_on_portrait_1280.png")
        page.click("#tab-cycle")
        page.click("#cycle-run")
        page.wait_for_selector("#view-cycle[data-state=converged]", timeout=120_000)
        fixed = [float(v) for v in page.get_attribute("#cycle-drake", "data-value")
                 .strip("[]").split(",")]
        before = len(rec.posted("/api/simulate"))
        page.click("#cycle-simulate")
        page.wait_for_selector("#tab-simulate[aria-selected=true]")
        wait_for(lambda: len(rec.posted("/api/simulate")) > before, what="the walk")
        body = rec.posted("/api/simulate")[-1]
        assert body["state"] == {"convention": "drake", "x": fixed}
        assert body["terrain"]["generator"] == "slope" and body["terrain"]["angle"] == 0.0525
        page.wait_for_selector("#view-simulate[data-state=steps_done]", timeout=120_000)
        # From the fixed point every step starts alike: θ̇⁺ₖ stays the cycle's (1e-6 rad/s:
        # the fixed point is printed to 8 digits and the walk integrated with tolerances).
        href = page.get_attribute("#sim-downloads a[href$='.json']", "href")
        walked = server.get("/api/results/" + href.rsplit("/", 1)[1])
        rates = [st["dq_post"][0] for st in walked["steps"]]
        assert max(rates) - min(rates) < 1e-6, rates
    finally:
        page.close()


def test_undo_and_redo_in_the_designer(browser, server):
    page, _ = open_page(browser, server)
    try:
        original = scenario(page)["gait"]["constraint"]["coefficients"]
        assert page.is_disabled("#gait-undo")
        page.focus('.bezier-editor .handle[data-index="2"]')
        for _ in range(3):
            page.keyboard.press("ArrowUp")
        wait_for(lambda: page.evaluate("window.gaitExplorer.store.s.gait.constraint"
                                       ".coefficients")[2] != original[2], what="the edit")
        moved = page.evaluate("window.gaitExplorer.store.s.gait.constraint.coefficients")
        page.click("#gait-undo")
        assert page.evaluate("window.gaitExplorer.store.s.gait.constraint.coefficients") == (
            original)
        wait_for(lambda: settled(page), what="the analysis of the undone curve")
        page.click("#gait-redo")
        assert page.evaluate("window.gaitExplorer.store.s.gait.constraint.coefficients") == moved
        page.focus('.bezier-editor .handle[data-index="2"]')
        page.keyboard.press("Control+z")
        assert page.evaluate("window.gaitExplorer.store.s.gait.constraint.coefficients") == (
            original)
        wait_for(lambda: settled(page), what="the analysis")
    finally:
        page.close()


def test_a_basin_cell_walks_in_simulate(browser, server):
    page, rec = open_page(browser, server)
    try:
        page.click("#tab-analysis")
        for name, value in (("dq1-num", "5"), ("dq2-num", "5"), ("steps", "6")):
            page.fill(f"#analysis-basin-{name}", value)
        page.click("#analysis-run")
        page.wait_for_selector("#view-analysis[data-state=succeeded]", timeout=120_000)
        basin = server.get("/api/results/" + page.get_attribute(
            "#analysis-json", "href").rsplit("/", 1)[1])
        canvas = page.locator("#analysis-canvas")
        canvas.scroll_into_view_if_needed()
        box = canvas.bounding_box()
        # The middle of the heat map: the middle cell, offsets (0, 0), the fixed point.
        page.mouse.move(box["x"] + box["width"] / 2 - 3, box["y"] + box["height"] / 2)
        page.mouse.move(box["x"] + box["width"] / 2, box["y"] + box["height"] / 2)
        assert "click to walk it in Simulate" in page.text_content("#analysis-readout")
        before = len(rec.posted("/api/simulate"))
        page.mouse.click(box["x"] + box["width"] / 2, box["y"] + box["height"] / 2)
        page.wait_for_selector("#tab-simulate[aria-selected=true]")
        wait_for(lambda: len(rec.posted("/api/simulate")) > before, what="the walk")
        probe = rec.posted("/api/dynamics")[-1]["state"]
        i, j = (basin["dq1"].index(probe["dq"][0]), basin["dq2"].index(probe["dq"][1]))
        assert probe["q"] == basin["cycle"]["q"] and basin["converged"][i][j]
        status, dyn = server.post("/api/dynamics", {"model": basin["model"], "state": probe})
        assert status == 200
        body = rec.posted("/api/simulate")[-1]
        assert body["state"] == {"convention": "drake", "x": dyn["drake_state"]}
        assert body["terrain"]["angle"] == basin["slope"] and body["steps"] == basin["steps"]
        page.wait_for_selector("#view-simulate[data-state=steps_done]", timeout=120_000)
    finally:
        page.close()
