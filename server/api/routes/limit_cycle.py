"""POST /api/limit-cycle: Newton on the step-to-step return map, in a worker process."""

from __future__ import annotations

from typing import Annotated, Any

from fastapi import APIRouter, Body, Response

from server.api.errors import core_input, error_responses
from server.api.schemas.common import compass_only
from server.api.schemas.limit_cycle import (
    COMPASS_SEARCH,
    GENERAL_INSTEAD,
    LimitCycleRequest,
    LimitCycleResult,
)
from server.services import ServicesDep
from server.state.results import new_id

router = APIRouter(tags=["limit cycle"])

EXAMPLES = {
    "passive": {"summary": "The passive Goswami gait on a 0.0525 rad slope",
                "value": {"model": "goswami",
                          "guess": {"convention": "drake", "x": [-0.22, 0.32, 1.09, 0.38]},
                          "terrain": {"kind": "slope", "angle": 0.0525}}},
}


def limit_cycle_args(body: LimitCycleRequest, result_id: str) -> tuple[Any, ...]:
    """The arguments of :func:`server.compute.tasks.walks.run_limit_cycle` from a request;
    a walker that is not the compass gait is a 422 at ``model`` saying what to use."""
    compass_only(body.model, COMPASS_SEARCH, GENERAL_INSTEAD)
    with core_input():
        return body.task_args(result_id)


@router.post("/limit-cycle", response_model=LimitCycleResult,
             responses=error_responses(413, 422, 503), summary="Find a periodic gait",
             description="gaitcore.find_limit_cycle from a post-impact guess on flat ground "
                         "or a slope: the fixed point (seed and Drake coordinates), period, "
                         "step length, the return map's eigenvalues as [re, im] pairs and "
                         "stability. Not converging is a result (`status`), not an error. "
                         "The search is the compass gait's (its post-impact section): any "
                         "other walker is a 422 that points to POST /api/gaits/optimize and "
                         "POST /api/zero-dynamics, whose restricted return map gives a "
                         "general walker's fixed point and stability.")
async def limit_cycle(body: Annotated[LimitCycleRequest, Body(openapi_examples=EXAMPLES)],
                      services: ServicesDep) -> Response:
    out = await services.run("limit_cycle", *limit_cycle_args(body, new_id()))
    return Response(out.json, media_type="application/json")
