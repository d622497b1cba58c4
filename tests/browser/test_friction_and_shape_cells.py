"""The Simulate tab plots the friction ratio |F_t| / F_n of the stance foot beside the
ground reaction (the force resolved in the terrain's frame by the core); a shape-sweep cell,
clicked, loads its constraint into Design."""

import math

import pytest

from tests.ui_helpers import chromium, open_page, shot

if chromium() is None:
    pytest.skip("Debian chromium is not installed (apt-get install chromium)",
                allow_module_level=True)
playwright = pytest.importorskip("playwright.sync_api")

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
