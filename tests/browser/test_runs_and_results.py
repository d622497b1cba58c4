"""Runs say how they went, and their results can be read and reproduced.

A limit-cycle search is a job with progress, and a search that finds no cycle says so
(no fixed point, no downloads). Progress bars stand still once a job has ended, and the
last run's exports are hidden while a new run is under way. A long walk's step table is
paged; the JSON download carries the request that reproduces the walk, the CSV numbers
read back exactly without float noise.
"""

import csv
import io
import json
from urllib.parse import urlparse

import pytest

from tests.reference import PASSIVE_FIXED_POINT, PASSIVE_PERIOD
from tests.ui_helpers import (
    open_page,
    phone_shot,
    scenario,
    scenario_url,
    shot,
)

#: Drake's passive fixed point on the 0.0525 rad slope (README reference values).
PASSIVE = list(PASSIVE_FIXED_POINT)


#: Served without the live 3D view (tests/browser/conftest.py).
VIZ = False


@pytest.fixture(scope="module")
def saved(browser, server) -> dict:
    """The scenario a first visit writes into its URL."""
    page, _ = open_page(browser, server)
    try:
        return scenario(page)
    finally:
        page.close()


def _bar_settled(page, root: str) -> dict:
    return page.evaluate("""(root) => { const b = document.querySelector(root + ' .job progress');
        return {determinate: b.hasAttribute('value'), value: b.value,
                status: document.querySelector(root + ' .job').dataset.status}; }""", root)


def test_a_limit_cycle_search_is_a_job_and_no_cycle_is_said_so(browser, server, saved):
    s = json.loads(json.dumps(saved))
    s["cycle"] = {"terrain": {"kind": "flat"}, "controller": "passive", "guess": PASSIVE}
    s["tab"] = "cycle"
    page, rec = open_page(browser, server, url=scenario_url(server, s))
    try:
        page.click("#cycle-run")
        page.wait_for_selector("#view-cycle[data-state=not-converged]", timeout=120_000)
        assert rec.posted("/api/jobs/limit-cycle") and not rec.posted("/api/limit-cycle")
        status = page.text_content("#cycle-status")
        assert status.startswith("No limit cycle found") and "not_converged" in status
        assert page.is_hidden("#cycle-downloads")
        assert page.locator("#cycle-period, #cycle-stable, .eigenvalue").count() == 0
        assert "evaluations" in page.text_content("#view-cycle .job-text")
        assert _bar_settled(page, "#view-cycle") == {"determinate": True, "value": 1,
                                                     "status": "succeeded"}
        shot(page, "fix8_no_limit_cycle_1280.png")
        # On the slope the same guess converges: the published period.
        page.fill("#cycle-slope", "0.0525")
        page.click("#cycle-run")
        page.wait_for_selector("#view-cycle[data-state=converged]", timeout=120_000)
        assert float(page.get_attribute("#cycle-period", "data-value")) == pytest.approx(
            PASSIVE_PERIOD, abs=1e-6)
        assert page.is_visible("#cycle-downloads")
    finally:
        page.close()
    assert rec.errors == []


def test_progress_stands_still_when_done_and_old_exports_hide_during_a_run(browser, server):
    page, rec = open_page(browser, server)
    try:
        page.click("#tab-analysis")
        for name, value in (("dq1-num", "5"), ("dq2-num", "5"), ("steps", "6")):
            page.fill(f"#analysis-basin-{name}", value)
        page.click("#analysis-run")
        page.wait_for_selector("#view-analysis[data-state=succeeded]", timeout=120_000)
        assert "Submitting" not in page.text_content("#analysis-status")
        assert _bar_settled(page, "#view-analysis") == {"determinate": True, "value": 1,
                                                        "status": "succeeded"}
        assert page.is_visible("#analysis-json")
        # A new run: the last run's exports go at once (they are not this run's).
        hidden = page.evaluate("""() => { document.querySelector('#analysis-run').click();
            return document.querySelector('#analysis-downloads').hidden; }""")
        assert hidden
        page.wait_for_selector("#view-analysis[data-state=succeeded]", timeout=120_000)
        assert page.is_visible("#analysis-json")
        shot(page, "fix9_progress_done_1280.png")
    finally:
        page.close()
    assert rec.errors == []


def test_a_cancelled_basin_shows_what_it_walked_marked_partial(browser, server):
    """Cancel a basin once a batch has finished: the page shows the rows walked (the rest
    grey, "not walked"), says the result is partial, and offers it for download."""
    page, rec = open_page(browser, server)
    try:
        page.click("#tab-analysis")
        for name, value in (("dq1-num", "64"), ("dq2-num", "64"), ("steps", "24")):
            page.fill(f"#analysis-basin-{name}", value)
        page.click("#analysis-run")
        page.wait_for_function("""() => /: [1-9][0-9]* \\/ 4096 states/.test(
            document.querySelector('#view-analysis .job-text').textContent)""",
                               timeout=120_000)
        page.click("#view-analysis .job button")
        page.wait_for_selector("#view-analysis[data-state=partial]", timeout=120_000)
        status = page.text_content("#analysis-status")
        assert status.startswith("Basin of attraction cancelled — partial: "), status
        assert "(partial result kept)" in page.text_content("#view-analysis .job-text")
        legend = page.text_content("#view-analysis")
        assert "not walked: the run was cancelled" in legend
        assert "of those walked" in legend
        assert page.text_content("#analysis-csv") == "Export (CSV, partial)"
        shot(page, "fix9_cancelled_basin_partial_1280.png")
    finally:
        page.close()
    assert rec.errors == []


def test_a_long_walk_pages_its_steps_and_its_downloads_reproduce_it(browser, server, saved):
    s = json.loads(json.dumps(saved))
    s["simulate"].update(terrain={"generator": "slope", "angle": 0.0525, "ground_height": 0.0},
                         controller={**s["simulate"]["controller"], "kind": "passive"},
                         start={"z0": None, "drake": PASSIVE}, steps=120)
    s["tab"] = "simulate"
    page, rec = open_page(browser, server, url=scenario_url(server, s))
    try:
        page.click("#sim-run")
        page.wait_for_selector("#view-simulate[data-state=steps_done]", timeout=300_000)
        assert page.locator("#step-table tbody tr").count() == 50
        assert "120 foot strikes, steps 1–50 shown" in page.text_content("#step-table caption")
        page.click("#step-next")
        first = page.locator("#step-table tbody tr td").first.text_content()
        assert first == "50" and page.locator("#step-table tbody tr").count() == 50
        page.click("#step-next")
        assert page.locator("#step-table tbody tr").count() == 20
        assert page.is_disabled("#step-next")
        height = page.evaluate("document.documentElement.scrollHeight")
        shot(page, "fix10_paged_steps_1280.png")
        phone_shot(page, "fix10_paged_steps_390.png")
        page.set_viewport_size({"width": 1280, "height": 800})
        # A short walk: its JSON holds the request, which walks the same steps again.
        page.fill("#sim-steps", "8")
        page.click("#sim-run")
        page.wait_for_selector("#step-table caption:text('8 foot strikes')", timeout=120_000)
        href = page.get_attribute("#sim-downloads a[href$='.json']", "href")
        result = server.get(urlparse(href).path)
        assert result["request"] == rec.posted("/api/simulate")[-1]
        status, again = server.post("/api/simulate", result["request"])
        assert status == 200
        for key in ("t_impact", "dq_post", "foothold"):   # the same run, to the last bit
            assert [st[key] for st in again["steps"]] == [st[key] for st in result["steps"]]
        text = server_text(server, urlparse(page.get_attribute(
            "#sim-downloads a[href$='.csv']", "href")).path)
        rows = list(csv.reader(io.StringIO(text)))
        values = [v for row in rows[1:] for v in row]
        assert values and all(v == _shortest(float(v)) for v in values), values[:20]
    finally:
        page.close()
    assert height < 4000, height
    assert rec.errors == []


def _shortest(x: float) -> str:
    text = repr(x)
    return text[:-2] if text.endswith(".0") else text


def server_text(server, path: str) -> str:
    import urllib.request

    with urllib.request.urlopen(server.url + path, timeout=60) as r:
        return r.read().decode()
