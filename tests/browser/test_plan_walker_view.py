"""The explorer for any walker, RABBIT from end to end in one page: picked in the Walkers
tab, a gait found ("Find a gait"), edited in Design (one step to undo), simulated
("Simulate this gait") and seen walking in the 3D view (its pixels change between frames);
then the Plan tab plans for it: the heavy-hip default library is named as another
walker's, a small RABBIT library is built (a job with progress), planned over ±5 cm
blocks, executed in the full simulation, and the walk of five links plays in the 3D view.

Slow: the gait search and the library's optimal gait take about a minute each on a quiet
machine.
"""

import numpy as np
import pytest

from tests.browser.rabbit_flow import find_a_fast_gait, scene_pixels
from tests.ui_helpers import (
    open_page,
    scenario,
    scenario_url,
    scene_box,
    shot,
    wait_for,
    walker_in_view,
)
from tests.viz_helpers import hue_counts

pytestmark = pytest.mark.slow

#: Blocks of ±5 cm (5 cm multiples, the small library's height changes), level where the
#: plan goes (the small library cannot step up or down 5 cm yet).
COURSE = {"generator": "random_blocks", "seed": 7, "length": 5.0,
          "height_change": [-0.05, 0.05], "height_step": 0.05, "max_height": 0.05}


def test_rabbit_builds_plans_over_blocks_and_walks_in_3d(browser, server):
    page, _ = open_page(browser, server)
    s = scenario(page)
    page.close()
    s["plan"].update(terrain=COURSE, goal_x=1.5, planners=["best_first_viability"],
                     exec_planner="best_first_viability", horizon=4, library=None)
    page, rec = open_page(browser, server, url=scenario_url(server, s))
    try:
        page.click("#tab-walkers")  # the page opens on the compass gait: pick RABBIT
        page.wait_for_selector("#walker-pick option[value=rabbit]", state="attached",
                               timeout=60_000)
        page.select_option("#walker-pick", "rabbit")
        page.wait_for_selector("#walker-panel[data-walker=rabbit]", timeout=60_000)
        _find_edit_and_walk(page)
        page.click("#tab-plan")
        page.wait_for_selector("#plan-library option", state="attached", timeout=60_000)
        if page.get_attribute("#plan-library-walker", "data-match") != "true":
            # The default library is the heavy-hip walker's, and says so.
            note = page.wait_for_selector("#plan-library-walker:not([hidden])")
            assert "not for rabbit" in note.text_content()
            assert page.is_visible("#plan-pick-walker")
        assert page.text_content("#plan-build") == "Build a library for rabbit"
        page.select_option("#plan-build-size", "small")
        page.click("#plan-build")
        page.wait_for_selector("#plan-library-walker[data-match=true]", timeout=600_000)
        assert "primitives" in page.text_content("#view-plan .job-text")
        built = rec.posted("/api/libraries")[-1]
        assert built["model"] == "rabbit" and built["walker_spec"]["step_lengths"] == [0.3]
        assert "for rabbit" in page.text_content("#plan-library-walker")
        page.click("#plan-run")
        page.wait_for_selector("#view-plan[data-state]", timeout=120_000)
        assert page.get_attribute("#view-plan", "data-state") == "planned", \
            page.text_content("#plan-status")
        sent = rec.posted("/api/plan")[-1]
        assert sent["model"] == "rabbit" and sent["library"] == page.input_value("#plan-library")
        footholds = int(page.get_attribute("#plan-profile", "data-footholds"))
        assert footholds > 5
        page.click("#plan-execute")
        page.wait_for_selector("#view-plan[data-executed]", timeout=600_000)
        assert page.get_attribute("#view-plan", "data-executed") == "success", \
            page.text_content("#plan-execution")
        assert rec.posted("/api/plan/execute")[-1]["model"] == "rabbit"
        page.set_default_timeout(180_000)  # software WebGL on a loaded machine is slow
        wait_for(lambda: walker_in_view(page), timeout=300, what="the walker in the 3D view")
        shot(page, "plan_rabbit_blocks_walk_1280.png")
    finally:
        page.close()


def _find_edit_and_walk(page) -> None:
    """Find a gait for the picked RABBIT, edit it in Design (one step to undo and redo),
    then simulate it and see it walk in the 3D view."""
    gait = find_a_fast_gait(page)
    held = "window.gaitExplorer.store.s.outputs"
    before = page.evaluate(held)
    page.click("#opt-load")  # "Edit in Design"
    page.wait_for_selector("#view-design[data-family=walker]", timeout=60_000)
    wait_for(lambda: page.evaluate(held) == {"kind": "outputs", **gait["constraint"]}
             and page.get_attribute("#view-design", "data-state") == "ok"
             and not page.get_attribute("#view-design", "data-busy"),
             timeout=120, what="the found gait in the designer")
    assert page.locator("#output-editors figure.output-editor").count() == 4
    assert page.get_attribute("#fixed-point", "data-value")
    shot(page, "issue_flow_rabbit_gait_in_design_1280.png")
    page.click("#gait-undo")  # one step: back to what Design showed before
    wait_for(lambda: page.evaluate(held) == before, timeout=60, what="the undone load")
    page.click("#gait-redo")
    wait_for(lambda: page.evaluate(held) == {"kind": "outputs", **gait["constraint"]},
             timeout=60, what="the redone load")

    page.click("#tab-walkers")
    page.click("#opt-simulate")
    page.wait_for_selector("#view-simulate[data-state=steps_done]", timeout=300_000)
    result = page.evaluate("window.gaitExplorer.panels.simulate.result")
    assert result["walker"]["name"] == "rabbit" and result["steps"]
    page.wait_for_selector(f"#viz-panel[data-shown='{result['result_id']}']", timeout=120_000)
    page.locator("#viz-frame").scroll_into_view_if_needed()
    wait_for(lambda: hue_counts(page.locator("#viz-frame").screenshot(),
                                scene_box(page))["stance"] > 150,
             timeout=300, what="the walker in the 3D view")
    first = scene_pixels(page)
    wait_for(lambda: np.any(scene_pixels(page) != first), timeout=120,
             what="the 3D view's next frame")
    shot(page, "issue_flow_rabbit_walks_1280.png")
