"""How a synchronous computation travels: its arguments made in the worker, its response
the task's own bytes, its result stored behind the response and kept by a shutdown."""

from __future__ import annotations

from server.api.schemas.simulate import SimulateRequest
from server.compute.tasks.walks import run_simulation
from tests.server.conftest import app_settings, make_client

WALK = {"model": "goswami", "steps": 4, "terrain": {"kind": "slope", "angle": 0.0525},
        "state": {"convention": "drake", "x": [0.0, 0.0, 0.4, -2.0]}}
FIXED_ID = "0123456789abcdef" * 2


def test_a_walks_response_is_the_tasks_bytes(client, monkeypatch):
    import server.api.routes.simulate as route

    monkeypatch.setattr(route, "new_id", lambda: FIXED_ID)
    r = client.post("/api/simulate", json=WALK)
    assert r.status_code == 200, r.text
    args = SimulateRequest.model_validate(WALK).task_args(FIXED_ID)
    assert r.content == run_simulation(*args).json  # byte for byte
    assert client.get(f"/api/results/{FIXED_ID}.json").content == r.content


def test_an_input_only_the_core_can_judge_is_still_422_naming_the_body(client):
    # The start is made in the worker now; gaitcore's sentence still comes back as 422.
    bad = {**WALK, "state": {"convention": "seed", "q": [0.3, 0.3], "dq": [0.0, 0.0]}}
    r = client.post("/api/simulate", json=bad)
    assert r.status_code == 422, r.text
    body = r.json()
    assert body["detail"][0]["loc"] == ["body"]
    assert body["message"].startswith("body: ")


def test_results_answered_before_a_shutdown_are_kept(tmp_path):
    settings = app_settings(data_dir=str(tmp_path), compute_workers=1, job_workers=1)
    with make_client(settings) as c:
        answered = {}
        for i in range(8):
            walk = {**WALK, "state": {"convention": "drake",
                                      "x": [0.0, 0.0, 0.4 + 1e-3 * i, -2.0]}}
            r = c.post("/api/simulate", json=walk)
            assert r.status_code == 200, r.text
            answered[r.json()["result_id"]] = r.content
    with make_client(settings) as c:  # a new app on the same data: a restart
        for result_id, content in answered.items():
            r = c.get(f"/api/results/{result_id}.json")
            assert r.status_code == 200 and r.content == content
