"""The Plan tab tells why: the planners' reasons when no plan is found, every plan found
drawn with the goal and a legend, and which walker the primitive library is for (the Plan
tab plans for the walker picked in the Walkers tab; the default library is heavy_hip's).
"""


from tests.ui_helpers import (
    open_page,
    phone_shot,
    scenario,
    scenario_url,
    shot,
    wait_for,
)

#: Blocks of up to ±10 cm: beyond every configuration of the default library.
HARD = {"generator": "random_blocks", "seed": 3, "length": 5, "block_length": [0.6, 1.2],
        "height_change": [-0.1, 0.1], "run_up": 1.0, "height_step": 0.025}


#: Served without the live 3D view (tests/browser/conftest.py).
VIZ = False


def _pick_the_librarys_walker(page) -> None:
    """On the Plan tab, pick the selected library's walker in Walkers (its button)."""
    page.click("#tab-plan")
    page.wait_for_selector("#plan-library option", state="attached", timeout=60_000)
    if page.get_attribute("#plan-library-walker", "data-match") != "true":
        page.click("#plan-pick-walker")
        page.wait_for_selector("#plan-library-walker[data-match=true]")


def _planned(page) -> str:
    _pick_the_librarys_walker(page)
    page.click("#plan-run")
    page.wait_for_selector("#view-plan[data-state]", timeout=120_000)
    return page.get_attribute("#view-plan", "data-state")


def _rows(page) -> list[dict]:
    return page.evaluate("""() => [...document.querySelectorAll('#plan-compare tbody tr')]
        .map(r => ({planner: r.dataset.planner, status: r.dataset.status,
                    cells: [...r.children].map(c => c.textContent)}))""")


def test_no_plan_says_why_and_shows_no_cost_for_failed_planners(browser, server):
    page, _ = open_page(browser, server)
    s = scenario(page)
    page.close()
    s["plan"].update(terrain=HARD, planners=["best_first_energy", "best_first_viability"])
    page, _ = open_page(browser, server, url=scenario_url(server, s))
    try:
        assert _planned(page) == "no-plan"
        status = page.text_content("#plan-status")
        rows = _rows(page)
        assert [r["planner"] for r in rows] == s["plan"]["planners"]
        for r in rows:
            why = r["cells"][7]
            assert why and f"{r['planner']}: {why}" in status      # the planner's own reason
            assert r["cells"][2] == r["cells"][3] == r["cells"][4] == "—"  # steps, cost, time
        # The viability map proves that no plan exists in the library, and says so.
        assert "no plan exists in this library" in rows[1]["cells"][7]
        assert page.locator("#plan-profile .goal").count() == 1
        shot(page, "fix5_no_plan_says_why_1280.png")
    finally:
        page.close()


def test_every_plan_found_is_drawn_with_the_goal_and_a_legend(browser, server):
    page, _ = open_page(browser, server)
    try:
        assert _planned(page) == "planned"
        rows = [r for r in _rows(page) if r["status"] == "success"]
        assert len(rows) == 2
        assert page.get_attribute("#plan-profile", "data-plans") == "2"
        others = int(rows[1]["cells"][2])                       # the second plan's steps
        assert page.locator("#plan-profile .plan-foothold").count() == others
        goal = page.locator("#plan-profile .goal text").text_content()
        assert goal == f"goal x = {scenario(page)['plan']['goal_x']} m"
        legend = page.text_content("#plan-legend")
        assert "not the height axis" in legend and rows[1]["planner"] in legend
        shot(page, "fix5_plans_goal_legend_1280.png")
        phone_shot(page, "fix5_plans_goal_legend_390.png")
    finally:
        page.close()


def test_the_library_names_its_walker_and_one_is_built_for_the_chosen_walker(browser, server):
    page, rec = open_page(browser, server)
    try:
        page.click("#tab-walkers")  # the page opens on the compass gait: pick RABBIT
        page.wait_for_selector("#walker-pick option[value=rabbit]", state="attached",
                               timeout=60_000)
        page.select_option("#walker-pick", "rabbit")
        page.wait_for_selector("#walker-panel[data-walker=rabbit]", timeout=60_000)
        page.click("#tab-plan")
        page.wait_for_selector("#plan-library option", state="attached", timeout=60_000)
        note = page.wait_for_selector("#plan-library-walker:not([hidden])")
        assert note.get_attribute("data-match") == "false"
        assert note.get_attribute("data-walker") == "heavy_hip"
        assert "for heavy_hip, not for rabbit" in note.text_content()
        assert page.text_content("#plan-build") == "Build a library for rabbit"
        assert page.text_content("#plan-pick-walker") == "Pick heavy_hip in Walkers"
        # Planning rabbit with heavy_hip's library is refused, and the page says why.
        page.click("#plan-run")
        wait_for(lambda: "belongs to walker 'heavy_hip'" in page.text_content("#view-plan"),
                 timeout=60, what="the server's refusal")
        assert rec.posted("/api/plan")[-1]["model"] == "rabbit"
        shot(page, "fix6_library_for_another_walker_1280.png")
        page.click("#tab-walkers")
        page.select_option("#walker-pick", "goswami")
        page.click("#tab-plan")
        page.wait_for_selector("#plan-library-walker:not([hidden])")
        assert "for heavy_hip, not for goswami" in page.text_content("#plan-library-walker")
        assert page.text_content("#plan-build") == "Build a library for goswami"
        page.click("#plan-build")
        page.wait_for_selector("#plan-library-walker[data-match=true]", timeout=180_000)
        assert "primitives" in page.text_content("#view-plan .job-text")
        built = rec.posted("/api/libraries")[-1]
        assert built["model"] == "goswami" and "spec" in built
        assert "for goswami" in page.text_content("#plan-library-walker")
        page.click("#plan-run")
        page.wait_for_selector("#view-plan[data-state]", timeout=120_000)
        assert page.get_attribute("#view-plan", "data-state") in ("planned", "no-plan")
        sent = rec.posted("/api/plan")[-1]
        assert sent["library"] == page.input_value("#plan-library")
        assert sent["model"] == "goswami"
        shot(page, "fix6_library_for_the_chosen_walker_1280.png")
    finally:
        page.close()
