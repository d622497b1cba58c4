"""A walk's response body, encoded from its arrays (server.api.schemas.simulate
.simulation_json), is a SimulateResult: read back through the schema and written out again
by pydantic it is the same JSON — every field the schema has, none it lacks, each of its
type — for a compass gait with and without samples, a walker with motors, and a fall."""

from __future__ import annotations

import json

import numpy as np
import pytest

from gaitcore import (
    CompassGait,
    JointPD,
    Slope,
    from_drake,
    simulate,
    stairs,
    walker_preset,
)
from gaitcore.vhc.gait_design import feet_apart, standing_configuration
from server.api.schemas.simulate import SimulateResult, simulation_json


def _compass(x: list[float], terrain, **options):
    model = CompassGait.goswami()
    q0, dq0 = from_drake(np.array(x))
    return simulate(model, q0, dq0, terrain=terrain, **options), model, terrain


def _rabbit():
    rabbit = walker_preset("rabbit")
    q0 = feet_apart(rabbit, 0.3, standing_configuration(rabbit))
    target = tuple(float(q0[j]) for j in rabbit.actuated)
    law = JointPD(target, (200.0, 200.0, 150.0, 150.0), 20.0, 150.0)
    slope = Slope(0.0)
    return simulate(rabbit, q0, np.zeros(rabbit.n), terrain=slope, steps=2,
                    controller=law), rabbit, slope


WALKS = {
    "passive": lambda: _compass([0.0, 0.0, 0.4, -2.0], Slope(0.0525), steps=4),
    "impacts_only": lambda: _compass([0.0, 0.0, 0.4, -2.0], stairs(step_height=0.02, up=False),
                                     steps=3, sample_dt=None),
    "fell": lambda: _compass([0.0, 0.0, 0.1, -0.5], Slope(0.0), steps=3),
    "rabbit": _rabbit,
}


@pytest.mark.parametrize("name", sorted(WALKS))
def test_the_encoded_body_is_the_schemas_json(name):
    sim, model, terrain = WALKS[name]()
    request = {"steps": 3, "model": "goswami"}
    body = json.loads(simulation_json(sim, model, terrain, "r1", request))
    again = json.loads(SimulateResult.model_validate(body).model_dump_json())
    assert again == body  # the same keys and values, exactly (floats read back bit for bit)
    assert list(again) == list(body)  # and in the schema's order
    tr = body["trajectory"]
    assert tr["t"] == sim.t.tolist() and tr["q"] == sim.q.tolist()  # every sample, exactly
    assert ("u" in tr) == (not isinstance(model, CompassGait))  # a walker's motors only
    assert ("walker" in body) == (not isinstance(model, CompassGait))
    assert body["request"] == request and body["result_id"] == "r1"
    if sim.ground_reaction is not None:  # |F_t| / F_n: null exactly where F_n ≤ 0
        ratio = tr["friction_ratio"]
        assert [v is None for v in ratio] == (np.asarray(tr["normal_force"]) <= 0).tolist()
