"""POST /api/simulate: a hybrid simulation in a worker process."""

from __future__ import annotations

from typing import Annotated, Any

from fastapi import APIRouter, Body, Response

from server.errors import core_input, error_responses
from server.results import new_id
from server.schemas.common import build_model
from server.schemas.simulate import SimulateRequest, SimulateResult
from server.services import ServicesDep

router = APIRouter(tags=["simulate"])

EXAMPLES = {
    "slope": {"summary": "The passive Goswami walker down a 0.0525 rad slope",
              "value": {"model": "goswami", "steps": 10,
                        "state": {"convention": "drake", "x": [0.0, 0.0, 0.4, -2.0]},
                        "terrain": {"kind": "slope", "angle": 0.0525}}},
    "stairs": {"summary": "The same start on generated stairs down (impacts only)",
               "value": {"model": "goswami", "steps": 5, "sample_dt": None,
                         "state": {"convention": "seed", "q": [1.8, -3.6], "dq": [0.4, -2.4]},
                         "terrain": {"generator": "stairs", "step_height": 0.02,
                                     "up": False}}},
}


def simulation_args(body: SimulateRequest, result_id: str) -> tuple[Any, ...]:
    """The arguments of :func:`server.tasks.run_simulation` from a request."""
    with core_input():
        model = build_model(body.model)
        q0, dq0 = body.state.seed()
        terrain = body.terrain.build()
        controller = body.controller.build(model)
        options = body.core_options()
    return model, q0, dq0, terrain, controller, options, result_id


@router.post("/simulate", response_model=SimulateResult,
             responses=error_responses(413, 422, 503), summary="Walk a number of steps",
             description="gaitcore.simulate: the walk's status and message (`steps_done`, "
                         "`fell`, `tripped`, …), every step's record and the display "
                         "samples. At most 100 steps; longer walks are jobs "
                         "(POST /api/jobs/simulate). The result is kept for download "
                         "under `result_id`.")
async def simulate(body: Annotated[SimulateRequest, Body(openapi_examples=EXAMPLES)],
                   services: ServicesDep) -> Response:
    out = await services.run("simulate", *simulation_args(body, new_id()))
    return Response(out.json, media_type="application/json")
