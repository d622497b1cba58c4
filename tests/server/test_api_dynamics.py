"""POST /api/dynamics against direct gaitcore calls."""

import numpy as np
import pytest

pytest.importorskip("fastapi")

from gaitcore import CompassGait, from_drake

DRAKE_X = [0.1, -0.2, 0.3, -0.4]



def test_drake_state_matches_gaitcore_and_drakes_reference(client):
    r = client.post("/api/dynamics", json={"model": "goswami", "u": 1.0,
                                           "state": {"convention": "drake", "x": DRAKE_X}})
    assert r.status_code == 200
    body = r.json()
    model = CompassGait.goswami()
    q, dq = from_drake(np.array(DRAKE_X))
    # Exact: the same gaitcore calls, floats round-trip through JSON by repr.
    assert body["q"] == q.tolist() and body["dq"] == dq.tolist()
    assert body["mass_matrix"] == model.mass_matrix(q).tolist()
    assert body["coriolis"] == model.coriolis(q, dq).tolist()
    assert body["gravity_vector"] == model.gravity_vector(q).tolist()
    assert body["accelerations"] == model.accelerations(q, dq, 1.0).tolist()
    assert body["energy"] == float(model.energy(q, dq))
    # Drake's published time derivatives at this state, u = 1 (README table), to 1e-9.
    assert np.allclose(body["drake_accelerations"], [2.340295075341, 9.116237194589],
                       atol=1e-9, rtol=0)
    assert body["drake_state"] == pytest.approx(DRAKE_X, abs=1e-15)


def test_seed_state_and_explicit_parameters(client):
    params = {"leg_mass": 3.0, "leg_length": 0.8, "leg_com_from_foot": 0.3,
              "leg_inertia": 0.1, "hip_mass": 2.0, "gravity": 9.81}
    r = client.post("/api/dynamics", json={"model": params, "stance_foot": [1.0, 0.2],
                                           "state": {"q": [1.8, -3.6], "dq": [0.5, -1.0]}})
    assert r.status_code == 200
    body = r.json()
    model = CompassGait(**params)
    q, dq = np.array([1.8, -3.6]), np.array([0.5, -1.0])
    assert body["model"] == params
    assert body["accelerations"] == model.accelerations(q, dq).tolist()
    assert body["potential_energy"] == float(model.potential_energy(q, 0.2))
    assert body["points"]["hip"] == model.points(q, (1.0, 0.2))["hip"].tolist()
    # The body velocities give K, independently of M (a check on the conversion too).
    assert body["kinetic_energy"] == pytest.approx(0.5 * dq @ model.mass_matrix(q) @ dq,
                                                   rel=1e-14)


@pytest.mark.parametrize(("body", "field", "text"), [
    ({"state": {"q": [1.0, -1.0], "dq": [0, 0]}, "u": 1e9}, "body.u",
     "less than or equal to 100000"),
    ({"state": {"q": [1.0, -1.0], "dq": [0, 0]}, "model": "nobody"}, "body.model",
     "'seed', 'goswami', 'heavy_hip', 'three_link' or 'rabbit'"),
    ({"state": {"q": [1.0, -1.0], "dq": [0, 0]},
      "model": {"leg_mass": -1, "leg_length": 1, "leg_com_from_foot": 0.5,
                "leg_inertia": 0, "hip_mass": 0, "gravity": 9.81}},
     "body.model.compass.leg_mass", "greater than or equal to 0.001"),
    ({"state": {"q": [1.0, -1.0], "dq": [0, 0]},
      "model": {"leg_mass": 1, "leg_length": 1, "leg_com_from_foot": 1.5,
                "leg_inertia": 0, "hip_mass": 0, "gravity": 9.81}},
     "body.model.compass", "leg_com_from_foot must lie in (0, leg_length) = (0, 1.0)"),
    ({"state": {"convention": "drake", "x": [0, 0, 0]}}, "body.state.drake.x",
     "at least 4 items"),
    ({"state": {"q": [1.0, False], "dq": [0, 0]}}, "body.state.seed.q.1",
     "Input should be a valid number"),
    ({"state": {"q": [1.0, -1.0], "dq": [0, 0]}, "u": "1"}, "body.u",
     "Input should be a valid number"),
    ({"state": {"convention": "polar", "x": [0, 0, 0, 0]}}, "body.state", "polar"),
    ({"state": {"q": [1.0, -1.0], "dq": [0, 0]}, "extra": 1}, "body.extra",
     "Extra inputs are not permitted"),
    ({}, "body.state", "Field required"),
])
def test_bad_input_is_422_naming_the_field(client, body, field, text):
    r = client.post("/api/dynamics", json=body)
    assert r.status_code == 422, r.text
    message = r.json()["message"]
    assert field in message and text in message, message


@pytest.mark.parametrize("raw", [
    '{"state": {"q": [NaN, -1.0], "dq": [0, 0]}}',
    '{"state": {"q": [1.0, -1.0], "dq": [Infinity, 0]}}',
    '{"state": {"q": [1.0, -1.0], "dq": [0, 0]}, "u": -Infinity}',
])
def test_nan_and_infinity_in_json_are_422_not_500(client, raw):
    r = client.post("/api/dynamics", content=raw, headers={"content-type": "application/json"})
    assert r.status_code == 422, r.text
    assert "finite number" in r.json()["message"]


def test_malformed_json_is_422(client):
    r = client.post("/api/dynamics", content='{"state": ',
                    headers={"content-type": "application/json"})
    assert r.status_code == 422 and "JSON" in r.json()["message"]


def test_a_singular_mass_matrix_is_422(client):
    # All of the leg's mass at its foot, no hip mass: M is singular with the legs together.
    params = {"leg_mass": 1.0, "leg_length": 1.0, "leg_com_from_foot": 1e-300,
              "leg_inertia": 0.0, "hip_mass": 0.0, "gravity": 9.81}
    r = client.post("/api/dynamics", json={"model": params,
                                           "state": {"q": [1.5, -3.14159], "dq": [0, 0]}})
    assert r.status_code == 422 and "mass matrix M(q) singular" in r.json()["message"]


def test_binary_body_is_422(client):
    r = client.post("/api/dynamics", content=b"\x10\xff\x1e\xfeJa",
                    headers={"content-type": "application/json"})
    assert r.status_code == 422 and "not valid JSON" in r.json()["message"]
