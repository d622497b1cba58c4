"""Analysis jobs over HTTP: bifurcation diagram, basin, shape sweep against gaitcore.

Each success is compared with a direct gaitcore call on the same small input; the work is
deterministic and each grid case is independent of how the work is split (blocks of a
basin, rows of a shape sweep), so the numbers agree to the bit. The downloads (JSON and
CSV) are read back and compared with the same numbers.
"""

import csv
import io
import json
import math

import numpy as np
import pytest

from tests.reference import PASSIVE_FIXED_POINT

pytest.importorskip("fastapi")

from gaitcore import (
    CompassGait,
    LibrarySpec,
    Slope,
    basin_of_attraction,
    bifurcation_diagram,
    build_library,
    find_limit_cycle,
    from_drake,
    shape_interval_widths,
)
from server.compute.tasks.analysis import basin_chunks, run_basin, run_shape_sweep
from tests.job_events import events
from tests.server.conftest import app_settings, make_client

MODEL = CompassGait.goswami()
PASSIVE = list(PASSIVE_FIXED_POINT)


@pytest.fixture(scope="module")
def client(tmp_path_factory):
    settings = app_settings(viz_enabled=False, compute_workers=1, job_workers=2, max_active_jobs=4,
                        job_time_limit=120.0, data_dir=str(tmp_path_factory.mktemp("data")),
                        default_library=LibrarySpec(step_lengths=(0.3,), height_changes=(0.0,),
                                                    shapes=((0.0, 0.0),), grid=101))
    with make_client(settings) as c:
        yield c


def run_job(client, path, body):
    """Submit, follow to the end; (events, final job, stored JSON or None)."""
    r = client.post(path, json=body)
    assert r.status_code == 202, r.text
    evs = events(client, r.json()["id"])
    assert [e["seq"] for e in evs] == list(range(1, len(evs) + 1))
    job = evs[-1]["job"]
    result = (client.get(f"/api/results/{job['result_id']}.json").json()
              if job["status"] == "succeeded" else None)
    return evs, job, result


def progress_of(evs, unit, total):
    """The ``done`` counts of the progress events: in order, from 0 to ``total``."""
    done = [e["job"]["progress"]["done"] for e in evs if e["type"] == "progress"]
    assert all(e["job"]["progress"]["unit"] == unit for e in evs if e["type"] == "progress")
    assert done == sorted(done) and done[0] == 0 and done[-1] == total, done
    assert [e["type"] for e in evs][:2] == ["queued", "started"]
    return done


def csv_rows(client, result_id, kind):
    r = client.get(f"/api/results/{result_id}.csv")
    assert r.status_code == 200 and r.headers["content-type"].startswith("text/csv")
    assert f'filename="{kind}-{result_id}.csv"' in r.headers["content-disposition"]
    return [{k: float(v) for k, v in row.items()} for row in csv.DictReader(io.StringIO(r.text))]


def nan_to_none(a) -> list:
    return [[None if math.isnan(v) else v for v in row] for row in np.asarray(a, float).tolist()]


# -- successes against gaitcore -----------------------------------------------------------
def test_bifurcation_job_is_gaitcores_diagram(client):
    slopes = [0.07, 0.079]
    evs, job, body = run_job(client, "/api/analysis/bifurcation", {
        "slopes": {"start": slopes[0], "stop": slopes[1], "num": 2}, "transient": 40,
        "record": 4})
    assert job["status"] == "succeeded" and job["kind"] == "bifurcation", job["message"]
    progress_of(evs, "slopes", 2)
    cycle = find_limit_cycle(MODEL, *from_drake(PASSIVE), terrain=Slope(slopes[0]))
    diagram = bifurcation_diagram(MODEL, np.array(slopes), cycle.q, cycle.dq, transient=40,
                                  record=4, tol=1e-4)
    assert body["start"]["source"] == "limit_cycle" and body["start"]["q"] == cycle.q.tolist()
    assert body["periods"] == [p.tolist() for p in diagram.periods]
    assert body["angles"] == [a.tolist() for a in diagram.angles]
    assert body["walk_status"] == diagram.status.tolist() == ["steps_done"] * 2
    # Below the first flip (≈ 0.0766 rad) the gait has one period, above it two.
    assert body["branches"] == diagram.branches.tolist() == [1, 2]
    rows = csv_rows(client, job["result_id"], "bifurcation")
    assert [(r["slope_index"], r["k"]) for r in rows] == [(0, 0), (1, 0), (1, 1)]
    assert [r["period"] for r in rows] == [*diagram.periods[0], *diagram.periods[1]]
    assert [r["angle"] for r in rows] == [*diagram.angles[0], *diagram.angles[1]]


def _first_progress(client, job_id, unit):
    """Follow the job's events until one reports some work done; that progress."""
    with client.stream("GET", f"/api/jobs/{job_id}/events") as stream:
        for line in stream.iter_lines():
            if line.startswith("data:"):
                job = json.loads(line[len("data:"):])["job"]
                p = job["progress"]
                if p and p["unit"] == unit and p["done"] > 0:
                    return p
                assert job["status"] in ("queued", "running"), job
    raise AssertionError("the job ended without reporting progress")


def test_a_cancelled_basin_keeps_the_rows_it_walked(client):
    """A cancel during the walk keeps the finished batches: the job ends cancelled with a
    partial result whose walked rows are gaitcore's basin on those rows, to the bit, and
    the rest marked not walked; the batches cover the slice in turn."""
    n1 = n2 = 64
    r = client.post("/api/analysis/basin", json={
        "slope": 0.0525, "dq1": {"start": -0.6, "stop": 0.6, "num": n1},
        "dq2": {"start": -2.0, "stop": 2.0, "num": n2}, "steps": 24, "tol": 1e-2})
    assert r.status_code == 202, r.text
    job_id = r.json()["id"]
    first = _first_progress(client, job_id, "states")
    assert 0 < first["done"] < n1 * n2
    job = client.delete(f"/api/jobs/{job_id}").json()
    assert job["status"] == "cancelled" and job["partial"] is True, job
    assert job["result_id"] and job["message"].startswith("cancelled by request; kept: partial")
    body = client.get(f"/api/results/{job['result_id']}.json").json()
    assert body["status"] == "cancelled" and body["partial"]
    walked = np.array(body["walked_rows"])
    assert 0 < walked.sum() < n1 and walked.sum() * n2 >= first["done"]
    assert np.flatnonzero(walked).max() > n1 // 2  # spread over the slice, not its top rows
    status = np.array(body["walk_status"])
    assert (status[~walked] == "not_walked").all() and (status[walked] != "not_walked").all()
    cycle = find_limit_cycle(MODEL, *from_drake(PASSIVE), terrain=Slope(0.0525))
    o1, o2 = np.linspace(-0.6, 0.6, n1), np.linspace(-2.0, 2.0, n2)
    rows = np.flatnonzero(walked)[:3]
    basin = basin_of_attraction(MODEL, cycle, 0.0525, cycle.dq[0] + o1[rows],
                                cycle.dq[1] + o2, steps=24, tol=1e-2, workers=1)
    assert np.array(body["converged"])[rows].tolist() == basin.converged.tolist()
    assert status[rows].tolist() == basin.status.tolist()
    assert np.array(body["steps_taken"])[rows].tolist() == basin.steps_taken.tolist()
    table = csv_rows(client, job["result_id"], "basin")
    assert len(table) == walked.sum() * n2
    assert {int(t["i"]) for t in table} == set(np.flatnonzero(walked).tolist())


def test_the_basin_task_stops_between_batches_with_what_it_walked():
    """The task itself, without a race: a cancel flag that turns true after two batches
    gives exactly those two batches' rows, the rest not walked, status cancelled."""
    n1, n2 = 12, 40  # 480 states: several batches of about BASIN_BLOCK_STATES
    chunks = basin_chunks(n1, n2)
    assert len(chunks) >= 3 and sorted(np.concatenate(chunks).tolist()) == list(range(n1))
    asked = []
    out = run_basin(MODEL, 0.0525, *from_drake(PASSIVE), np.linspace(-0.6, 0.6, n1),
                    np.linspace(-2.0, 2.0, n2), {"steps": 8, "tol": 1e-2}, "r",
                    cancel=lambda: asked.append(1) or len(asked) > 2)
    assert out.summary["status"] == "cancelled" and out.summary["partial"]
    body = json.loads(out.json)
    walked = sorted(np.concatenate(chunks[:2]).tolist())
    assert np.flatnonzero(body["walked_rows"]).tolist() == walked
    status = np.array(body["walk_status"])
    assert (np.delete(status, walked, axis=0) == "not_walked").all()
    assert body["message"].startswith(f"partial: {len(walked) * n2} of {n1 * n2} states")
    assert out.table.shape[0] == len(walked) * n2


def test_the_shape_sweep_task_stops_between_rows_with_what_it_analysed():
    """A cancel flag that turns true after the first row keeps that row, gaitcore's to the
    bit; the other rows are "cancelled", not failures."""
    o1, o2 = np.array([-0.1, 0.0, 0.1]), np.array([-0.1, 0.1])
    options = {"step_length": 0.3, "height_change": 0.0, "slope_end": -1.5, "u_max": None,
               "mu": None}
    asked = []
    out = run_shape_sweep(MODEL, o1, o2, options, "r",
                          cancel=lambda: asked.append(1) or len(asked) > 1)
    assert out.summary == {"status": "cancelled", "partial": True,
                           "message": out.summary["message"]}
    assert out.summary["message"].startswith("partial: 2 of 6 shapes reached before the cancel")
    assert "failed" not in out.summary["message"]
    body = json.loads(out.json)
    assert body["status"] == "cancelled" and body["ok"][1:] == [[False, False]] * 2
    assert body["errors"][1:] == [["cancelled", "cancelled"]] * 2
    first = shape_interval_widths(MODEL, o1[:1], o2, workers=1, **options)
    assert body["ok"][0] == first.ok[0].tolist()
    assert body["width"][0] == nan_to_none(first.values["width"])[0]
    # The analysed row names its curves; the rows a cancel left have none.
    assert all(c is not None for c in body["constraints"][0])
    assert body["constraints"][1:] == [[None, None]] * 2


def test_basin_job_is_gaitcores_basin(client):
    o1, o2 = np.linspace(-0.6, 0.6, 5), np.linspace(-2.0, 2.0, 5)
    evs, job, body = run_job(client, "/api/analysis/basin", {
        "slope": 0.0525, "dq1": {"start": -0.6, "stop": 0.6, "num": 5},
        "dq2": {"start": -2.0, "stop": 2.0, "num": 5}, "steps": 8, "tol": 1e-2})
    assert job["status"] == "succeeded" and job["kind"] == "basin", job["message"]
    progress_of(evs, "states", 25)
    cycle = find_limit_cycle(MODEL, *from_drake(PASSIVE), terrain=Slope(0.0525))
    basin = basin_of_attraction(MODEL, cycle, 0.0525, cycle.dq[0] + o1, cycle.dq[1] + o2,
                                steps=8, tol=1e-2, workers=1)
    assert body["cycle"]["q"] == cycle.q.tolist() and body["cycle"]["stable"]
    assert body["dq1"] == basin.dq1.tolist() and body["dq2_offsets"] == o2.tolist()
    assert body["converged"] == basin.converged.tolist()
    assert body["walk_status"] == basin.status.tolist()
    assert body["steps_taken"] == basin.steps_taken.tolist()
    assert body["distance"] == nan_to_none(basin.distance)
    assert body["converged"][2][2]  # the fixed point itself
    assert 0 < body["fraction"] == basin.fraction < 1
    rows = csv_rows(client, job["result_id"], "basin")
    assert len(rows) == 25
    grid = {(int(r["i"]), int(r["j"])): r for r in rows}
    for (i, j), r in grid.items():
        assert r["dq1"] == basin.dq1[i] and r["dq2_offset"] == o2[j]
        assert bool(r["converged"]) == basin.converged[i, j]
        assert r["steps_taken"] == basin.steps_taken[i, j]
        d = basin.distance[i, j]
        assert (math.isnan(r["distance"]) and math.isnan(d)) or r["distance"] == d


def test_shape_sweep_job_is_gaitcores_sweep(client):
    o1, o2 = np.array([-0.6, -0.3, 0.0]), np.array([-0.45, 0.0])
    evs, job, body = run_job(client, "/api/analysis/shape-sweep", {
        "model": "goswami", "offset1": {"start": -0.6, "stop": 0.0, "num": 3},
        "offset2": {"start": -0.45, "stop": 0.0, "num": 2}, "step_length": 0.3})
    assert job["status"] == "succeeded" and job["kind"] == "shape_sweep", job["message"]
    progress_of(evs, "shapes", 6)
    res = shape_interval_widths(MODEL, o1, o2, step_length=0.3, workers=1)
    assert body["offset1"] == o1.tolist() and body["offset2"] == o2.tolist()
    assert body["width"] == nan_to_none(res.values["width"])
    assert body["z_lo"] == nan_to_none(res.values["z_lo"])
    assert body["feasible"] == res.values["feasible"].astype(bool).tolist()
    assert all(all(row) for row in body["ok"]) and res.ok.all()
    # Every width is the interval's own extent, and 0 exactly where it is empty.
    for lo, hi, w, f in zip(np.ravel(body["z_lo"]), np.ravel(body["z_hi"]),
                            np.ravel(body["width"]), np.ravel(body["feasible"]), strict=True):
        assert (w == hi - lo >= 0) if f else w == 0.0
    a, b = np.unravel_index(np.argmax(res.values["width"]), res.shape)
    assert body["widest"] == [o1[a], o2[b]]
    rows = csv_rows(client, job["result_id"], "shape_sweep")
    assert [r["width"] for r in rows] == res.values["width"].ravel().tolist()
    assert [(r["offset1"], r["offset2"]) for r in rows] == [(x, y) for x in o1 for y in o2]


def test_each_shape_cell_names_the_constraint_it_analysed(client):
    o1, o2 = np.array([-0.6, 0.0]), np.array([-0.45, 0.0])
    _, job, body = run_job(client, "/api/analysis/shape-sweep", {
        "model": "goswami", "offset1": {"start": -0.6, "stop": 0.0, "num": 2},
        "offset2": {"start": -0.45, "stop": 0.0, "num": 2}, "step_length": 0.3})
    assert job["status"] == "succeeded", job["message"]
    cells = body["constraints"]
    for i, a in enumerate(o1):
        for j, b in enumerate(o2):
            # The library's own primitive of that one shape: the same curve, to the bit.
            lib = build_library(MODEL, LibrarySpec(step_lengths=(0.3,), height_changes=(0.0,),
                                                   shapes=((a, b),)), workers=1)
            assert cells[i][j] == {"kind": "bezier", "coefficients": lib.coefficients[0].tolist(),
                                   "theta0": float(lib.theta0[0]), "thetaf": float(lib.thetaf[0])}
    # The shapes share one straight-line draft: cells differ by their offsets in ϑ_2, ϑ_3
    # only (1e-12 rad: one addition each), and every curve starts and ends alike.
    c = {(i, j): np.array(cells[i][j]["coefficients"]) for i in range(2) for j in range(2)}
    d = c[1, 1] - c[0, 0]
    np.testing.assert_allclose(d[2:4], [o1[1] - o1[0], o2[1] - o2[0]], atol=1e-12)
    np.testing.assert_allclose(np.delete(d, [2, 3]), 0.0, atol=1e-12)
    # A cell's spec is accepted as a constraint as it is.
    r = client.post("/api/constraints/evaluate", json={"constraint": cells[0][1], "num": 3})
    assert r.status_code == 200, r.text


# -- failures -----------------------------------------------------------------------------
@pytest.mark.parametrize(("path", "body", "field", "text"), [
    ("bifurcation", {"slopes": {"start": 0.0, "stop": 0.08, "num": 5}}, "body.slopes.start",
     "greater than 0"),
    ("bifurcation", {"slopes": {"start": 0.06, "stop": 0.08, "num": 202}}, "body.slopes.num",
     "less than or equal to 201"),
    ("bifurcation", {"slopes": {"start": 0.06, "stop": 0.06, "num": 3}}, "body.slopes",
     "needs stop ≠ start"),
    ("bifurcation", {"transient": 2001}, "body.transient", "less than or equal to 2000"),
    ("bifurcation", {"record": 1}, "body.record", "greater than or equal to 2"),
    ("bifurcation", {"slopes": {"start": 0.06, "stop": 0.08, "num": 201}, "transient": 100},
     "body.record", "201 × 116 = 23316 steps is more than the cap of 20000"),
    ("bifurcation", {"settle": 1}, "body.settle", "valid boolean"),
    ("basin", {"dq1": {"start": -1, "stop": 1, "num": 102}}, "body.dq1.num",
     "less than or equal to 101"),
    ("basin", {"dq1": {"start": -1, "stop": 1, "num": 64},
               "dq2": {"start": -1, "stop": 1, "num": 65}}, "body.dq2",
     "64 × 65 = 4160 grid points is more than the cap of 4096"),
    ("basin", {"dq1": {"start": -1, "stop": 1, "num": 64},
               "dq2": {"start": -1, "stop": 1, "num": 64}, "steps": 25}, "body.steps",
     "4096 × 25 = 102400 is more than the cap of 100000"),
    ("basin", {"steps": 101}, "body.steps", "less than or equal to 100"),
    ("basin", {"slope": 0.8}, "body.slope", "less than 0.785"),
    ("basin", {"dq2": {"start": -30, "stop": 1, "num": 3}}, "body.dq2.start",
     "greater than or equal to -20"),
    ("basin", {"guess": {"q": [1.3, -2.6]}}, "body.guess.seed.dq", "Field required"),
    ("shape-sweep", {"offset1": {"start": -4, "stop": 0, "num": 3}}, "body.offset1.start",
     "greater than or equal to -3"),
    ("shape-sweep", {"offset2": {"start": -1, "stop": 0, "num": 0}}, "body.offset2.num",
     "greater than or equal to 1"),
    ("shape-sweep", {"step_length": 1.9, "height_change": 1.0}, "body.step_length",
     "beyond the reach of legs of length 1.0 m"),
    ("shape-sweep", {"u_max": -1.0}, "body.u_max", "greater than 0"),
    ("shape-sweep", {"time_limit": 500}, "body.time_limit",
     "time_limit must be ≤ the server's job time limit 120 s"),
    ("shape-sweep", {"extra": 1}, "body.extra", "Extra inputs are not permitted"),
])
def test_bad_requests_are_422_naming_the_field(client, path, body, field, text):
    r = client.post(f"/api/analysis/{path}", json=body)
    assert r.status_code == 422, r.text
    message = r.json()["message"]
    assert message.startswith(field) and text in message, message


@pytest.mark.parametrize(("path", "raw", "field"), [
    ("basin", b'{"slope": NaN}', "body.slope"),
    ("basin", b'{"dq1": {"start": -Infinity, "stop": 1, "num": 3}}', "body.dq1.start"),
    ("bifurcation", b'{"tol": NaN}', "body.tol"),
    ("shape-sweep", b'{"step_length": Infinity}', "body.step_length"),
])
def test_nan_and_infinity_are_422_naming_the_field(client, path, raw, field):
    r = client.post(f"/api/analysis/{path}", content=raw,
                    headers={"content-type": "application/json"})
    assert r.status_code == 422, r.text
    assert r.json()["message"].startswith(field), r.json()["message"]


def test_no_limit_cycle_from_the_guess_fails_the_basin_job_with_the_reason(client):
    _, job, body = run_job(client, "/api/analysis/basin", {
        "guess": {"convention": "drake", "x": [0.0, 0.0, 0.0, 0.0]}})
    assert job["status"] == "failed" and body is None and job["result_id"] is None
    assert job["message"].startswith("invalid input: no limit cycle was found from the guess "
                                     "on the 0.0525 rad slope (step_failed:"), job["message"]


def test_an_impossible_start_fails_the_bifurcation_job_with_gaitcores_sentence(client):
    _, job, _ = run_job(client, "/api/analysis/bifurcation", {
        "start": {"q": [3.5, -3.0], "dq": [0.0, 0.0]}, "settle": False,
        "slopes": {"start": 0.05, "stop": 0.06, "num": 2}, "transient": 2})
    assert job["status"] == "failed"
    assert "invalid input: q0[0] (stance-leg angle from the ground)" in job["message"]


def test_cancel_stops_a_running_basin(client):
    big = {"dq1": {"start": -0.6, "stop": 0.6, "num": 64},
           "dq2": {"start": -2.0, "stop": 2.0, "num": 64}, "steps": 24}
    job = client.post("/api/analysis/basin", json=big).json()
    seen = events(client, job["id"], stop_after="progress")
    p = seen[-1]["job"]["progress"]  # the cycle is found; no block has finished
    assert (p["unit"], p["done"], p["total"]) == ("states", 0, 4096)
    r = client.delete(f"/api/jobs/{job['id']}")
    assert r.status_code == 200 and r.json()["status"] == "cancelled"
    # It stops at the end of the batch it is walking: what it walked is kept, marked
    # partial (test_a_cancelled_basin_keeps_the_rows_it_walked), never the whole grid.
    if r.json()["result_id"] is not None:
        assert r.json()["partial"]
        kept = client.get(f"/api/results/{r.json()['result_id']}.json").json()
        assert kept["partial"] and 0 < sum(kept["walked_rows"]) < 64
    assert events(client, job["id"])[-1]["type"] == "cancelled"
    # The pool's worker (kept, or replaced when it was killed) runs the next job.
    _, after, _ = run_job(client, "/api/analysis/shape-sweep", {
        "offset1": {"start": 0, "stop": 0, "num": 1}, "offset2": {"start": 0, "stop": 0,
                                                                  "num": 1}})
    assert after["status"] == "succeeded"
