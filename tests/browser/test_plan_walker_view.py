"""The Plan tab plans for the walker picked in the Walkers tab: with RABBIT picked, the
heavy-hip default library is named as another walker's, a small RABBIT library is built
(a job with progress), planned over ±5 cm blocks, executed in the full simulation, and
the walk of five links plays in the 3D view.

Slow: the library's optimal gait takes about a minute on a quiet machine.
"""

import pytest

from tests.ui_helpers import (
    open_page,
    scenario,
    scenario_url,
    shot,
    wait_for,
    walker_in_view,
)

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
