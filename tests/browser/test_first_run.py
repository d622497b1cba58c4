"""What a new user meets first: the default run walks, terrain kinds start gentle.

The default Simulate run (the "flat" HZD gait under the VHC controller on the default
random blocks) must walk all its steps; switching the terrain kind starts from values
the default walker walks, and a trip shows when the user asks for harder terrain.
"""


from tests.ui_helpers import (
    open_page,
    phone_shot,
    scenario,
    shot,
    wait_for,
    walker_in_view,
)


def _run(page, rec) -> str:
    """Run the simulation; returns the walk's status once the page shows it."""
    before = len(rec.posted("/api/simulate"))
    page.click("#sim-run")
    wait_for(lambda: len(rec.posted("/api/simulate")) > before, what="the request")
    page.wait_for_selector("#sim-run:not([disabled])", timeout=120_000)
    page.wait_for_selector("#view-simulate:not([data-state=running])")
    return page.get_attribute("#view-simulate", "data-state")


def test_the_default_run_walks_and_the_trip_needs_harder_terrain(browser, server):
    page, rec = open_page(browser, server)
    try:
        page.click("#tab-simulate")
        steps = scenario(page)["simulate"]["steps"]
        assert _run(page, rec) == "steps_done"
        assert "Walked" in page.text_content("#sim-status")
        assert page.locator("#step-table tbody tr").count() == steps
        wait_for(lambda: walker_in_view(page), timeout=60, what="the walker in the 3D view")
        shot(page, "fix4_default_run_walks_1280.png")
        # Another kind starts from values the walker walks, not the schema's defaults.
        page.select_option("#sim-terrain-kind", "stairs")
        assert page.input_value("#sim-step_height") == "0.01"
        assert not page.is_checked("#sim-up")
        wait_for(lambda: scenario(page)["simulate"]["terrain"]["generator"] == "stairs",
                 what="the URL")
        assert _run(page, rec) == "steps_done"
        # Back to the blocks: the values used before come back.
        page.select_option("#sim-terrain-kind", "random_blocks")
        assert page.input_value("#sim-seed") == "1"
        # Asked for: blocks of ±5 cm trip or stop the walker, and the page says why.
        page.fill("#sim-height_change-min", "-0.05")
        page.fill("#sim-height_change-max", "0.05")
        wait_for(lambda: scenario(page)["simulate"]["terrain"].get("height_change") == [
            -0.05, 0.05], what="the URL")
        assert _run(page, rec) != "steps_done"
        assert "Stopped" in page.text_content("#sim-status")
        shot(page, "fix4_hard_terrain_stops_1280.png")
        phone_shot(page, "fix4_hard_terrain_stops_390.png")
    finally:
        page.close()
    # The viewer's panel is loaded with each new walk, never replaced: no "Tried to update
    # non-existent component" from viser's client, and nothing else either.
    assert rec.errors == []
