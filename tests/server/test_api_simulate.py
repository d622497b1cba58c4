"""POST /api/simulate and GET /api/results/{id}.json|.csv against direct gaitcore calls."""

import csv
import io
import json

import numpy as np
import pytest

pytest.importorskip("fastapi")

from gaitcore import CompassGait, Slope, from_drake, simulate, stairs, to_drake

START = {"convention": "drake", "x": [0.0, 0.0, 0.4, -2.0]}



def test_passive_walk_matches_gaitcore(client):
    r = client.post("/api/simulate", json={"state": START, "steps": 8,
                                           "terrain": {"kind": "slope", "angle": 0.0525}})
    assert r.status_code == 200, r.text
    body = r.json()
    sim = simulate(CompassGait.goswami(), *from_drake(START["x"]), terrain=Slope(0.0525),
                   steps=8)
    assert body["status"] == sim.status.value == "steps_done" and body["ok"]
    assert body["message"] == sim.message
    assert [s["t_impact"] for s in body["steps"]] == [s.t_impact for s in sim.steps]
    assert body["steps"][-1]["dq_post"] == sim.steps[-1].dq_post.tolist()
    assert body["steps"][-1]["step_length"] == sim.steps[-1].step_length
    assert body["trajectory"]["t"] == sim.t.tolist()
    assert body["trajectory"]["q"] == sim.q.tolist()
    assert body["trajectory"]["energy"] == sim.energy.tolist()
    assert body["final"]["q"] == sim.q_final.tolist()
    assert body["terrain"] == Slope(0.0525).to_dict()


def test_results_download_as_json_and_csv(client):
    r = client.post("/api/simulate", json={"state": START, "steps": 3})
    body = r.json()
    rid = body["result_id"]
    again = client.get(f"/api/results/{rid}.json")
    assert again.status_code == 200 and again.content == r.content
    table = client.get(f"/api/results/{rid}.csv")
    assert table.status_code == 200 and table.headers["content-type"].startswith("text/csv")
    rows = list(csv.DictReader(io.StringIO(table.text)))
    assert len(rows) == len(body["trajectory"]["t"])
    # The header names each column's unit, in both conventions (server.api.convert).
    assert list(rows[0]) == [
        "t [s]", "step", "q1 [rad]", "q2 [rad]", "dq1 [rad/s]", "dq2 [rad/s]", "u [N·m]",
        "energy [J]", "stance_foot_x [m]", "stance_foot_y [m]", "hip_x [m]", "hip_y [m]",
        "swing_foot_x [m]", "swing_foot_y [m]", "θ_st [rad]", "θ_sw [rad]",
        "θ̇_st [rad/s]", "θ̇_sw [rad/s]"]
    # The shortest repr round-trips doubles exactly.
    assert [float(row["q1 [rad]"]) for row in rows] == [q[0] for q in body["trajectory"]["q"]]
    # The hip column is the model's kinematics from the sample's stance foot.
    model = CompassGait.goswami()
    hip = model.points(np.array(body["trajectory"]["q"]),
                       np.array(body["trajectory"]["stance_foot"]))["hip"]
    assert [float(row["hip_x [m]"]) for row in rows] == hip[:, 0].tolist()
    # Drake's columns are gaitcore.to_drake of the same samples, to the bit.
    drake = to_drake(np.array(body["trajectory"]["q"]), np.array(body["trajectory"]["dq"]))
    names = ("θ_st [rad]", "θ_sw [rad]", "θ̇_st [rad/s]", "θ̇_sw [rad/s]")
    assert [[float(row[n]) for n in names] for row in rows] == drake.tolist()


def test_generated_terrain_and_impacts_only(client):
    spec = {"generator": "stairs", "step_height": 0.02, "up": False}
    state = {"q": [1.8, -3.6], "dq": [0.4, -2.4]}
    r = client.post("/api/simulate", json={"state": state, "steps": 5, "terrain": spec,
                                           "sample_dt": None})
    assert r.status_code == 200, r.text
    sim = simulate(CompassGait.goswami(), np.array(state["q"]), np.array(state["dq"]),
                   terrain=stairs(step_height=0.02, up=False), steps=5, sample_dt=None)
    body = r.json()
    assert body["status"] == sim.status.value and body["message"] == sim.message
    assert body["trajectory"]["t"] == sim.t.tolist()


@pytest.mark.parametrize(("q", "dq"), [([1.9, -3.8], [0.0, 0.0]), ([1.5, -3.0], [-0.5, 0.0]),
                                      ([1.2, -3.0], [0.1, 0.0])])
def test_a_failed_walk_is_a_result_not_an_error(client, q, dq):
    r = client.post("/api/simulate", json={"state": {"q": q, "dq": dq}, "steps": 3})
    assert r.status_code == 200
    sim = simulate(CompassGait.goswami(), np.array(q), np.array(dq), steps=3)
    assert not sim.ok
    assert r.json()["status"] == sim.status.value and not r.json()["ok"]
    assert r.json()["message"] == sim.message


@pytest.mark.parametrize(("body", "field", "text"), [
    ({"steps": 101}, "body.steps", "less than or equal to 100"),
    ({"steps": 0}, "body.steps", "greater than or equal to 1"),
    ({"t_max": -1}, "body.t_max", "greater than 0"),
    ({"sample_dt": 0.001, "t_max": 3600}, "body",
     "more than 100000: use sample_dt ≥ 0.036 s"),
    ({"terrain": {"kind": "slope", "angle": 1.0}}, "body.terrain.terrain.slope.angle",
     "less than 0.785398"),
    ({"terrain": {"kind": "cliff"}}, "body.terrain.terrain", "'cliff'"),
    ({"terrain": {"kind": "blocks", "edges": list(range(10_003)), "heights": [0.0]}},
     "body.terrain.terrain.blocks.edges", "at most 10001 items"),
    ({"terrain": {"generator": "random_blocks", "length": 1000, "block_length": [0.05, 0.1]}},
     "body", "more than 10000 pieces"),
    ({"terrain": {"kind": "blocks", "edges": [0, 1], "heights": [0, 1]}}, "body",
     "edges must have one entry more than heights"),
    ({"terrain": {"kind": "blocks", "edges": [0, 2, 1], "heights": [0, 1]}}, "body",
     "edges must be strictly increasing"),
    ({"rtol": 1e-20}, "body.rtol", "greater than or equal to 0.000000000001"),
    ({"controller": {"kind": "telepathy"}}, "body.controller", "'telepathy'"),
])
def test_bad_input_is_422_naming_the_field(client, body, field, text):
    r = client.post("/api/simulate", json={"state": START, **body})
    assert r.status_code == 422, r.text
    message = r.json()["message"]
    assert field in message and text in message, message


@pytest.mark.parametrize(("state", "text"), [
    ({"q": [3.5, -3.0], "dq": [0, 0]}, "q0[0] (stance-leg angle from the ground) must lie in"),
    ({"q": [1.5, 0.5], "dq": [0, 0]}, "q0[1] (swing leg relative to stance) must lie in"),
])
def test_infeasible_start_is_422_with_gaitcores_sentence(client, state, text):
    r = client.post("/api/simulate", json={"state": state})
    assert r.status_code == 422 and text in r.json()["message"], r.text


def test_stance_foot_over_a_gap_is_422(client):
    stones = {"kind": "stepping_stones", "starts": [-1.0, 0.5], "ends": [0.0, 1.0],
              "heights": [0.0, 0.0]}
    r = client.post("/api/simulate", json={"state": START, "terrain": stones,
                                           "stance_foot_x": 0.25})
    assert r.status_code == 422 and "over a gap" in r.json()["message"]


def test_oversize_body_is_413(client):
    body = json.dumps({"state": START}) + " " * (1 << 20)  # valid JSON, just over 1 MiB
    r = client.post("/api/simulate", content=body, headers={"content-type": "application/json"})
    assert r.status_code == 413, r.text
    assert "more than the limit of 1048576" in r.json()["message"]

    def streamed():  # no Content-Length: counted as it arrives
        yield json.dumps({"state": START}).encode()
        for _ in range(1100):
            yield b" " * 1000

    r = client.post("/api/simulate", content=streamed(),
                    headers={"content-type": "application/json"})
    assert r.status_code == 413 and "more than the limit" in r.json()["message"]


def test_unknown_result_is_404(client):
    for suffix in ("json", "csv"):
        r = client.get(f"/api/results/0123456789abcdef.{suffix}")
        assert r.status_code == 404 and "no stored result" in r.json()["message"]


def test_ground_reaction_and_tracking_error_per_sample(client):
    from gaitcore import hzd_gait

    body = {"steps": 3, "start": {"on_constraint": True},
            "controller": {"kind": "vhc", "constraint": {"kind": "gait", "name": "flat"},
                           "kp": 2500.0, "kd": 100.0}}
    r = client.post("/api/simulate", json=body)
    assert r.status_code == 200, r.text
    tr = r.json()["trajectory"]
    n = len(tr["t"])
    assert len(tr["ground_reaction"]) == n and len(tr["outputs"]) == n
    # The tracking error is y = q2 − φ(q1), evaluated independently from the gait's
    # curve at the reported samples (to round-off: both are one double evaluation).
    q = np.array(tr["q"])
    phi = hzd_gait("flat").constraint.phi(q[:, 0])
    np.testing.assert_allclose(np.array(tr["outputs"])[:, 0], q[:, 1] - phi, atol=1e-9)
    # The stance foot is pressed on the flat ground while it walks: F_y > 0 throughout.
    assert min(f[1] for f in tr["ground_reaction"]) > 0.0
    passive = client.post("/api/simulate", json={"state": START, "steps": 2, "terrain": {
        "kind": "slope", "angle": 0.0525}}).json()["trajectory"]
    assert passive["outputs"] is None and len(passive["ground_reaction"]) == len(passive["t"])


def test_normal_tangential_force_and_friction_ratio_per_sample(client):
    # On a slope falling forward by a the ground's frame is the world's turned by a: the
    # response's F_n, F_t are the world reaction rotated (to round-off of one rotation).
    angle = 0.0525
    r = client.post("/api/simulate", json={"state": START, "steps": 3, "terrain": {
        "kind": "slope", "angle": angle}})
    assert r.status_code == 200, r.text
    tr = r.json()["trajectory"]
    fx, fy = np.array(tr["ground_reaction"]).T
    fn, ft = np.array(tr["normal_force"]), np.array(tr["tangential_force"])
    np.testing.assert_allclose(fn, np.sin(angle) * fx + np.cos(angle) * fy, atol=1e-9)
    np.testing.assert_allclose(ft, np.cos(angle) * fx - np.sin(angle) * fy, atol=1e-9)
    assert np.all(fn > 0.0)
    np.testing.assert_allclose(np.array(tr["friction_ratio"], dtype=float), np.abs(ft) / fn,
                               rtol=1e-12)
