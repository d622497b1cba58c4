"""POST /api/limit-cycle against gaitcore and the published passive gait."""

import numpy as np
import pytest

from tests.reference import PASSIVE_FIXED_POINT, PASSIVE_PERIOD

pytest.importorskip("fastapi")

from gaitcore import CompassGait, Flat, Slope, find_limit_cycle, from_drake

GUESS = {"convention": "drake", "x": [-0.22, 0.32, 1.09, 0.38]}
#: Drake's passive fixed point on the 0.0525 rad slope (README reference values).
FIXED_POINT = list(PASSIVE_FIXED_POINT)



def test_passive_cycle_matches_gaitcore_and_the_published_values(client):
    r = client.post("/api/limit-cycle", json={"guess": GUESS,
                                              "terrain": {"kind": "slope", "angle": 0.0525}})
    assert r.status_code == 200, r.text
    body = r.json()
    cycle = find_limit_cycle(CompassGait.goswami(), *from_drake(np.array(GUESS["x"])),
                             terrain=Slope(0.0525))
    assert body["status"] == "converged" and body["converged"] and body["stable"]
    assert body["drake_state"] == cycle.drake_state.tolist()
    assert body["period"] == cycle.period and body["step_length"] == cycle.step_length
    eig = np.array([complex(re, im) for re, im in body["eigenvalues"]])
    assert np.array_equal(eig, cycle.eigenvalues)
    assert body["eigenvalue_moduli"] == np.abs(cycle.eigenvalues).tolist()
    # Published values, with the README's tolerances.
    assert np.allclose(body["drake_state"], FIXED_POINT, atol=1e-6, rtol=0)
    assert body["period"] == pytest.approx(PASSIVE_PERIOD, abs=1e-6)
    assert sorted(body["eigenvalue_moduli"])[0] == pytest.approx(0.131387, abs=1e-4)


def test_no_cycle_is_a_result(client):
    r = client.post("/api/limit-cycle", json={"guess": GUESS, "terrain": {"kind": "flat"},
                                              "max_iterations": 2})
    assert r.status_code == 200
    body = r.json()
    cycle = find_limit_cycle(CompassGait.goswami(), *from_drake(np.array(GUESS["x"])),
                             terrain=Flat(), max_iterations=2)
    assert body["status"] == cycle.status.value != "converged"
    assert body["message"] == cycle.message and body["period"] is None
    assert body["eigenvalues"] == [] and not body["stable"]


def test_eigenvalues_download_as_csv(client):
    body = client.post("/api/limit-cycle", json={"guess": GUESS}).json()
    text = client.get(f"/api/results/{body['result_id']}.csv").text.splitlines()
    assert text[0] == "index,re,im,modulus" and len(text) == 1 + len(body["eigenvalues"])


@pytest.mark.parametrize(("body", "field", "text"), [
    ({"terrain": {"kind": "blocks", "edges": [0, 1], "heights": [0]}}, "body.terrain",
     "'flat', 'slope'"),
    ({"max_iterations": 51}, "body.max_iterations", "less than or equal to 50"),
    ({"tol": 0}, "body.tol", "greater than or equal to"),
    ({"guess": {"q": [1.0, -2.0]}}, "body.guess.seed.dq", "Field required"),
])
def test_bad_input_is_422_naming_the_field(client, body, field, text):
    r = client.post("/api/limit-cycle", json={"guess": GUESS, **body})
    assert r.status_code == 422, r.text
    assert field in r.json()["message"] and text in r.json()["message"], r.json()["message"]
