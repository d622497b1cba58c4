"""Jobs: progress events in order, cancel, concurrency, time limit, bounds."""

import pytest

from tests.reference import PASSIVE_PERIOD

pytest.importorskip("fastapi")

from gaitcore import CompassGait, Slope, from_drake, simulate
from tests.job_events import events
from tests.server.conftest import LONG_JOB, app_settings, make_client

START = {"convention": "drake", "x": [0.0, 0.0, 0.4, -2.0]}
SLOPE = {"kind": "slope", "angle": 0.0525}
#: A passive 10 000-step walk (stable; about half a second compiled): the cancel test stops
#: it at its first progress event, and checks what it kept against gaitcore.
LONG = {"state": START, "terrain": SLOPE, "steps": 10_000, "sample_dt": None}


@pytest.fixture(scope="module")
def client():
    settings = app_settings(job_workers=2, max_active_jobs=4, max_retained_jobs=8,
                        job_time_limit=120.0)
    with make_client(settings) as c:
        yield c


def test_simulation_job_reports_progress_in_order_and_matches_gaitcore(client):
    r = client.post("/api/jobs/simulate", json={"state": START, "terrain": SLOPE,
                                                "steps": 400, "sample_dt": None})
    assert r.status_code == 202, r.text
    job = r.json()
    assert job["status"] in ("queued", "running") and job["kind"] == "simulate"
    evs = events(client, job["id"])
    assert [e["seq"] for e in evs] == list(range(1, len(evs) + 1))
    kinds = [e["type"] for e in evs]
    assert kinds[:2] == ["queued", "started"] and kinds[-1] == "succeeded"
    assert set(kinds[2:-1]) == {"progress"} and len(kinds) > 4
    done = [e["job"]["progress"]["done"] for e in evs if e["type"] == "progress"]
    assert done == sorted(done) and done[-1] == 400
    final = client.get(f"/api/jobs/{job['id']}").json()
    assert final["status"] == "succeeded" and final["result_status"] == "steps_done"
    result = client.get(f"/api/results/{final['result_id']}.json").json()
    sim = simulate(CompassGait.goswami(), *from_drake(START["x"]), terrain=Slope(0.0525),
                   steps=400, sample_dt=None)
    # The progress wrapper passes zero torque through: the walk is the passive one, exactly.
    assert result["final"]["q"] == sim.q_final.tolist()
    assert [s["t_impact"] for s in result["steps"]] == [s.t_impact for s in sim.steps]


def test_cancel_stops_a_running_job_and_keeps_what_it_walked(client):
    job = client.post("/api/jobs/simulate", json=LONG).json()
    seen = events(client, job["id"], stop_after="progress")
    assert seen[-1]["type"] == "progress"
    r = client.delete(f"/api/jobs/{job['id']}")
    info = r.json()
    assert r.status_code == 200 and info["status"] == "cancelled"
    # The walk stopped at a step's start (status 'stopped'); what it walked is kept.
    assert info["partial"] is True and info["result_id"] is not None
    evs = events(client, job["id"])
    assert evs[-1]["type"] == "cancelled"
    kept = client.get(f"/api/results/{info['result_id']}.json").json()
    k = len(kept["steps"])
    assert kept["status"] == "stopped" and 1 <= k < LONG["steps"]
    assert kept["message"] == f"stopped at the start of step {k}"
    assert client.get(f"/api/jobs/{job['id']}").json()["message"] == (
        f"cancelled by request; kept: stopped at the start of step {k}")
    # The kept steps are the walk's first k steps, exactly (the same deterministic walk).
    sim = simulate(CompassGait.goswami(), *from_drake(START["x"]), terrain=Slope(0.0525),
                   steps=k, sample_dt=None)
    assert [s["t_impact"] for s in kept["steps"]] == [s.t_impact for s in sim.steps]
    assert kept["final"]["q"] == sim.q_final.tolist()
    # Cancelling again leaves it as it is.
    assert client.delete(f"/api/jobs/{job['id']}").json()["status"] == "cancelled"


def test_a_second_job_runs_while_one_is_in_progress(client):
    long_job = client.post("/api/jobs/simulate", json=LONG_JOB).json()
    events(client, long_job["id"], stop_after="progress")
    short = client.post("/api/jobs/simulate", json={"state": START, "terrain": SLOPE,
                                                    "steps": 20}).json()
    assert events(client, short["id"])[-1]["type"] == "succeeded"
    assert client.get(f"/api/jobs/{long_job['id']}").json()["status"] == "running"
    client.delete(f"/api/jobs/{long_job['id']}")


def test_the_time_limit_stops_a_job(client):
    job = client.post("/api/jobs/simulate", json={**LONG_JOB, "time_limit": 0.5}).json()
    assert job["time_limit"] == 0.5
    last = events(client, job["id"])[-1]
    assert last["type"] == "failed"
    info = last["job"]
    assert "ran longer than its time limit of 0.5 s" in info["message"]
    assert info["finished_at"] - info["started_at"] >= 0.5
    assert info["progress"]["done"] < 10_000


def test_limit_cycle_job_counts_return_map_evaluations(client):
    guess = {"convention": "drake", "x": [-0.22, 0.32, 1.09, 0.38]}
    job = client.post("/api/jobs/limit-cycle", json={"guess": guess, "terrain": SLOPE}).json()
    evs = events(client, job["id"])
    assert evs[-1]["type"] == "succeeded"
    assert evs[-1]["job"]["progress"]["unit"] == "evaluations"
    assert evs[-1]["job"]["result_status"] == "converged"
    body = client.get(f"/api/results/{evs[-1]['job']['result_id']}.json").json()
    assert body["period"] == pytest.approx(PASSIVE_PERIOD, abs=1e-6)


def test_infeasible_start_fails_the_job_with_gaitcores_sentence(client):
    job = client.post("/api/jobs/simulate", json={"state": {"q": [3.5, -3.0], "dq": [0, 0]}})
    last = events(client, job.json()["id"])[-1]
    assert last["type"] == "failed"
    assert "invalid input: q0[0] (stance-leg angle from the ground)" in last["job"]["message"]


def test_job_input_bounds(client):
    r = client.post("/api/jobs/simulate", json={**LONG, "time_limit": 1000})
    assert r.status_code == 422
    assert "time_limit must be ≤ the server's job time limit 120 s" in r.json()["message"]
    r = client.post("/api/jobs/simulate", json={**LONG, "steps": 10_001})
    assert r.status_code == 422 and "body.steps" in r.json()["message"]
    assert client.get("/api/jobs/limits").json()["time_limit"] == 120.0


@pytest.mark.parametrize(("method", "path"), [
    ("GET", "/api/jobs/nope"), ("DELETE", "/api/jobs/nope"), ("GET", "/api/jobs/nope/events")])
def test_unknown_job_is_404(client, method, path):
    r = client.request(method, path)
    assert r.status_code == 404 and "no job 'nope'" in r.json()["message"]


def test_active_jobs_are_bounded_and_finished_ones_forgotten():
    settings = app_settings(job_workers=1, max_active_jobs=2, max_retained_jobs=2)
    with make_client(settings) as c:
        running = [c.post("/api/jobs/simulate", json=LONG).json() for _ in range(2)]
        r = c.post("/api/jobs/simulate", json=LONG)
        assert r.status_code == 429 and "2 jobs are already queued or running" in \
            r.json()["message"]
        assert c.get(f"/api/jobs/{running[1]['id']}").json()["status"] == "queued"
        for job in running:
            c.delete(f"/api/jobs/{job['id']}")
        short = [c.post("/api/jobs/simulate", json={"state": START, "steps": 2}).json()
                 for _ in range(2)]
        for job in short:
            assert events(c, job["id"])[-1]["type"] == "succeeded"
        ids = {j["id"] for j in c.get("/api/jobs").json()}
        assert ids == {j["id"] for j in short}  # the two cancelled ones were dropped
        assert c.get(f"/api/jobs/{running[0]['id']}").status_code == 404
