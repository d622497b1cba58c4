"""The Simulate tab plots the friction ratio |F_t| / F_n of the stance foot beside the
ground reaction (the force resolved in the terrain's frame by the core); a shape-sweep cell,
clicked, loads its constraint into Design."""

import math

from tests.ui_helpers import open_page, settled, shot, wait_for

#: Served without the live 3D view (tests/browser/conftest.py).
VIZ = False


def test_the_friction_ratio_is_plotted_beside_the_ground_reaction(browser, server):
    page, rec = open_page(browser, server)
    try:
        page.click("#tab-simulate")
        page.click("#sim-run")
        page.wait_for_selector("#view-simulate[data-state=steps_done]", timeout=120_000)
        tr = page.evaluate("window.gaitExplorer.panels.simulate.result.trajectory")
        held = [v for v in tr["friction_ratio"] if v is not None]
        # A walk presses on the ground: every sample has a ratio, each |F_t| / F_n as sent.
        assert len(held) == len(tr["t"]) > 0
        for v, fn, ft in zip(tr["friction_ratio"], tr["normal_force"], tr["tangential_force"],
                             strict=True):
            assert fn > 0 and math.isclose(v, abs(ft) / fn, rel_tol=1e-12)
        assert page.get_attribute("#plot-friction", "data-points") == str(len(held))
        assert float(page.get_attribute("#plot-friction", "data-max")) == max(held)
        assert page.locator("#plot-friction canvas").count() == 1
        page.locator("#plot-friction").scroll_into_view_if_needed()
        assert page.is_visible("#plot-friction") and page.is_visible("#plot-reaction")
        shot(page, "fix17_friction_ratio_1280.png")
    finally:
        page.close()
    assert rec.errors == []


def test_a_shape_sweep_cell_loads_its_constraint_into_design(browser, server):
    page, _ = open_page(browser, server)
    try:
        page.click("#tab-analysis")
        page.select_option("#analysis-kind", "shape")
        for axis in ("offset1", "offset2"):
            page.fill(f"#analysis-shape-{axis}-start", "-0.6")
            page.fill(f"#analysis-shape-{axis}-stop", "0")
            page.fill(f"#analysis-shape-{axis}-num", "3")
        page.click("#analysis-run")
        page.wait_for_selector("#view-analysis[data-state=succeeded]", timeout=120_000)
        sweep = server.get("/api/results/" + page.get_attribute(
            "#analysis-json", "href").rsplit("/", 1)[1])
        assert sweep["offset1"] == sweep["offset2"] == [-0.6, -0.3, 0.0]
        canvas = page.locator("#analysis-canvas")
        canvas.scroll_into_view_if_needed()
        box = canvas.bounding_box()
        # The middle of the heat map: the middle cell, offsets (−0.3, −0.3).
        x, y = box["x"] + box["width"] / 2, box["y"] + box["height"] / 2
        page.mouse.move(x - 3, y)
        page.mouse.move(x, y)
        readout = page.text_content("#analysis-readout")
        assert "offsets (-0.3000, -0.3000)" in readout.replace("−", "-"), readout
        assert "click to load it into Design" in readout
        cell = sweep["constraints"][1][1]
        assert cell["kind"] == "bezier" and len(cell["coefficients"]) == 6
        page.mouse.click(x, y)
        page.wait_for_selector("#tab-design[aria-selected=true]")
        # The designer holds the cell's curve, its numbers as the sweep gave them, and
        # shows them; its analysis runs on them under the sweep's limits.
        gait = page.evaluate("window.gaitExplorer.store.s.gait")
        assert gait == {"source": "custom", "constraint": cell}
        assert page.input_value("#gait-theta0") == str(round(cell["theta0"], 6))
        assert page.input_value("#gait-thetaf") == str(round(cell["thetaf"], 6))
        shown = page.text_content("#gait-coefficients")
        assert shown.startswith("ϑ = [" + ", ".join(f"{v:.4f}" for v in cell["coefficients"])), (
            shown)
        wait_for(lambda: settled(page), what="the analysis of the loaded curve")
        # Design's admissible interval is the cell's (the library samples the step on its
        # own θ grid, Design on the zero-dynamics endpoint's: 1e-3 relative covers that).
        for bound in ("lo", "hi"):
            value = float(page.get_attribute(f"#interval-{bound}", "data-value"))
            want = sweep[f"z_{bound}"][1][1]
            assert math.isclose(value, want, rel_tol=1e-3), (bound, value, want)
        # One undo returns to the curve Design had before.
        page.click("#gait-undo")
        assert page.evaluate("window.gaitExplorer.store.s.gait.constraint") != cell
        shot(page, "fix17_shape_cell_in_design_1280.png")
    finally:
        page.close()
