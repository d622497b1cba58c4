"""POST /api/gaits/optimize: an optimal periodic gait of any walker, as a job.

The walker is built first (in a worker: a URDF is parsed there), so a walker gaitcore
rejects is a 422 naming it; the search then runs as a job (progress in SLSQP iterations,
cancel, time limit). No gait meeting the request is the result's ``status``
('infeasible', with the constraints that could not be met), not an error.
"""

from __future__ import annotations

from typing import Annotated

from fastapi import APIRouter, Body

from server.api.errors import InputError, error_responses
from server.api.routes.jobs import job_time_limit, submit_job
from server.api.schemas.gaits import OptimizeRequest
from server.api.schemas.jobs import JobInfo
from server.services import ServicesDep
from server.state.results import new_id

router = APIRouter(prefix="/gaits", tags=["gaits"])

EXAMPLES = {
    "rabbit": {"summary": "RABBIT at 0.75 m/s, |u| ≤ 150 N·m, 0.1 m clearance",
               "value": {"model": "rabbit", "speed": 0.75,
                         "limits": {"mu": 0.6, "min_clearance": 0.1, "torque_limit": 150.0}}},
    "compass": {"summary": "The compass gait at 0.3 m/s, 0.3 m steps, straight legs",
                "value": {"model": "goswami", "speed": 0.3, "step_length": 0.3,
                          "limits": {"min_clearance": None}}},
}


@router.post("/optimize", response_model=JobInfo, status_code=202,
             responses=error_responses(413, 422, 429, 503),
             summary="Find an optimal periodic gait (a job)",
             description="gaitcore.optimize_gait: the impact-invariant Bézier gait of least "
                         "`cost` meeting the limits (periodic, stable, torques, friction, "
                         "swing-foot clearance) at the speed and/or step length asked, from "
                         "the closed-form hybrid zero dynamics (docs/theory.md §13.6). "
                         "Progress counts SLSQP iterations. The result (OptimizeResult: the "
                         "coefficients, cost, binding constraints, status and reason) is at "
                         "GET /api/results/{result_id}.json once the job succeeds; .csv "
                         "holds the coefficients.")
async def optimize(body: Annotated[OptimizeRequest, Body(openapi_examples=EXAMPLES)],
                   services: ServicesDep) -> JobInfo:
    limit = job_time_limit(services, body.time_limit)
    try:
        walker = await services.compute("build_walker", body.model)
    except InputError as exc:
        raise InputError(exc.message, ("body", "model")) from exc
    if not walker.actuated:
        raise InputError(f"walker {walker.name!r} has no motors: a gait needs at least one "
                         "actuated joint", ("body", "model"))
    if walker.mirror is None:
        raise InputError(f"walker {walker.name!r} has no mirror data: a periodic gait "
                         "relabels stance and swing at each foot strike", ("body", "model"))
    request = body.model_dump(mode="json")
    return submit_job(services, "gait_optimize", "optimize_gait",
                      (walker, body.options(), request, new_id()), limit)
