"""POST /api/gaits/optimize: a job whose result is gaitcore.optimize_gait's, for any walker."""

from __future__ import annotations

import math

import numpy as np
import pytest

from gaitcore import CompassGait, GaitLimits, as_walker, optimize_gait, walker_preset
from tests.job_events import events

COMPASS = {"model": "goswami", "speed": 0.3, "step_length": 0.3,
           "limits": {"mu": 0.6, "min_clearance": None}}


def _run(client, body):
    r = client.post("/api/gaits/optimize", json=body)
    assert r.status_code == 202, r.text
    job = r.json()
    seen = events(client, job["id"])
    final = seen[-1]["job"]
    return job, seen, final


def _result(client, final):
    assert final["status"] == "succeeded", final["message"]
    r = client.get(f"/api/results/{final['result_id']}.json")
    assert r.status_code == 200
    return r.json()


@pytest.fixture(scope="module")
def compass_job(client):
    return _run(client, COMPASS)


def test_compass_gait_is_gaitcores(client, compass_job):
    """The job's gait is the one gaitcore finds for the same walker and request. Not
    bitwise: the worker runs BLAS on one thread, this process on several, so sums round
    differently; SLSQP stops at ftol 1e-9 of the (scaled) cost, so the costs agree to 1e-9
    relative and the coefficients to 1e-6 rad (≈ √ftol · 30, the search's flatness)."""
    job, _, final = compass_job
    assert job["kind"] == "gait_optimize"
    body = _result(client, final)
    direct = optimize_gait(walker_preset("goswami"), speed=0.3, step_length=0.3,
                           limits=GaitLimits(mu=0.6, min_clearance=None))
    assert body["status"] == direct.status.value == "optimal"
    assert math.isclose(body["cost"], direct.cost, rel_tol=1e-9)
    assert math.isclose(body["z_star"], direct.z_star, rel_tol=1e-6)
    assert math.isclose(body["speed"], direct.speed, rel_tol=1e-6)
    assert body["binding"] == list(direct.binding)
    assert np.allclose(body["constraint"]["coefficients"], direct.constraint.coefficients,
                       rtol=0, atol=1e-6)
    assert body["cost_unit"] == "N²·m·s" and body["request"]["speed"] == 0.3
    # The speed equality holds on the search's 61-point grid; the result is re-evaluated
    # on 1001 points, which moves the period by about 1e-5.
    assert math.isclose(body["speed"], 0.3, rel_tol=1e-4)


def test_progress_counts_iterations(compass_job):
    _, seen, final = compass_job
    types = [e["type"] for e in seen]
    assert types[0] == "queued" and "started" in types and types[-1] == "succeeded"
    progress = [e["job"]["progress"] for e in seen if e["type"] == "progress"]
    assert progress and all(p["unit"] == "iterations" for p in progress)
    done = [p["done"] for p in progress]
    assert done == sorted(done) and done[-1] >= 1
    assert final["result_status"] == "optimal"


def test_the_csv_holds_the_coefficients(client, compass_job):
    body = _result(client, compass_job[2])
    r = client.get(f"/api/results/{body['result_id']}.csv")
    assert r.status_code == 200
    lines = r.text.strip().splitlines()
    degree = body["constraint"]["degree"]
    assert lines[0] == ",".join(["output", *(f"alpha_{k}" for k in range(degree + 1))])
    row = [float(v) for v in lines[1].split(",")]
    assert row[1:] == body["constraint"]["coefficients"][0]


def test_compass_parameters_give_the_same_gait_as_the_preset(client, compass_job):
    """Goswami's parameters as a compass spec: the same walker, so the same optimum (both
    in worker processes: bitwise)."""
    preset = _result(client, compass_job[2])
    params = CompassGait.goswami().to_dict()
    _, _, final = _run(client, {**COMPASS, "model": {"kind": "compass", **params}})
    body = _result(client, final)
    assert body["cost"] == preset["cost"]
    assert body["constraint"] == preset["constraint"]


def test_no_gait_is_a_status_not_an_error(client):
    """5 m/s for the compass gait cannot meet its limits: the job succeeds, its result is
    'infeasible' with the constraints named, as gaitcore's own. (Which constraints are
    worst where an infeasible search stops depends on rounding: the worker's one-thread
    BLAS against this process's; so only the status and the form are compared.)"""
    body = {**COMPASS, "speed": 5.0, "step_length": None, "max_iter": 20}
    _, _, final = _run(client, body)
    result = _result(client, final)
    direct = optimize_gait(as_walker(CompassGait.goswami()), speed=5.0,
                           limits=GaitLimits(mu=0.6, min_clearance=None), max_iter=20)
    assert result["status"] == "infeasible" == direct.status.value
    assert result["reason"].startswith("cannot meet ") and direct.reason.startswith("cannot")
    assert result["constraint"] is None and result["speed"] is None
    assert result["violations"] and all(v > 0 for v in result["violations"].values())
    assert set(result["violations"]) <= set(result["reason"].replace(",", " ").split())


def test_cancel_stops_the_job(client):
    r = client.post("/api/gaits/optimize", json={"model": "rabbit", "speed": 0.75})
    assert r.status_code == 202
    job_id = r.json()["id"]
    events(client, job_id, stop_after="started")
    r = client.delete(f"/api/jobs/{job_id}")
    assert r.status_code == 200 and r.json()["status"] == "cancelled"


@pytest.mark.parametrize("body, loc", [
    ({"model": "robot"}, ["body", "model", "preset"]),
    ({"speed": -1.0}, ["body", "speed"]),
    ({"limits": {"margin": 0.5}}, ["body", "limits", "margin"]),
    ({"degree": 3}, ["body", "degree"]),
    ({"cost": "energy"}, ["body", "cost"]),
    ({"max_iter": 10_000}, ["body", "max_iter"]),
    ({"time_limit": 1e9}, ["body", "time_limit"]),
])
def test_bad_requests_are_422_naming_the_field(client, body, loc):
    r = client.post("/api/gaits/optimize", json=body)
    assert r.status_code == 422, r.text
    assert r.json()["detail"][0]["loc"] == loc


def test_walkers_that_cannot_have_a_gait_are_422_saying_why(client):
    links = {"kind": "links", "name": "pole", "links": [
        {"name": "pole", "parent": -1, "com": [0.5, 0.0], "mass": 1.0, "inertia": 0.1}],
        "points": {"hip": {"link": 0, "x": 1.0, "y": 0.0},
                   "swing_foot": {"link": 0, "x": 1.0, "y": 0.0}}}
    r = client.post("/api/gaits/optimize", json={"model": links})
    assert r.status_code == 422 and "no motors" in r.json()["message"]
    assert r.json()["detail"][0]["loc"] == ["body", "model"]
    r = client.post("/api/gaits/optimize",
                    json={"model": {"kind": "urdf", "urdf": "<robot name='r'/>"}})
    assert r.status_code == 422 and "urdf" in r.json()["message"]


CASES = {
    "rabbit": ({"speed": 0.75, "limits": {"mu": 0.6, "min_clearance": 0.1,
                                          "torque_limit": 150.0}},
               dict(speed=0.75), GaitLimits(mu=0.6, min_clearance=0.1, torque_limits=150.0)),
}
# Not the three-link walker at 0.5 m/s: its search ends optimal or infeasible depending on
# how BLAS rounds (one thread in a worker: infeasible; several here: optimal).


@pytest.mark.slow
@pytest.mark.parametrize("name", sorted(CASES))
def test_a_walker_with_more_links_gets_gaitcores_gait(client, name):
    """RABBIT (four motors): the job's optimum is gaitcore's (tolerances as for the compass
    gait: another process's BLAS rounding)."""
    body, kw, limits = CASES[name]
    _, _, final = _run(client, {"model": name, **body})
    result = _result(client, final)
    direct = optimize_gait(walker_preset(name), limits=limits, **kw)
    assert result["status"] == direct.status.value == "optimal"
    assert math.isclose(result["cost"], direct.cost, rel_tol=1e-6)
    assert math.isclose(result["speed"], kw["speed"], rel_tol=1e-4)
    assert result["binding"] == list(direct.binding)
    m = len(walker_preset(name).actuated)
    assert np.shape(result["constraint"]["coefficients"]) == (m, kw.get("degree", 5) + 1)
    assert np.allclose(result["constraint"]["coefficients"], direct.constraint.coefficients,
                       rtol=0, atol=1e-5)
