"""POST /api/simulate for every walker against direct gaitcore.simulate calls.

The API runs the same code as the direct call (the same walker, controller and options
into ``gaitcore.simulate``), so its states are the direct call's to the bit: ``==`` on
floats is the test. RABBIT walks under a joint PD law and under the HZD controller of
its optimal gait, posted back exactly as ``POST /api/gaits/optimize`` returns it.
"""

from __future__ import annotations

import csv
import io
import json
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("fastapi")

from gaitcore import (
    CompassGait,
    HZDController,
    JointPD,
    as_walker,
    from_compass_constraint,
    hzd_gait,
    on_constraint_state,
    simulate,
    walker_preset,
)
from gaitcore.model.presets import rabbit_urdf_path
from gaitcore.vhc.gait_design import feet_apart, standing_configuration
from server.api.schemas.walker import build_walker, walker_form
from tests.server.conftest import app_settings, make_client
from tests.server.rabbit_gait import rabbit_gait as optimal_rabbit_gait

RABBIT_URDF = Path(rabbit_urdf_path()).read_text(encoding="utf-8")
GAINS = {"kp": 2500.0, "kd": 100.0}


@pytest.fixture(scope="module")
def client():
    """An app whose requests may take long: a walker's first walk in a fresh worker
    compiles its kernels (the results, not their speed, are under test here)."""
    with make_client(app_settings(compute_workers=1, job_workers=1,
                                  request_time_limit=600.0)) as c:
        yield c


@pytest.fixture(scope="module")
def rabbit_gait():
    """RABBIT's optimal gait: the core's constraint and the optimiser's JSON of it."""
    return optimal_rabbit_gait()


def stride(walker):
    """A post-impact-like start: feet 0.3 m apart, the stance leg rotating forward."""
    q = feet_apart(walker, 0.3, standing_configuration(walker))
    return q, np.zeros(walker.n)


def assert_same_walk(body, sim):
    """Every state of the response is the direct simulation's, to the bit."""
    assert body["status"] == sim.status.value and body["message"] == sim.message
    tr = body["trajectory"]
    assert tr["t"] == sim.t.tolist() and tr["q"] == sim.q.tolist()
    assert tr["dq"] == sim.dq.tolist() and tr["energy"] == sim.energy.tolist()
    assert tr["torque"] == sim.torque.tolist()
    assert body["final"]["q"] == sim.q_final.tolist()
    assert body["final"]["dq"] == sim.dq_final.tolist()
    assert [s["q_post"] for s in body["steps"]] == [s.q_post.tolist() for s in sim.steps]
    assert [s["dq_post"] for s in body["steps"]] == [s.dq_post.tolist() for s in sim.steps]


SPECS = {
    "three_link": "three_link",
    "rabbit": "rabbit",
    "links": walker_form(walker_preset("three_link")).model_dump(mode="json"),
    "urdf": {"kind": "urdf", "urdf": RABBIT_URDF},
}


@pytest.mark.parametrize("name", list(SPECS))
def test_a_passive_walker_walks_as_gaitcore_simulates_it(client, name):
    spec = SPECS[name]
    from server.api.schemas.simulate import SimulateRequest

    walker = build_walker(SimulateRequest.model_validate({"model": spec, "state": {
        "q": [0.0], "dq": [0.0]}}).model)
    q0, dq0 = stride(walker)
    r = client.post("/api/simulate", json={"model": spec, "steps": 3, "state": {
        "q": q0.tolist(), "dq": dq0.tolist()}})
    assert r.status_code == 200, r.text
    body = r.json()
    assert_same_walk(body, simulate(walker, q0, dq0, steps=3))
    # Labels for plots and the links form to draw it by.
    assert body["walker"]["name"] == walker.name
    assert body["walker"]["joints"] == [k.joint_name or k.name for k in walker.links]
    assert len(body["walker"]["motors"]) == len(walker.actuated)
    assert body["model"]["kind"] == "links" and len(body["model"]["links"]) == walker.n
    assert body["final"]["drake_state"] is None
    assert all(len(u) == len(walker.actuated) for u in body["trajectory"]["u"])


@pytest.mark.parametrize("name", ["goswami", "heavy_hip", "seed"])
def test_a_compass_preset_walks_its_closed_forms_and_answers_as_before(client, name):
    q0, dq0 = np.array([1.8, -3.6]), np.array([0.4, -2.4])
    r = client.post("/api/simulate", json={"model": name, "steps": 2, "state": {
        "q": q0.tolist(), "dq": dq0.tolist()}})
    assert r.status_code == 200, r.text
    body = r.json()
    assert_same_walk(body, simulate(getattr(CompassGait, name)(), q0, dq0, steps=2))
    # The compass response has exactly its former fields: the new ones are absent.
    assert set(body) == {"result_id", "status", "message", "ok", "model", "terrain", "steps",
                         "final", "trajectory", "request"}
    assert "u" not in body["trajectory"] and "theta_start" not in body["steps"][0]
    assert len(body["final"]["drake_state"]) == 4 and "kind" not in body["model"]


def test_rabbit_under_joint_pd(client):
    rabbit = walker_preset("rabbit")
    q0, dq0 = stride(rabbit)
    target = [float(q0[j]) for j in rabbit.actuated]
    pd = {"kind": "joint_pd", "target": target, "kp": [200.0, 200.0, 150.0, 150.0],
          "kd": 20.0, "u_max": 150.0}
    r = client.post("/api/simulate", json={"model": "rabbit", "steps": 2, "controller": pd,
                                           "state": {"q": q0.tolist(), "dq": dq0.tolist()}})
    assert r.status_code == 200, r.text
    law = JointPD(tuple(target), (200.0, 200.0, 150.0, 150.0), 20.0, 150.0)
    sim = simulate(rabbit, q0, dq0, steps=2, controller=law)
    body = r.json()
    assert_same_walk(body, sim)
    assert body["trajectory"]["u"] == sim.torques.tolist()
    assert max(abs(v) for u in body["trajectory"]["u"] for v in u) <= 150.0  # saturated
    # target left out: the initial posture's joints, the same walk.
    pd.pop("target")
    again = client.post("/api/simulate", json={"model": "rabbit", "steps": 2, "controller": pd,
                                               "state": {"q": q0.tolist(),
                                                         "dq": dq0.tolist()}}).json()
    assert again["trajectory"]["q"] == body["trajectory"]["q"]


def test_rabbit_walks_its_optimal_gait_under_hzd(client, rabbit_gait):
    gait, constraint = rabbit_gait
    rabbit = walker_preset("rabbit")
    r = client.post("/api/simulate", json={
        "model": "rabbit", "steps": 4, "start": {"on_constraint": True},
        "controller": {"kind": "hzd", "constraint": constraint, **GAINS}})
    assert r.status_code == 200, r.text
    body = r.json()
    vc = gait.constraint
    q0, dq0 = on_constraint_state(rabbit, vc, vc)
    sim = simulate(rabbit, q0, dq0, steps=4, controller=HZDController(rabbit, vc, **GAINS))
    assert_same_walk(body, sim)
    assert body["ok"] and body["trajectory"]["u"] == sim.torques.tolist()
    # Started on the orbit of an impact-invariant gait, the walk stays on it: every step
    # starts at θ⁺ with θ̇⁺² = Z*, the periodic speed (integrator at rtol 1e-10 over four
    # steps: 1e-6 relative holds with margin), and y stays at round-off (1e-6 rad).
    for s in body["steps"]:
        assert s["theta_start"] == pytest.approx(vc.theta_plus, abs=1e-6)
        assert s["theta_dot_start"] ** 2 == pytest.approx(gait.z_star, rel=1e-6)
    assert np.max(np.abs(body["trajectory"]["outputs"])) < 1e-6
    assert len(body["trajectory"]["outputs"][0]) == len(rabbit.actuated)
    # The ground reaction resolved on the terrain, per sample (gaitcore's, here flat:
    # F_n = F_y, F_t = F_x, the ratio |F_t| / F_n where the ground pushes).
    tr = body["trajectory"]
    fx, fy = np.array(tr["ground_reaction"]).T
    assert tr["normal_force"] == fy.tolist() and tr["tangential_force"] == fx.tolist()
    ratio = np.array([np.nan if v is None else v for v in tr["friction_ratio"]])
    np.testing.assert_allclose(ratio[fy > 0], np.abs(fx / fy)[fy > 0], rtol=1e-15)


def test_a_compass_gait_under_hzd_is_its_two_link_walker(client):
    """The compass gait's 'flat' gait as outputs (gaitcore.from_compass_constraint): the
    hzd controller walks the compass's two-link walker, in the same coordinates."""
    vc = from_compass_constraint(hzd_gait("flat").constraint)
    spec = {"H0": vc.H0.tolist(), "c": vc.c.tolist(), "theta_plus": vc.theta_plus,
            "theta_minus": vc.theta_minus, "degree": vc.degree,
            "coefficients": vc.coefficients.tolist()}
    r = client.post("/api/simulate", json={"model": "goswami", "steps": 3,
                                           "start": {"on_constraint": True},
                                           "controller": {"kind": "hzd", "constraint": spec,
                                                          **GAINS}})
    assert r.status_code == 200, r.text
    walker = as_walker(CompassGait.goswami())
    q0, dq0 = on_constraint_state(walker, vc, vc)
    sim = simulate(walker, q0, dq0, steps=3, controller=HZDController(walker, vc, **GAINS))
    body = r.json()
    assert_same_walk(body, sim)
    assert body["ok"] and len(body["final"]["drake_state"]) == 4
    assert [s["theta_start"] for s in body["steps"]] == [
        float(vc.phase(s.q_start)) for s in sim.steps]


def test_a_rabbit_walk_is_stored_with_its_joints_columns(client, rabbit_gait):
    _, constraint = rabbit_gait
    r = client.post("/api/simulate", json={
        "model": "rabbit", "steps": 2, "start": {"on_constraint": True},
        "controller": {"kind": "hzd", "constraint": constraint, **GAINS}})
    body = r.json()
    rid = body["result_id"]
    assert client.get(f"/api/results/{rid}.json").content == r.content
    rows = list(csv.DictReader(io.StringIO(client.get(f"/api/results/{rid}.csv").text)))
    joints, motors = body["walker"]["joints"], body["walker"]["motors"]
    assert list(rows[0]) == ["t [s]", "step", *(f"q_{j} [rad]" for j in joints),
                             *(f"dq_{j} [rad/s]" for j in joints),
                             *(f"u_{m} [N·m]" for m in motors), "energy [J]",
                             "stance_foot_x [m]", "stance_foot_y [m]", "hip_x [m]",
                             "hip_y [m]", "swing_foot_x [m]", "swing_foot_y [m]"]
    tr = body["trajectory"]
    assert [[float(row[f"q_{j} [rad]"]) for j in joints] for row in rows] == tr["q"]
    assert [[float(row[f"u_{m} [N·m]"]) for m in motors] for row in rows] == tr["u"]
    # The hip column is gaitcore's kinematics of the sample.
    hip = walker_preset("rabbit").points_world(np.array(tr["q"]), ("hip",),
                                               np.array(tr["stance_foot"]))[:, 0, :]
    assert [float(row["hip_x [m]"]) for row in rows] == hip[:, 0].tolist()


def _message(r):
    assert r.status_code == 422, r.text
    return r.json()["message"]


def test_a_state_of_the_wrong_length_names_state_q_and_the_walkers_n(client):
    m = _message(client.post("/api/simulate", json={
        "model": "rabbit", "state": {"q": [1.8, -3.6], "dq": [0.4, -2.4]}}))
    assert "state.q" in m and "5" in m and "'rabbit'" in m, m
    m = _message(client.post("/api/simulate", json={
        "model": "goswami", "state": {"q": [1.8, -3.6, 0.0], "dq": [0.4, -2.4, 0.0]}}))
    assert "state.q must have 2 numbers" in m, m
    m = _message(client.post("/api/simulate", json={
        "model": "rabbit", "state": {"q": [0.0] * 5, "dq": [0.0] * 4}}))
    assert "state.dq" in m, m


def test_compass_only_inputs_for_rabbit_are_422s_saying_why(client):
    m = _message(client.post("/api/simulate", json={
        "model": "rabbit", "state": {"convention": "drake", "x": [0.0, 0.0, 0.4, -2.0]}}))
    assert "drake" in m and "compass gait's only" in m, m
    q0, dq0 = stride(walker_preset("rabbit"))
    m = _message(client.post("/api/simulate", json={
        "model": "rabbit", "state": {"q": q0.tolist(), "dq": dq0.tolist()},
        "controller": {"kind": "vhc", "constraint": {"kind": "gait", "name": "flat"}}}))
    assert "'vhc'" in m and "'hzd'" in m, m
    m = _message(client.post("/api/simulate", json={
        "model": "rabbit", "state": {"q": q0.tolist(), "dq": dq0.tolist()},
        "controller": {"kind": "joint_pd", "kp": [1.0, 2.0]}}))
    assert "controller" in m and "4" in m, m


def test_outputs_that_do_not_fit_the_walker_are_422s_naming_the_field(client, rabbit_gait):
    _, constraint = rabbit_gait
    vc = from_compass_constraint(hzd_gait("flat").constraint)
    compass = {"H0": vc.H0.tolist(), "c": vc.c.tolist(), "theta_plus": vc.theta_plus,
               "theta_minus": vc.theta_minus, "degree": vc.degree,
               "coefficients": vc.coefficients.tolist()}
    start = {"on_constraint": True}
    m = _message(client.post("/api/simulate", json={
        "model": "rabbit", "start": start, "controller": {"kind": "hzd",
                                                          "constraint": compass}}))
    assert "controller.constraint" in m and "4 outputs on 5 coordinates" in m, m
    bad = {**constraint, "degree": constraint["degree"] + 1}
    m = _message(client.post("/api/simulate", json={
        "model": "rabbit", "start": start, "controller": {"kind": "hzd", "constraint": bad}}))
    assert "degree + 1" in m, m
    bad = {**constraint, "c": constraint["c"][:-1]}
    m = _message(client.post("/api/simulate", json={
        "model": "rabbit", "start": start, "controller": {"kind": "hzd", "constraint": bad}}))
    assert "len(c)" in m, m
    m = _message(client.post("/api/simulate", json={
        "model": "rabbit", "start": start, "controller": {"kind": "hzd",
                                                          "constraint": constraint,
                                                          "u_max": [1.0, 2.0]}}))
    assert "controller" in m and "u_max" in m, m
    m = _message(client.post("/api/simulate", json={"model": "rabbit", "start": start}))
    assert "'vhc' or 'hzd'" in m, m


def test_nan_anywhere_is_a_422(client, rabbit_gait):
    _, constraint = rabbit_gait
    text = json.dumps({"model": "rabbit", "state": {"q": [0.0] * 5, "dq": [0.0] * 5}})
    r = client.post("/api/simulate", content=text.replace("0.0]", "NaN]", 1),
                    headers={"content-type": "application/json"})
    assert r.status_code == 422 and "state" in r.json()["message"], r.text
    bad = json.dumps({"model": "rabbit", "start": {"on_constraint": True},
                      "controller": {"kind": "hzd", "constraint": {**constraint,
                                                                   "theta_plus": 1e400}}})
    r = client.post("/api/simulate", content=bad, headers={"content-type": "application/json"})
    assert r.status_code == 422 and "theta_plus" in r.json()["message"], r.text
