"""Planning for any walker over HTTP: a five-link RABBIT library built as a job, kept with
its walker across a restart, and its plans and executions against direct gaitcore calls;
a library used with another walker is a 422 naming the library's walker.

The library is small (one step length, three height changes, two shapes: 18 primitives),
but its optimal flat gait takes about a minute, and the test builds it twice (the server's
job, and gaitcore directly in this process, at the same time): the module is slow. The
two builds agree to the gait optimiser's convergence, not to the bit (the server's
workers run BLAS on one thread, this process on several: the sums round differently and
SLSQP stops ~1e-8 apart), so the library's contents are compared to 1e-5; plans and
executions are compared exactly with gaitcore's on the server's own library file (given
the library, planning and simulation are deterministic).
"""

import json
import math
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("fastapi")

from gaitcore import (
    Goal,
    PlanStart,
    PrimitiveLibrary,
    build_walker_library,
    execute,
    generate_terrain,
    plan,
)
from gaitcore.model.presets import walker_preset
from gaitcore.planning.library import describe_walker
from gaitcore.planning.walker_library import GaitLibrarySpec
from gaitcore.vhc.optimize import GaitLimits
from server.api.convert import csv_header, walker_columns
from server.api.schemas.library import GaitLibrarySpecBody, GaitLibrarySpecOut
from server.settings import Settings
from server.viz.viewer import stored_walk
from tests.job_events import events
from tests.server.conftest import TINY_LIBRARY, make_client
from tests.server.test_cli import cli

SCENARIOS = Path(__file__).resolve().parents[2] / "examples" / "scenarios"

pytestmark = pytest.mark.slow

WALKER_SPEC = {"step_lengths": [0.3], "height_changes": [-0.05, 0.0, 0.05],
               "shapes": [1.0, 1.5], "grid": 201}
SPEC = GaitLibrarySpec(step_lengths=(0.3,), height_changes=(-0.05, 0.0, 0.05),
                       shapes=(1.0, 1.5), grid=201, limits=GaitLimits())
#: A ±5 cm blocks course whose height changes are the library's (5 cm multiples). The
#: small library plans it where its blocks are level (its first 3.7 m): with one step
#: length it cannot yet step up or down 5 cm on any seeded course (no plan exists, which
#: the viability map proves), so a course with a plan is what the comparisons walk.
COURSE = {"generator": "random_blocks", "seed": 7, "length": 5.0,
          "height_change": [-0.05, 0.05], "height_step": 0.05, "max_height": 0.05}
GOAL = {"x": 1.5}
#: The owner of the library before and after the restart (built libraries are per owner).
CLIENT = "walker-planning-tests"
NAN_EQUAL = ("delta", "z_lo", "z_hi", "gamma_f", "psi_f", "theta0", "thetaf", "coefficients",
             "theta_table", "gamma_table", "psi_table", "torque_z", "torque_0", "kinetic_f",
             "potential_f", "foot_path", "touchdown_from")


def settings(data_dir) -> Settings:
    return Settings(viz_enabled=False, data_dir=str(data_dir), default_library=TINY_LIBRARY,
                    compute_workers=1, job_workers=1)


def course():
    return generate_terrain("random_blocks", **{k: v for k, v in COURSE.items()
                                                if k != "generator"})


@pytest.fixture(scope="module")
def data_dir(tmp_path_factory):
    return tmp_path_factory.mktemp("walker-data")


@pytest.fixture(scope="module")
def built(data_dir):
    """The job's events and final state, and the same library built by gaitcore here,
    while the server builds it; then the server stops."""
    with make_client(settings(data_dir)) as c:
        c.headers["x-client-id"] = CLIENT
        r = c.post("/api/libraries", json={"model": "rabbit", "walker_spec": WALKER_SPEC,
                                            "name": "rabbit, small"})
        assert r.status_code == 202, r.text
        direct = build_walker_library(walker_preset("rabbit"), SPEC, workers=1)
        evs = events(c, r.json()["id"])
        job = c.get(f"/api/jobs/{r.json()['id']}").json()
    return evs, job, direct


@pytest.fixture(scope="module")
def client(data_dir, built):
    """The server started again on the same data directory (a restart), the same owner."""
    with make_client(settings(data_dir)) as c:
        c.headers["x-client-id"] = CLIENT
        yield c


@pytest.fixture(scope="module")
def library_id(built):
    return built[1]["result_id"]


@pytest.fixture(scope="module")
def direct(built):
    """The same spec built by gaitcore in this process (independently)."""
    return built[2]


@pytest.fixture(scope="module")
def served(client, library_id):
    """The server's library, read from its file (with its walker checked)."""
    path = client.app.state.services.libraries.get(library_id).path
    return PrimitiveLibrary.load(path, walker=walker_preset("rabbit"))


#: Agreement of two builds of one library: the optimiser's convergence (module docstring;
#: the Bézier coefficients differ by ~3e-8 rad, the intervals by ~1e-7 relative).
BUILDS = dict(rtol=1e-5, atol=1e-6)
#: The same for a whole table, relative to its largest entry (torques near a zero
#: crossing differ by ~6e-6 N·m out of ~40).
SCALED = 1e-5


def assert_builds_agree(a: np.ndarray, b: np.ndarray, name: str) -> None:
    """Two builds' arrays: NaN and infinities at the same places, the rest within
    :data:`SCALED` of the array's largest magnitude."""
    a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    finite = np.isfinite(b)
    assert np.array_equal(finite, np.isfinite(a)), name
    assert np.array_equal(a[~finite], b[~finite], equal_nan=True), name
    if finite.any():
        scale = float(np.abs(b[finite]).max()) or 1.0
        assert float(np.abs(a[finite] - b[finite]).max()) <= SCALED * scale, name


def default_start(lib) -> PlanStart:
    """The API's default start: x = −0.9, the flat 0.3 m configuration, the middle of its
    periodic primitives' common interval."""
    c = lib.configuration_of(0.3, 0.0)
    k = np.flatnonzero((lib.start == c) & (lib.end == c) & lib.feasible)
    return PlanStart(-0.9, c, float(0.5 * (lib.z_lo[k].max() + lib.z_hi[k].min())))


def test_the_build_is_a_job_that_finds_the_gaits_then_the_primitives(built):
    evs, job, direct = built
    assert job["status"] == "succeeded", job
    assert job["kind"] == "library" and job["result_status"] == "built"
    units = [e["job"]["progress"]["unit"] for e in evs if e["type"] == "progress"]
    assert units[0] == "gaits" and units[-1] == "primitives"
    assert units == sorted(units)  # every gait before any primitive ("g" < "p")
    done = [e["job"]["progress"]["done"] for e in evs
            if e["type"] == "progress" and e["job"]["progress"]["unit"] == "primitives"]
    assert done == sorted(done) and done[-1] == len(direct) == 3 * 3 * 2


def test_the_library_survives_a_restart_listed_with_its_walker(client, library_id, direct):
    listed = {lib["id"]: lib for lib in client.get("/api/libraries").json()}
    info = listed[library_id]
    assert info["name"] == "rabbit, small" and info["origin"] == "job"
    assert info["walker"]["preset"] == "rabbit" and info["walker"]["links"] == 5
    assert info["model"] is None and info["spec"]["kind"] == "walker"
    assert info["spec"]["step_lengths"] == [0.3] and info["spec"]["shapes"] == [1.0, 1.5]
    assert info["size"] == len(direct) and info["feasible"] == int(direct.feasible.sum())
    assert info["configurations"] == direct.configurations.tolist()
    np.testing.assert_allclose(info["delta"], direct.delta, **BUILDS)
    # The form is the Walkers tab's: the description of the rabbit preset.
    rabbit = next(d for d in client.get("/api/walkers").json() if d["preset"] == "rabbit")
    assert info["walker"]["form"] == rabbit["form"]
    assert listed["default"]["walker"]["preset"] == "heavy_hip"
    detail = client.get(f"/api/libraries/{library_id}").json()["primitives"]
    np.testing.assert_allclose([np.nan if v is None else v for v in detail["z_lo"]],
                               direct.z_lo, **BUILDS)


def test_the_servers_file_is_gaitcores_library_with_its_walker(served, direct):
    for name in PrimitiveLibrary._ARRAYS:
        a, b = getattr(served, name), getattr(direct, name)
        if name in NAN_EQUAL:
            assert_builds_agree(a, b, name)
        else:
            assert np.array_equal(a, b), name
    assert np.array_equal(served.outputs, direct.outputs) and served.spec == direct.spec
    with pytest.raises(ValueError, match="made for walker 'rabbit'"):
        served.check_walker(walker_preset("three_link"))


def test_a_rabbit_plan_over_blocks_is_gaitcores(client, library_id, served):
    body = {"library": library_id, "model": "rabbit", "terrain": COURSE, "goal": GOAL,
            "planner": "best_first_viability"}
    r = client.post("/api/plan", json=body)
    assert r.status_code == 200, r.text
    got = r.json()
    p = plan(served, course(), default_start(served), Goal(x=GOAL["x"]),
             planner="best_first_viability")
    assert got["status"] == p.status.value == "success", got["message"]
    assert got["primitives"] == p.primitives.tolist()
    assert got["footholds"] == p.footholds.tolist()
    assert got["z_plus"] == p.z_plus.tolist() and got["z_minus"] == p.z_minus.tolist()
    assert got["energy"] == p.energy.tolist() and got["step_times"] == p.step_times.tolist()
    assert got["entry_interval"] == [None if math.isinf(v) else v for v in p.entry_interval]
    assert got["footholds"][-1][0] >= GOAL["x"] - 1e-9
    # Without a model, the library's own walker plans: the same plan.
    same = client.post("/api/plan", json={k: v for k, v in body.items() if k != "model"})
    assert same.json()["primitives"] == got["primitives"]


def test_a_rabbit_execution_walks_like_gaitcore_and_is_a_walk_of_five_links(client, library_id,
                                                                           served):
    body = {"library": library_id, "model": "rabbit", "terrain": COURSE, "goal": GOAL,
            "planner": "best_first_viability", "horizon": 4}
    r = client.post("/api/plan/execute", json=body)
    assert r.status_code == 202, r.text
    evs = events(client, r.json()["id"])
    job = client.get(f"/api/jobs/{r.json()['id']}").json()
    assert job["status"] == "succeeded", job
    got = client.get(f"/api/results/{job['result_id']}.json").json()
    run = execute(served, course(), default_start(served), Goal(x=GOAL["x"]),
                  planner="best_first_viability", horizon=4, walker=walker_preset("rabbit"))
    assert got["status"] == run.status.value == "success", got["message"]
    assert got["footholds"] == run.footholds.tolist()
    assert [s["simulated_theta_dot"] for s in got["steps"]] == [
        s.simulated_theta_dot for s in run.steps]
    assert got["max_speed_error"] == run.max_speed_error
    done = [e["job"]["progress"]["done"] for e in evs if e["type"] == "progress"]
    assert done == list(range(1, len(got["steps"]) + 1))
    # Every step lands where it was planned (the HZD controller tracks the closed form).
    for s in got["steps"]:
        assert s["foothold"] == pytest.approx(s["planned_foothold"], abs=1e-6)
    walk = stored_walk(client.app.state.services.store.get(job["result_id"]))
    assert describe_walker(walk.model) == describe_walker(walker_preset("rabbit"))
    assert np.array_equal(walk.simulation.q, run.simulation.q)  # (N, 5)
    assert np.array_equal(walk.simulation.t, run.simulation.t)
    assert np.array_equal(walk.footholds, run.footholds)
    again = client.app.state.services.store.walk(job["result_id"])  # read from disk
    assert describe_walker(again.model) == describe_walker(walk.model)
    assert np.array_equal(again.simulation.q, run.simulation.q)
    header = client.get(f"/api/results/{job['result_id']}.csv").text.split("\n", 1)[0]
    # A walk's table, as a simulation's: joints by name, then every motor's torque.
    assert header == ",".join(csv_header(walker_columns(walk.model)))
    names = header.split(",")
    assert sum(c.startswith("q_") for c in names) == 5
    assert sum(c.startswith("u_") for c in names) == len(walk.model.actuated) == 4
    torques = np.asarray(run.simulation.torques)
    assert torques.shape == (run.simulation.t.size, 4)  # the joined walk keeps them all


@pytest.mark.parametrize("endpoint", ["/api/plan", "/api/plan/execute"])
def test_a_library_with_another_walker_is_422_naming_the_librarys(client, library_id,
                                                                  endpoint):
    r = client.post(endpoint, json={"library": library_id, "model": "heavy_hip",
                                    "goal": {"steps": 2}})
    assert r.status_code == 422, r.text
    message = r.json()["message"]
    assert message.startswith("body.model: library") and "belongs to walker 'rabbit'" in message
    assert "made for walker 'rabbit'" in message and "not for walker 'compass'" in message
    r = client.post(endpoint, json={"model": "rabbit", "goal": {"steps": 2}})
    assert r.status_code == 422
    assert "library 'default' belongs to walker 'heavy_hip'" in r.json()["message"]


@pytest.mark.parametrize(("body", "field", "text"), [
    ({"model": "rabbit", "spec": {"grid": 101}}, "body",
     "this walker's library takes walker_spec"),
    ({"model": "heavy_hip", "walker_spec": {}}, "body", "a compass gait's takes spec"),
    ({"model": "rabbit", "walker_spec": {"grid": 50}}, "body.walker_spec.grid",
     "greater than or equal to 51"),
    ({"model": "rabbit", "walker_spec": {"step_lengths": [0.4, 0.3]}}, "body.walker_spec",
     "strictly increasing"),
    ({"model": "rabbit", "walker_spec": {"step_lengths": [0.3] * 9}},
     "body.walker_spec.step_lengths", "at most 8 items"),
    ({"model": {"kind": "links", "links": [
        {"name": "a", "parent": -1, "com": [0.5, 0.0], "mass": 1.0, "inertia": 0.1},
        {"name": "b", "parent": 0, "com": [0.5, 0.0], "mass": 1.0, "inertia": 0.1,
         "joint": [1.0, 0.0], "actuated": True}],
      "points": {"hip": {"link": 0, "x": 1.0, "y": 0.0},
                 "swing_foot": {"link": 1, "x": 1.0, "y": 0.0}}}}, "body.model",
     "no mirror data"),
    ({"model": "walker9"}, "body.model", "Input should be 'seed', 'goswami'"),
    ({"model": "rabbit", "walker_spec": {"shapes": [[1.0, 1.5]]}}, "body.walker_spec",
     "shapes[0]: a torso lean lies in [-1.0, 1.0] rad"),
    ({"model": "rabbit", "walker_spec": {"shapes": [[1.0, 0.1, 0.2]]}},
     "body.walker_spec.shapes", "at most 2 items"),
    ({"model": "rabbit", "walker_spec": {"elevation": 5}}, "body.walker_spec",
     "at most 9, got 10"),
    ({"model": "rabbit", "walker_spec": {"smooth_ends": ["end", "end"]}}, "body.walker_spec",
     "once each"),
    ({"model": "rabbit", "walker_spec": {"smooth_ends": ["start", "end"]}}, "body.walker_spec",
     "raise elevation"),
    ({"model": "rabbit", "walker_spec": {"smooth_ends": ["middle"]}},
     "body.walker_spec.smooth_ends", "'start' or 'end'"),
    ({"model": "rabbit", "walker_spec": {"stance_rate": 1.0}}, "body.walker_spec.stance_rate",
     "less than 1"),
    ({"model": "rabbit", "walker_spec": {"hip_drop": -0.1}}, "body.walker_spec.hip_drop",
     "greater than or equal to 0"),
])
def test_bad_walker_library_requests_are_422(client, body, field, text):
    r = client.post("/api/libraries", json=body)
    assert r.status_code == 422, r.text
    assert r.json()["message"].startswith(field) and text in r.json()["message"]


def test_the_rough_ground_library_is_a_request_body():
    """A REST user can ask for the rough-ground library of the benchmark: torso leans as
    (bend, lean) shapes, the hip lowered with a lower foothold, the stance shin kept
    turning forward, primitives raised to degree 9 and smooth at the impacts. The body
    builds exactly gaitcore's spec, and the spec's summary reads back as the listing's."""
    body = {"step_lengths": [0.2, 0.25, 0.3, 0.35, 0.4],
            "shapes": [[1.0, -0.3], [1.0, -0.15], [1.0, 0.0], [1.0, 0.15]],
            "hip_drop": 1.0, "torque_limit": 150.0,
            "limits": {"mu": 0.6, "min_clearance": 0.1, "torque_limit": 150.0},
            "stance_rate": 0.05, "elevation": 4, "smooth_ends": ["start", "end"]}
    spec = GaitLibrarySpecBody.model_validate(body).build()
    assert spec == GaitLibrarySpec(
        step_lengths=(0.2, 0.25, 0.3, 0.35, 0.4),
        shapes=((1.0, -0.3), (1.0, -0.15), (1.0, 0.0), (1.0, 0.15)), hip_drop=1.0,
        torque_limit=150.0, limits=GaitLimits(mu=0.6, min_clearance=0.1, torque_limits=150.0),
        stance_rate=0.05, elevation=4, smooth_ends=("start", "end"))
    out = GaitLibrarySpecOut.model_validate(spec.to_dict())
    assert out.shapes == [(1.0, -0.3), (1.0, -0.15), (1.0, 0.0), (1.0, 0.15)]
    assert (out.hip_drop, out.stance_rate, out.elevation, out.smooth_ends) == (
        1.0, 0.05, 4, ["start", "end"])
    # The default body is gaitcore's default spec, and its summary has the defaults.
    assert GaitLibrarySpecBody().build() == GaitLibrarySpec()
    plain = GaitLibrarySpecOut.model_validate(GaitLibrarySpec().to_dict())
    assert (plain.stance_rate, plain.elevation, plain.smooth_ends) == (None, 0, [])


# -- the command line --------------------------------------------------------------------
def test_the_cli_plans_and_executes_the_rabbit_scenario_as_the_api_does(client, library_id,
                                                                       served, tmp_path):
    """``gait-explorer plan`` with the scenario file (a POST /api/plan body) and the
    library's file answers the API's result for the same body."""
    scenario = json.loads((SCENARIOS / "rabbit_plan.json").read_text())
    path = served.save(tmp_path / "rabbit.npz")
    out = cli("plan", "--scenario", SCENARIOS / "rabbit_plan.json", "--library", path,
              "-o", tmp_path / "plan.json")
    assert out.returncode == 0, out.stderr
    body = json.loads((tmp_path / "plan.json").read_text())
    api = client.post("/api/plan", json={**{k: v for k, v in scenario.items() if k != "kind"},
                                         "library": library_id}).json()
    assert body["status"] == api["status"] == "success"
    for key in ("primitives", "footholds", "z_plus", "z_minus", "energy", "start"):
        assert body[key] == api[key], key
    out = cli("plan", "--scenario", SCENARIOS / "rabbit_plan.json", "--library", path,
              "--execute", "-o", tmp_path / "run.json")
    assert out.returncode == 0, out.stderr
    run = json.loads((tmp_path / "run.json").read_text())
    assert run["ok"] and run["footholds"][-1][0] >= scenario["goal"]["x"] - 1e-9
    assert run["max_speed_error"] < 1e-6


def test_the_cli_refuses_a_library_of_another_walker(direct, tmp_path):
    path = direct.save(tmp_path / "rabbit.npz")
    scenario = json.loads((SCENARIOS / "rabbit_plan.json").read_text())
    (tmp_path / "s.json").write_text(json.dumps({**scenario, "model": "heavy_hip"}))
    out = cli("plan", "--scenario", tmp_path / "s.json", "--library", path)
    assert out.returncode != 0
    assert "model" in out.stderr and "made for walker 'rabbit'" in out.stderr, out.stderr
