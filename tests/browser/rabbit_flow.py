"""Steps of the browser tests' RABBIT flows: find a gait in the Walkers tab, read the 3D
view's pixels."""

from __future__ import annotations

import io

import numpy as np

from tests.ui_helpers import scene_box


def scene_pixels(page) -> np.ndarray:
    """The 3D view's uncovered scene as RGB pixels."""
    from PIL import Image

    png = page.locator("#viz-frame").screenshot()
    x0, y0, x1, y1 = scene_box(page)
    return np.asarray(Image.open(io.BytesIO(png)).convert("RGB"))[y0:y1, x0:x1]


def find_a_fast_gait(page) -> dict:
    """Find a gait for RABBIT with the search's cheapest settings that still reach the
    optimum (few phase samples, a low degree); returns the result the page shows."""
    page.click("#tab-walkers")
    page.select_option("#walker-pick", "rabbit")
    page.wait_for_selector("#walker-canvas[data-walker=rabbit]")
    page.click("#opt-search summary")
    page.fill("#opt-num", "21")
    page.fill("#opt-degree", "4")
    page.click("#opt-run")
    page.wait_for_selector("#optimize-panel:not([data-state=running])", timeout=600_000)
    assert page.get_attribute("#optimize-panel", "data-state") == "optimal", \
        page.text_content("#opt-status")
    return page.evaluate("window.gaitExplorer.panels.optimize.result")
