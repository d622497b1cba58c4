"""POST /api/simulate: a hybrid simulation in a worker process."""

from __future__ import annotations

from typing import Annotated, Any

from fastapi import APIRouter, Body, Query, Response

from server.api.errors import core_input, error_responses
from server.api.schemas.simulate import SimulateRequest, SimulateResult
from server.compute.workers import Keep, Prepared
from server.services import ServicesDep
from server.state.results import new_id
from server.viz.service import SESSION_PATTERN
from server.viz.viewer import show_output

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
    "hzd": {"summary": "The 'flat' HZD gait: VHC controller, started on its orbit",
            "value": {"model": "goswami", "steps": 10, "start": {"on_constraint": True},
                      "controller": {"kind": "vhc", "constraint": {"kind": "gait",
                                                                    "name": "flat"},
                                     "kp": 2500.0, "kd": 100.0}}},
    "steps": {"summary": "VHC through two designed steps, then the second repeated",
              "value": {"model": "goswami", "steps": 4, "start": {"on_constraint": True,
                                                                   "z0": 1.2},
                        "controller": {"kind": "vhc", "kp": 2500.0, "kd": 100.0,
                                       "constraints": [
                                           {"kind": "step", "step_length": 0.3,
                                            "previous_step_length": 0.25,
                                            "slope_start": 0.0, "slope_end": 1.5},
                                           {"kind": "step", "step_length": 0.3,
                                            "slope_start": 0.0, "slope_end": 1.5}]}}},
}


def simulation_args(body: SimulateRequest, result_id: str) -> tuple[Any, ...]:
    """The arguments of :func:`server.compute.tasks.walks.run_simulation` from a request."""
    with core_input():
        return body.task_args(result_id)


@router.post("/simulate", response_model=SimulateResult,
             responses=error_responses(413, 422, 503), summary="Walk a number of steps",
             description="gaitcore.hybrid.simulate: the walk's status and message (`steps_done`, "
                         "`fell`, `tripped`, …), every step's record and the display "
                         "samples. At most 100 steps; longer walks are jobs "
                         "(POST /api/jobs/simulate). The result is kept for download "
                         "under `result_id`; `?show=<session>` also plays it in that page's "
                         "3D view.")
async def simulate(body: Annotated[SimulateRequest, Body(openapi_examples=EXAMPLES)],
                   services: ServicesDep,
                   show: Annotated[str | None, Query(
                       pattern=SESSION_PATTERN, description="a page's 3D-view session: play "
                       "the walk there (as POST /api/viz/show would)")] = None) -> Response:
    # The model and the start are made in the worker (its ValueError is the same 422).
    result_id = new_id()
    task = Prepared(SimulateRequest.task_args, (body, result_id))
    if show is None:  # the worker writes the result's files; the response is its body
        store = services.store
        out = await services.run("simulate", Keep((task,), str(store.directory), result_id,
                                                  store.max_bytes), result_id=result_id)
    else:  # the 3D view plays the walk from its arrays, in memory
        out = await services.run("simulate", task, result_id=result_id)
        await show_output(services.viz, out, show)
    return Response(out.json, media_type="application/json")
