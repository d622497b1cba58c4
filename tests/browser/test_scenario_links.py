"""Shared links and imported scenarios restore exactly what was saved.

A scenario is one JSON document (in the URL hash, or a file): the terrain of Simulate or
Limit cycle is one value, so a saved slope or flat ground comes back as it was and is
sent as it was, and a link that cannot be read is said so on the page.
"""

import json

import pytest

from tests.reference import PASSIVE_FIXED_POINT
from tests.ui_helpers import (
    open_page,
    scenario,
    scenario_url,
    shot,
    wait_for,
)

#: Drake's passive fixed point on the 0.0525 rad slope (README reference values).
PASSIVE = list(PASSIVE_FIXED_POINT)


#: Served without the live 3D view (tests/browser/conftest.py).
VIZ = False


def _saved(browser, server) -> dict:
    """The scenario a first visit writes into its URL."""
    page, _ = open_page(browser, server)
    try:
        return scenario(page)
    finally:
        page.close()


def test_a_link_with_a_slope_and_flat_ground_restores_and_runs_as_saved(browser, server):
    s = _saved(browser, server)
    slope = {"generator": "slope", "angle": 0.0525, "ground_height": 0.0}
    s["simulate"].update(terrain=slope, steps=4,
                         controller={**s["simulate"]["controller"], "kind": "passive"},
                         start={"z0": None, "drake": PASSIVE})
    s["cycle"] = {"terrain": {"kind": "flat"}, "controller": "passive", "guess": PASSIVE}
    s["tab"] = "simulate"
    page, rec = open_page(browser, server, url=scenario_url(server, s))
    try:
        assert scenario(page)["simulate"]["terrain"] == slope
        assert scenario(page)["cycle"]["terrain"] == {"kind": "flat"}
        assert page.input_value("#sim-terrain-kind") == "slope"
        page.click("#sim-run")
        page.wait_for_selector("#view-simulate[data-state=steps_done]", timeout=120_000)
        assert rec.posted("/api/simulate")[-1]["terrain"] == slope
        assert "Walked" in page.text_content("#sim-status")
        shot(page, "fix1_slope_link_walks_1280.png")
        # The limit cycle on flat ground is asked for on flat ground, nothing added.
        page.click("#tab-cycle")
        assert page.input_value("#cycle-slope") == "0"
        page.click("#cycle-run")
        wait_for(lambda: rec.posted("/api/limit-cycle") or rec.posted("/api/jobs/limit-cycle"),
                 what="the limit-cycle request")
        body = (rec.posted("/api/limit-cycle") or rec.posted("/api/jobs/limit-cycle"))[-1]
        assert body["terrain"] == {"kind": "flat"}
        page.wait_for_selector("#cycle-status:not([hidden])")
        wait_for(lambda: "…" not in page.text_content("#cycle-status"), timeout=120,
                 what="the limit cycle's answer")
        assert "Extra inputs" not in page.text_content("#cycle-status")
    finally:
        page.close()
    assert [e for e in rec.errors if "status of 422" not in e] == []


def test_an_imported_scenario_with_a_slope_is_restored_as_saved(browser, server, tmp_path):
    s = _saved(browser, server)
    slope = {"generator": "slope", "angle": 0.03, "ground_height": 0.0}
    s["simulate"]["terrain"] = slope
    path = tmp_path / "slope.json"
    path.write_text(json.dumps(s))
    page, _ = open_page(browser, server)
    try:
        page.set_input_files("#scenario-import", str(path))
        page.wait_for_selector("#app-status[data-kind=ok]")
        assert page.evaluate("window.gaitExplorer.store.s.simulate.terrain") == slope
    finally:
        page.close()


@pytest.mark.parametrize("garbage", ["#s=%%%not-base64", "#s=eyJmb3JtYXQiOiJ4"])
def test_a_link_that_cannot_be_read_is_said_so(browser, server, garbage):
    page, _ = open_page(browser, server, url=server.url + "/" + garbage, settle=False)
    try:
        status = page.wait_for_selector("#app-status:not([hidden])")
        assert "link's scenario cannot be read" in status.text_content()
        assert "default scenario" in status.text_content()
        shot(page, "fix1_unreadable_link_1280.png")
    finally:
        page.close()
