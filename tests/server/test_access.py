"""Fairness and locked doors, in process: owner identity, own jobs only, the per-client
job cap, the host allow-list, token authentication, capped validation errors, admission
by expected wait, and the small schema and method fixes."""

from __future__ import annotations

import json
import time

import pytest

from server.api.errors import MAX_REPORTED
from tests.job_events import events
from tests.server.conftest import LONG_JOB, app_settings, make_client

START = {"convention": "drake", "x": [0.0, 0.0, 0.4, -2.0]}
SLOPE = {"kind": "slope", "angle": 0.0525}
ALICE, BOB = {"X-Client-Id": "alice-0123456789"}, {"X-Client-Id": "bob-0123456789ab"}
TOKEN = "a-long-enough-test-token"


@pytest.fixture(scope="module")
def jobs_client():
    with make_client(app_settings(job_workers=1, max_active_jobs=4,
                                  max_jobs_per_owner=2)) as c:
        yield c


def test_clients_see_and_cancel_only_their_own_jobs(jobs_client):
    c = jobs_client
    job = c.post("/api/jobs/simulate", json=LONG_JOB, headers=ALICE).json()
    try:
        assert [j["id"] for j in c.get("/api/jobs", headers=ALICE).json()] == [job["id"]]
        assert c.get("/api/jobs", headers=BOB).json() == []
        r = c.delete(f"/api/jobs/{job['id']}", headers=BOB)
        assert r.status_code == 404 and "of yours" in r.json()["message"]
        # Reading by id is a capability, as for results: the id is 128 random bits.
        assert c.get(f"/api/jobs/{job['id']}", headers=BOB).json()["status"] in (
            "queued", "running")
    finally:
        assert c.delete(f"/api/jobs/{job['id']}", headers=ALICE).json()["status"] == \
            "cancelled"


def test_one_client_cannot_take_every_job_slot(jobs_client):
    # Before: one client's 8 library builds took every slot; the 9th from anyone got 429.
    c = jobs_client
    mine = [c.post("/api/jobs/simulate", json=LONG_JOB, headers=ALICE) for _ in range(3)]
    try:
        assert [r.status_code for r in mine] == [202, 202, 429]
        assert "the limit per client" in mine[2].json()["message"]
        theirs = c.post("/api/jobs/simulate", json={"state": START, "steps": 2},
                        headers=BOB)
        assert theirs.status_code == 202  # another client still gets a slot
    finally:
        for r in mine[:2]:
            c.delete(f"/api/jobs/{r.json()['id']}", headers=ALICE)
        c.delete(f"/api/jobs/{theirs.json()['id']}", headers=BOB)


def test_a_browser_gets_an_owner_cookie_once(jobs_client):
    with make_client(app_settings()) as c:
        first = c.get("/api/jobs")
        cookie = first.cookies.get("gait_client")
        assert cookie and len(cookie) == 32
        assert "httponly" in first.headers["set-cookie"].lower()
        assert "samesite=strict" in first.headers["set-cookie"].lower()
        assert "set-cookie" not in c.get("/api/jobs").headers  # the cookie is sent back


def test_only_the_served_host_names_are_answered(client):
    # Before: Host: evil.example → 200, so a DNS-rebinding page could drive the API.
    assert client.get("/api/jobs", headers={"Host": "evil.example"}).status_code == 400
    for host in ("localhost", "localhost:8000", "127.0.0.1:8000", "[::1]:8000"):
        assert client.get("/api/health", headers={"Host": host}).status_code == 200, host
    with make_client(app_settings(allowed_hosts=("explorer.lab.example",))) as c:
        assert c.get("/api/health", headers={"Host": "explorer.lab.example"}).status_code \
            == 200
        assert c.get("/api/health").status_code == 400


def test_a_token_locks_everything_but_the_health_check():
    with make_client(app_settings(auth_token=TOKEN)) as c:
        assert c.get("/api/health").status_code == 200
        r = c.get("/api/presets")
        assert r.status_code == 401 and r.headers["www-authenticate"] == "Bearer"
        assert c.get("/api/presets", headers={"Authorization": "Bearer wrong"}).status_code \
            == 401
        assert c.get("/api/presets", headers={"Authorization": f"Bearer {TOKEN}"}
                     ).status_code == 200
        # A browser opens /?token=… once and carries the cookie from then on.
        assert c.get(f"/?token={TOKEN}").status_code == 200
        assert c.cookies.get("gait_token") == TOKEN
        assert c.get("/api/presets").status_code == 200
    with pytest.raises(ValueError, match="at least 16 characters"):
        app_settings(auth_token="short")


def test_validation_errors_are_capped(client):
    body = {f"unknown_{i}": 0 for i in range(900)}
    r = client.post("/api/simulate", json=body)
    assert r.status_code == 422 and len(r.json()["detail"]) == MAX_REPORTED
    assert f"(the first {MAX_REPORTED} are listed)" in r.json()["message"]
    assert len(r.content) < 10_000


def test_a_crowded_object_is_refused_before_validation(client):
    r = client.post("/api/simulate", json={f"{i:x}": 0 for i in range(5000)})
    assert r.status_code == 422 and "has 5000 members" in r.json()["message"]


def test_a_request_that_would_wait_past_its_limit_is_told_to_retry(client):
    pool = client.app.state.services.pool
    pool.mean_duration, busy = 1000.0, pool.busy
    pool.busy = pool.size  # every worker taken by a task of the recent mean duration
    try:
        r = client.post("/api/simulate", json={"state": START, "steps": 2})
    finally:
        pool.busy, pool.mean_duration = busy, 0.0
    assert r.status_code == 503 and int(r.headers["retry-after"]) >= 1
    assert "would wait about 500 s" in r.json()["message"]
    assert client.post("/api/simulate", json={"state": START, "steps": 2}).status_code == 200


def test_head_health_and_the_event_stream_schema(client):
    assert client.head("/api/health").status_code == 200
    schema = client.get("/openapi.json").json()
    content = schema["paths"]["/api/jobs/{job_id}/events"]["get"]["responses"]["200"][
        "content"]["text/event-stream"]
    assert "itemSchema" in content and "schema" not in content  # ST108: not both
    data = content["itemSchema"]["properties"]["data"]
    assert data["contentSchema"] == {"$ref": "#/components/schemas/JobEvent"}
    assert "JobEvent" in schema["components"]["schemas"]
    assert "interrupted" in json.dumps(schema["components"]["schemas"]["JobInfo"])


def test_only_an_interrupted_job_can_be_requeued(jobs_client):
    c = jobs_client
    job = c.post("/api/jobs/simulate", json={"state": START, "steps": 2}, headers=ALICE).json()
    assert events(c, job["id"])[-1]["type"] == "succeeded"
    r = c.post(f"/api/jobs/{job['id']}/requeue", headers=ALICE)
    assert r.status_code == 409 and "only an interrupted job" in r.json()["message"]


def test_work_that_cannot_finish_in_its_time_limit_is_refused_with_the_estimate(client):
    # Before: the largest library and shape sweep validation accepted could not finish in
    # the 300 s limit, and each held a worker for 300 s to return nothing.
    big = {"step_lengths": [0.2 + 0.025 * i for i in range(8)],
           "height_changes": [-0.035 + 0.01 * i for i in range(8)], "grid": 2001}
    r = client.post("/api/libraries", json={"spec": big, "time_limit": 20})
    assert r.status_code == 422, r.text
    assert "would take about" in r.json()["message"] and "16384 primitives" in \
        r.json()["message"]
    axis = {"start": -0.6, "stop": 0.3, "num": 101}
    r = client.post("/api/analysis/shape-sweep", json={"offset1": axis, "offset2": axis,
                                                       "time_limit": 20})
    assert r.status_code == 422 and "10201 shapes" in r.json()["message"], r.text
    small = {**axis, "num": 3}
    r = client.post("/api/analysis/shape-sweep", json={"offset1": small, "offset2": small,
                                                       "time_limit": 20})
    assert r.status_code == 202, r.text


def test_viz_exports_are_recorded_in_a_worker_and_cached(client):
    # Before: each export of a long walk took seconds of the server process's CPU, again
    # for every download.
    walk = client.post("/api/simulate", json={"state": START, "terrain": SLOPE,
                                              "steps": 3}).json()
    services = client.app.state.services
    first = client.get(f"/api/viz/export/{walk['result_id']}.viser")
    assert first.status_code == 200 and len(first.content) > 1000
    path = services.store.directory / f"{walk['result_id']}.viser"
    made = path.stat().st_mtime_ns
    again = client.get(f"/api/viz/export/{walk['result_id']}.viser")
    assert again.content == first.content and path.stat().st_mtime_ns == made
    assert services.viz._exporter._server is None  # no recorder ran in this process
    page = client.get(f"/api/viz/export/{walk['result_id']}.html")
    assert page.status_code == 200 and page.headers["content-type"].startswith("text/html")


def test_a_job_run_by_another_server_process_is_followed_through_the_database(tmp_path):
    # Several server processes share one database (PostgreSQL in a deployment; here two
    # apps on one SQLite file): a job's events reach a client of either.
    settings = app_settings(data_dir=str(tmp_path), compute_workers=1, job_workers=1)
    with make_client(settings) as a, make_client(settings) as b:
        job = a.post("/api/jobs/simulate", json={"state": START, "terrain": SLOPE,
                                                 "steps": 200, "sample_dt": None},
                     headers=ALICE).json()
        seen = events(b, job["id"])
        assert seen[-1]["type"] == "succeeded", seen[-1]
        assert [e["seq"] for e in seen] == list(range(1, len(seen) + 1))
        assert b.get(f"/api/jobs/{job['id']}").json()["status"] == "succeeded"
        assert [j["id"] for j in b.get("/api/jobs", headers=ALICE).json()] == [job["id"]]
        # A cancel sent to the other process stops the job where it runs.
        long = a.post("/api/jobs/simulate", json=LONG_JOB, headers=ALICE).json()
        for _ in range(600):  # ≤ 60 s until it runs
            if b.get(f"/api/jobs/{long['id']}").json()["status"] == "running":
                break
            time.sleep(0.1)
        r = b.delete(f"/api/jobs/{long['id']}", headers=ALICE)
        assert r.status_code == 200 and r.json()["status"] == "cancelled", r.json()
        assert a.get(f"/api/jobs/{long['id']}").json()["status"] == "cancelled"
