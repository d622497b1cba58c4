"""Planning over HTTP: libraries, plans and executions against direct gaitcore calls.

The server's default library is a small spec (Settings.default_library) cached in a
temporary data directory; the test builds the same library with gaitcore itself, so
every comparison is between two independent builds (planning is deterministic: the
same library, terrain, start and goal give the same plan, to the bit).
"""

import json
import os

import numpy as np
import pytest

pytest.importorskip("fastapi")

from gaitcore import (
    PLANNERS,
    Blocks,
    Goal,
    LibrarySpec,
    PlanStart,
    build_library,
    execute,
    generate_terrain,
    plan,
)
from server.settings import Settings
from server.state.libraries import cache_name
from server.viz.viewer import DISABLED, stored_walk
from tests.job_events import events
from tests.planning_fixtures import PLANNING_MODEL, start_speed
from tests.server.conftest import make_client

SPEC = LibrarySpec(step_lengths=(0.25, 0.3, 0.35, 0.4), height_changes=(-0.025, 0.0, 0.025),
                   grid=301)
COURSE = {"generator": "random_blocks", "seed": 1, "length": 5.0,
          "height_change": [-0.025, 0.025], "height_step": 0.025, "max_height": 0.025}
SMALL = {"step_lengths": [0.3, 0.35], "height_changes": [0.0], "shapes": [[-0.6, -0.45]],
         "grid": 101}


def settings(data_dir, **kw) -> Settings:
    return Settings(viz_enabled=False, data_dir=str(data_dir), default_library=SPEC,
                    compute_workers=1, job_workers=1, max_libraries=1, **kw)


@pytest.fixture(scope="module")
def data_dir(tmp_path_factory):
    return tmp_path_factory.mktemp("data")


@pytest.fixture(scope="module")
def client(data_dir):
    with make_client(settings(data_dir)) as c:
        yield c


@pytest.fixture(scope="module")
def library():
    return build_library(PLANNING_MODEL, SPEC, workers=1)


def course():
    return generate_terrain("random_blocks", **{k: v for k, v in COURSE.items()
                                                if k != "generator"})


def benchmark_start(lib) -> PlanStart:
    return PlanStart(-0.9, lib.configuration_of(0.3, 0.0), start_speed(lib, 0.3))


def wait_job(client, job_id):
    evs = events(client, job_id)
    assert [e["seq"] for e in evs] == list(range(1, len(evs) + 1))
    return evs, client.get(f"/api/jobs/{job_id}").json()


# -- libraries ---------------------------------------------------------------------------
def test_the_default_library_is_the_spec_built_by_gaitcore(client, library, data_dir):
    (info,) = client.get("/api/libraries").json()
    assert info["id"] == "default" and info["origin"] == "default"
    assert info["size"] == len(library) == 576
    assert info["feasible"] == int(library.feasible.sum())
    assert info["model"] == PLANNING_MODEL.to_dict()
    assert info["configurations"] == library.configurations.tolist()
    assert info["delta"] == library.delta.tolist()
    assert info["spec"]["grid"] == 301 and len(info["spec"]["shapes"]) == 4
    assert info["walker"]["preset"] == "heavy_hip" and info["walker"]["links"] == 2
    assert (data_dir / cache_name(PLANNING_MODEL, SPEC)).is_file()


def test_a_later_start_reads_the_cached_library_and_another_spec_builds_its_own(data_dir):
    path = data_dir / cache_name(PLANNING_MODEL, SPEC)
    before = os.stat(path).st_mtime_ns
    with make_client(settings(data_dir)) as c:
        assert c.get("/api/libraries").json()[0]["origin"] == "cache"
    assert os.stat(path).st_mtime_ns == before
    other = LibrarySpec(step_lengths=(0.3,), height_changes=(0.0,), shapes=((0.0, 0.0),),
                        grid=101)
    with make_client(Settings(**{**settings(data_dir).__dict__,
                                           "default_library": other})) as c:
        info = c.get("/api/libraries").json()[0]
        assert info["origin"] == "default" and info["size"] == 1
    assert (data_dir / cache_name(PLANNING_MODEL, other)).is_file()


def test_library_detail_pages_the_primitive_arrays(client, library):
    r = client.get("/api/libraries/default", params={"offset": 100, "limit": 7})
    assert r.status_code == 200, r.text
    p = r.json()["primitives"]
    assert (p["offset"], p["total"]) == (100, len(library))
    s = slice(100, 107)
    assert p["start"] == library.start[s].tolist() and p["end"] == library.end[s].tolist()
    assert p["z_lo"] == library.z_lo[s].tolist() and p["z_hi"] == library.z_hi[s].tolist()
    assert p["upper_limit"] == library.upper_limit[s].tolist()
    assert client.get("/api/libraries/default", params={"limit": 5001}).status_code == 422
    r = client.get("/api/libraries/nope")
    assert r.status_code == 404 and "no library 'nope'" in r.json()["message"]


def test_building_a_library_reports_progress_in_order_and_lists_it(client):
    r = client.post("/api/libraries", json={"model": "heavy_hip", "spec": SMALL,
                                            "name": "two lengths"})
    assert r.status_code == 202, r.text
    evs, job = wait_job(client, r.json()["id"])
    kinds = [e["type"] for e in evs]
    assert kinds[:2] == ["queued", "started"] and kinds[-1] == "succeeded"
    done = [e["job"]["progress"]["done"] for e in evs if e["type"] == "progress"]
    assert done == sorted(done) and done[-1] == 4
    assert all(e["job"]["progress"]["unit"] == "primitives" for e in evs[2:])
    assert job["kind"] == "library" and job["result_status"] == "built"
    lib_id = job["result_id"]
    listed = {i["id"]: i for i in client.get("/api/libraries").json()}
    assert listed[lib_id]["name"] == "two lengths" and listed[lib_id]["size"] == 4
    direct = build_library(PLANNING_MODEL, SMALL_SPEC, workers=1)
    assert listed[lib_id]["feasible"] == int(direct.feasible.sum())
    stored = client.get(f"/api/results/{lib_id}.json").json()
    assert stored["id"] == lib_id and stored["configurations"] == [[0.3, 0.0], [0.35, 0.0]]
    p = client.post("/api/plan", json={"library": lib_id, "goal": {"steps": 3}}).json()
    assert p["library"] == lib_id and p["status"] == "success"


SMALL_SPEC = LibrarySpec(step_lengths=(0.3, 0.35), height_changes=(0.0,),
                         shapes=((-0.6, -0.45),), grid=101)


def test_built_libraries_are_bounded_and_the_oldest_goes(client):
    ids = []
    for _ in range(2):
        job = client.post("/api/libraries", json={"spec": SMALL}).json()
        ids.append(wait_job(client, job["id"])[1]["result_id"])
    listed = [i["id"] for i in client.get("/api/libraries").json()]
    assert listed == ["default", ids[1]]  # max_libraries = 1; the default stays
    r = client.post("/api/plan", json={"library": ids[0], "goal": {"steps": 3}})
    assert r.status_code == 404


def test_cancelling_a_library_build_stops_it_and_keeps_nothing(client):
    before = client.get("/api/libraries").json()
    big = {"step_lengths": [0.2 + 0.025 * i for i in range(8)],
           "height_changes": [-0.035 + 0.01 * i for i in range(8)], "grid": 2001}
    job = client.post("/api/libraries", json={"spec": big}).json()
    with client.stream("GET", f"/api/jobs/{job['id']}/events") as stream:
        for line in stream.iter_lines():
            if line.startswith("data:") and json.loads(line[5:])["type"] == "progress":
                break
    r = client.delete(f"/api/jobs/{job['id']}")
    assert r.status_code == 200 and r.json()["status"] == "cancelled"
    assert r.json()["result_id"] is None and r.json()["progress"]["total"] == 64 * 64 * 4
    services = client.app.state.services
    path = services.libraries.new_path(services.jobs.get(job["id"]).result_id)
    assert not path.exists() and not list(path.parent.glob(path.name + ".*"))
    assert client.get("/api/libraries").json() == before


@pytest.mark.parametrize(("spec", "field", "text"), [
    ({"step_lengths": [0.1 * i for i in range(1, 10)],
      "height_changes": [-0.04 + 0.01 * i for i in range(8)]}, "body.spec",
     "at most 64 configurations (step_lengths × height_changes), got 72"),
    ({"shapes": [[0.0, 0.0]] * 9}, "body.spec.shapes", "at most 8 items"),
    ({"grid": 50}, "body.spec.grid", "greater than or equal to 51"),
    ({"grid": 2002}, "body.spec.grid", "less than or equal to 2001"),
    ({"step_lengths": [0.3, 2.0]}, "body.spec", "beyond the reach of legs of length 1.0 m"),
    ({"step_lengths": [0.4, 0.3]}, "body.spec", "strictly increasing"),
])
def test_bad_library_specs_are_422_naming_the_field(client, spec, field, text):
    r = client.post("/api/libraries", json={"spec": spec})
    assert r.status_code == 422, r.text
    assert r.json()["message"].startswith(field) and text in r.json()["message"]


# -- plans -------------------------------------------------------------------------------
def test_planners_and_costs_are_gaitcores(client):
    body = client.get("/api/plan/planners").json()
    assert [p["name"] for p in body["planners"]] == list(PLANNERS)
    assert [c["name"] for c in body["costs"]] == ["steps", "time", "effort"]
    assert all(p["description"] for p in body["planners"] + body["costs"])


@pytest.mark.parametrize("planner", ["greedy", "best_first_energy", "best_first_viability"])
def test_a_plan_is_gaitcores_plan_for_the_same_inputs(client, library, planner):
    r = client.post("/api/plan", json={"terrain": COURSE, "goal": {"x": 3.0},
                                       "planner": planner, "cost": "time"})
    assert r.status_code == 200, r.text
    body = r.json()
    p = plan(library, course(), benchmark_start(library), Goal(x=3.0), planner=planner,
             cost="time")
    assert body["status"] == p.status.value == "success" and body["message"] == p.message
    assert body["primitives"] == p.primitives.tolist()
    assert body["footholds"] == p.footholds.tolist()
    assert body["z_plus"] == p.z_plus.tolist() and body["z_minus"] == p.z_minus.tolist()
    assert body["energy"] == p.energy.tolist() and body["step_times"] == p.step_times.tolist()
    assert body["cost"] == p.cost and body["nodes_expanded"] == p.nodes_expanded
    assert body["entry_interval"] == list(p.entry_interval)
    ks = p.primitives
    assert body["intervals"] == np.column_stack([library.z_lo[ks], library.z_hi[ks]]).tolist()
    assert body["configurations"] == library.configurations[library.end[ks]].tolist()
    assert body["shapes"] == library.shape[ks].tolist()
    assert body["start"] == {"x": -0.9, "configuration": int(library.configuration_of(0.3, 0)),
                             "step_length": 0.3, "height_change": 0.0,
                             "z": start_speed(library, 0.3)}
    # Every entry speed lies in its step's interval (the plan is feasible as reported).
    assert all(lo <= z <= hi for z, (lo, hi) in zip(body["z_plus"], body["intervals"],
                                                     strict=True))
    rows = client.get(f"/api/results/{body['result_id']}.csv").text.strip().split("\n")
    assert rows[0].startswith("step,primitive,start_configuration,end_configuration")
    assert len(rows) == 1 + len(ks)
    last = dict(zip(rows[0].split(","), map(float, rows[-1].split(",")), strict=True))
    assert [last["foothold_x"], last["foothold_y"]] == p.footholds[-1].tolist()


def test_the_start_by_index_and_speed_is_the_default_start(client):
    default = client.post("/api/plan", json={"goal": {"steps": 5}}).json()
    s = default["start"]
    same = client.post("/api/plan", json={"goal": {"steps": 5}, "start": {
        "x": -0.9, "configuration": s["configuration"], "z": s["z"]}}).json()
    assert same["primitives"] == default["primitives"] and same["start"] == s


def test_the_librarys_own_walker_plans_as_no_walker_does_and_another_is_422(client):
    body = {"terrain": COURSE, "goal": {"x": 3.0}}
    plain = client.post("/api/plan", json=body).json()
    for model in ("heavy_hip", {"kind": "compass", **PLANNING_MODEL.to_dict()},
                  PLANNING_MODEL.to_dict()):
        r = client.post("/api/plan", json={**body, "model": model})
        assert r.status_code == 200, r.text
        same = r.json()
        assert {k: v for k, v in same.items() if k not in ("result_id", "wall_time")} == {
            k: v for k, v in plain.items() if k not in ("result_id", "wall_time")}
    for endpoint in ("/api/plan", "/api/plan/execute"):
        r = client.post(endpoint, json={**body, "model": "goswami"})
        assert r.status_code == 422, r.text
        message = r.json()["message"]
        assert message.startswith("body.model: library 'default' belongs to walker "
                                  "'heavy_hip'"), message
        assert "made for walker 'compass' (2 links, 50 kg)" in message


def test_no_plan_is_a_result_not_an_error(client, library):
    wall = {"kind": "blocks", "edges": [-5.0, 0.0, 10.0], "heights": [0.0, 0.3]}
    r = client.post("/api/plan", json={"terrain": wall, "goal": {"x": 2.0}})
    assert r.status_code == 200, r.text
    p = plan(library, Blocks([-5.0, 0.0, 10.0], [0.0, 0.3]), benchmark_start(library),
             Goal(x=2.0))
    assert r.json()["status"] == p.status.value == "no_plan"
    assert r.json()["primitives"] == [] and r.json()["entry_interval"] == [None, None]
    assert r.json()["footholds"] == [[-0.9, 0.0]]


@pytest.mark.parametrize(("body", "field", "text"), [
    ({"planner": "dijkstra"}, "body.planner", "'greedy', 'best_first'"),
    ({"cost": "money"}, "body.cost", "'steps', 'time' or 'effort'"),
    ({"max_nodes": 200_001}, "body.max_nodes", "less than or equal to 200000"),
    ({"time_limit": 10.5}, "body.time_limit", "less than or equal to 10"),
    ({"goal": {}}, "body.goal", "goal needs an x to reach or a number of steps"),
    ({"goal": {"steps": 1001}}, "body.goal.steps", "less than or equal to 1000"),
    ({"rules": {"edge_margin": 1.0}}, "body.rules.edge_margin", "less than or equal to 0.5"),
    ({"start": {"configuration": 1, "step_length": 0.3}}, "body.start",
     "configuration or step_length/height_change, not both"),
    ({"start": {"configuration": 12}}, "body", "start.configuration must be an index in "
                                               "[0, 11]"),
    ({"start": {"step_length": 0.33}}, "body", "no configuration with step_length 0.33 m"),
    ({"library": "../etc"}, "body.library", "should match pattern"),
    ({"terrain": {"kind": "blocks", "edges": [0, 1], "heights": [0, 1]}}, "body.terrain",
     "heights"),
    ({"extra": 1}, "body.extra", "Extra inputs are not permitted"),
])
def test_bad_plan_requests_are_422_naming_the_field(client, body, field, text):
    r = client.post("/api/plan", json={"goal": {"x": 1.0}, **body})
    assert r.status_code == 422, r.text
    message = r.json()["message"]
    assert message.startswith(field) and text in message, message


def test_nan_and_unknown_library_and_oversize(client):
    r = client.post("/api/plan", content=b'{"goal": {"x": NaN}}',
                    headers={"content-type": "application/json"})
    assert r.status_code == 422 and r.json()["message"].startswith("body.goal.x")
    r = client.post("/api/plan", json={"library": "nope", "goal": {"x": 1.0}})
    assert r.status_code == 404 and "no library 'nope'" in r.json()["message"]
    r = client.post("/api/plan", content=b"[" + b"0," * (1 << 20) + b"0]",
                    headers={"content-type": "application/json"})
    assert r.status_code == 413


def test_the_servers_plan_time_limit_bounds_the_request(data_dir):
    with make_client(settings(data_dir, plan_time_limit=0.5)) as c:
        r = c.post("/api/plan", json={"goal": {"x": 1.0}, "time_limit": 1.0})
        assert r.status_code == 422
        assert "time_limit must be ≤ the server's plan time limit 0.5 s" in r.json()["message"]


# -- execution ---------------------------------------------------------------------------
EXECUTE = {"terrain": COURSE, "goal": {"x": 3.0}, "planner": "best_first_viability",
           "horizon": 5}


def test_execution_job_walks_the_plan_like_gaitcore_and_plays_in_the_view(client, library):
    r = client.post("/api/plan/execute", json=EXECUTE)
    assert r.status_code == 202, r.text
    evs, job = wait_job(client, r.json()["id"])
    assert job["status"] == "succeeded" and job["kind"] == "plan_execute"
    done = [e["job"]["progress"]["done"] for e in evs if e["type"] == "progress"]
    body = client.get(f"/api/results/{job['result_id']}.json").json()
    assert done == list(range(1, len(body["steps"]) + 1))  # one event per executed step
    run = execute(library, course(), benchmark_start(library), Goal(x=3.0),
                  planner="best_first_viability", horizon=5)
    assert body["status"] == run.status.value == "success" == job["result_status"]
    assert body["footholds"] == run.footholds.tolist()
    assert [s["simulated_theta_dot"] for s in body["steps"]] == [
        s.simulated_theta_dot for s in run.steps]
    # The closed form predicted every impact speed the simulation produced (≈1e-11).
    assert body["max_speed_error"] == run.max_speed_error < 1e-6
    for s in body["steps"]:
        assert s["foothold"] == pytest.approx(s["planned_foothold"], abs=1e-6)
    walk = stored_walk(client.app.state.services.store.get(job["result_id"]))
    assert np.array_equal(walk.simulation.t, run.simulation.t)
    assert np.array_equal(walk.simulation.q, run.simulation.q)
    assert np.array_equal(walk.footholds, run.footholds)
    assert walk.model == PLANNING_MODEL and walk.simulation.status == "success"
    r = client.post("/api/viz/show", json={"result_id": job["result_id"]})
    assert r.status_code == 409 and r.json()["message"] == DISABLED


def test_a_plan_is_not_a_walk_for_the_view(client):
    p = client.post("/api/plan", json={"goal": {"steps": 2}}).json()
    r = client.post("/api/viz/show", json={"result_id": p["result_id"]})
    assert r.status_code == 422 and "POST /api/plan/execute" in r.json()["message"]


def test_cancelling_an_execution(client):
    long = {"goal": {"steps": 1000}, "max_steps": 1000, "horizon": 1}
    job = client.post("/api/plan/execute", json=long).json()
    with client.stream("GET", f"/api/jobs/{job['id']}/events") as stream:
        for line in stream.iter_lines():
            if line.startswith("data:") and json.loads(line[5:])["type"] == "progress":
                break
    r = client.delete(f"/api/jobs/{job['id']}")
    assert r.json()["status"] == "cancelled" and r.json()["result_id"] is None


@pytest.mark.parametrize(("body", "field", "text"), [
    ({"terrain_noise": 0.01}, "body.terrain_noise", "terrain noise needs Blocks"),
    ({"max_steps": 2001}, "body.max_steps", "less than or equal to 2000"),
    ({"velocity_noise": -0.1}, "body.velocity_noise", "greater than or equal to 0"),
    ({"job_time_limit": 1e5}, "body.job_time_limit", "less than or equal to 86400"),
    ({"library": "nope"}, "no library", "no library"),
])
def test_bad_execute_requests(client, body, field, text):
    r = client.post("/api/plan/execute", json={"goal": {"x": 1.0}, **body})
    assert r.status_code in (404, 422), r.text
    assert r.json()["message"].startswith(field) and text in r.json()["message"]


def test_a_library_stored_before_libraries_named_their_walker_is_the_compass_gaits(client):
    """A row whose summary has no walker (stored by an older server) holds a compass gait's
    parameters: it is listed with that walker, and planning checks it."""
    import shutil
    import time

    from server.api.access import owner_of

    me = {"x-client-id": "older-library-owner"}
    services = client.app.state.services
    default = services.libraries.get("default")
    old = {k: v for k, v in default.summary.items() if k != "walker"}
    shutil.copyfile(default.path, services.libraries.new_path("older"))
    services.libraries.add("older", "from an older server", old, time.time(),
                           owner_of(me["x-client-id"]))
    listed = {i["id"]: i for i in client.get("/api/libraries", headers=me).json()}
    assert listed["older"]["walker"] == listed["default"]["walker"]
    assert listed["older"]["walker"]["preset"] == "heavy_hip"
    r = client.post("/api/plan", headers=me, json={"library": "older", "model": "rabbit",
                                                   "goal": {"steps": 2}})
    assert r.status_code == 422
    assert "library 'older' belongs to walker 'heavy_hip'" in r.json()["message"]
