"""Analysis jobs: the bifurcation diagram, a basin of attraction, a shape sweep.

Each is a job (progress as server-sent events, cancel, time limit; GET /api/jobs/{id});
its result is stored and downloaded as JSON or CSV from /api/results.
"""

from __future__ import annotations

import math
from typing import Annotated

from fastapi import APIRouter, Body

from gaitcore import LibrarySpec
from server.api.errors import InputError, core_input, error_responses
from server.api.routes.jobs import job_time_limit, submit_job
from server.api.schemas.analysis import (
    COMPASS_ANALYSES,
    MAX_AXIS,
    MAX_BASIN_POINTS,
    MAX_BASIN_STATE_STEPS,
    MAX_BIFURCATION_STEPS,
    MAX_SLOPES,
    BasinRequest,
    BifurcationRequest,
    ShapeSweepRequest,
)
from server.api.schemas.common import compass_only
from server.api.schemas.jobs import JobInfo
from server.compute.estimates import require_fits
from server.services import ServicesDep
from server.state.results import new_id

router = APIRouter(prefix="/analysis", tags=["analysis"])

BIFURCATION_EXAMPLES = {
    "doubling": {"summary": "Across the first period doubling of the Goswami walker",
                 "value": {"slopes": {"start": 0.06, "stop": 0.08, "num": 11},
                           "transient": 100, "record": 16}},
}
BASIN_EXAMPLES = {
    "passive": {"summary": "The passive gait's basin on the 0.0525 rad slope, 21 × 21",
                "value": {"slope": 0.0525, "dq1": {"start": -0.6, "stop": 0.6, "num": 21},
                          "dq2": {"start": -2.0, "stop": 2.0, "num": 21}, "steps": 20}},
}
SHAPE_EXAMPLES = {
    "heavy_hip": {"summary": "Interval widths of the heavy-hip walker's 0.3 m step",
                  "value": {"model": "heavy_hip",
                            "offset1": {"start": -0.9, "stop": 0.3, "num": 13},
                            "offset2": {"start": -0.9, "stop": 0.3, "num": 13},
                            "step_length": 0.3}},
}
RESULTS = ("Follow it at GET /api/jobs/{id}/events; when it succeeds, download the result "
           "at GET /api/results/{result_id}.json or .csv. Each analysis is the compass gait's: "
           "any other walker is a 422 saying what to use instead.")


@router.post("/bifurcation", response_model=JobInfo, status_code=202,
             responses=error_responses(413, 422, 429),
             summary="Bifurcation diagram of the passive gait (a job)",
             description=f"gaitcore.bifurcation_diagram: the passive walker walks each slope "
                         f"in turn from the previous one's final state (continuation), "
                         f"discards `transient` steps and keeps the distinct step periods "
                         f"and inter-leg angles of the next `record`: period 1 → 2 → … → "
                         f"chaos. At most {MAX_SLOPES} slopes and {MAX_BIFURCATION_STEPS} "
                         f"steps in all. Progress counts slopes. The result "
                         f"(BifurcationResult) includes the first period doubling read off "
                         f"the diagram. {RESULTS}")
async def bifurcation(body: Annotated[BifurcationRequest,
                                      Body(openapi_examples=BIFURCATION_EXAMPLES)],
                      services: ServicesDep) -> JobInfo:
    limit = job_time_limit(services, body.time_limit)
    model = compass_only(body.model, *COMPASS_ANALYSES["bifurcation"])
    with core_input(("body", "start")):
        q, dq = body.start.seed()
    options = {"transient": body.transient, "record": body.record, "tol": body.tol}
    return submit_job(services, "bifurcation", "bifurcation",
                      (model, body.slopes.values(), q, dq, body.settle, options, new_id()),
                      limit)


@router.post("/basin", response_model=JobInfo, status_code=202,
             responses=error_responses(413, 422, 429),
             summary="Basin of attraction of a passive limit cycle (a job)",
             description=f"gaitcore.find_limit_cycle from `guess` on the slope, then "
                         f"gaitcore.basin_of_attraction: every post-impact state "
                         f"(q1*, q̇1* + dq1, q̇2* + dq2) of the grid walked `steps` steps by the "
                         f"batched simulator; it converges if it walks them all and ends "
                         f"within `tol` of the fixed point. At most {MAX_AXIS} points an axis, "
                         f"{MAX_BASIN_POINTS} in all and {MAX_BASIN_STATE_STEPS} "
                         f"points × steps. No limit cycle from the guess fails the job with "
                         f"the reason. Progress counts states. {RESULTS}")
async def basin(body: Annotated[BasinRequest, Body(openapi_examples=BASIN_EXAMPLES)],
                services: ServicesDep) -> JobInfo:
    limit = job_time_limit(services, body.time_limit)
    model = compass_only(body.model, *COMPASS_ANALYSES["basin"])
    with core_input(("body", "guess")):
        q, dq = body.guess.seed()
    return submit_job(services, "basin", "basin",
                      (model, body.slope, q, dq, body.dq1.values(), body.dq2.values(),
                       {"steps": body.steps, "tol": body.tol}, new_id()), limit)


@router.post("/shape-sweep", response_model=JobInfo, status_code=202,
             responses=error_responses(413, 422, 429),
             summary="Admissible-interval widths over Bézier shapes (a job)",
             description=f"gaitcore.shape_interval_widths: for every pair of offsets of the "
                         f"two inner Bézier coefficients, the admissible entry-speed "
                         f"interval [Z_lo, Z_hi] of the periodic primitive of one foot "
                         f"configuration (`step_length`, `height_change`) and its width "
                         f"[rad²/s²]. At most {MAX_AXIS} offsets an axis. Progress counts "
                         f"shapes. {RESULTS}")
async def shape_sweep(body: Annotated[ShapeSweepRequest, Body(openapi_examples=SHAPE_EXAMPLES)],
                      services: ServicesDep) -> JobInfo:
    limit = job_time_limit(services, body.time_limit)
    model = compass_only(body.model, *COMPASS_ANALYSES["shape_sweep"])
    if math.hypot(body.step_length, body.height_change) >= 2 * model.leg_length:
        raise InputError(f"the configuration ({body.step_length}, {body.height_change}) m is "
                         f"beyond the reach of legs of length {model.leg_length} m",
                         ("body", "step_length"))
    options = {"step_length": body.step_length, "height_change": body.height_change,
               "slope_end": body.slope_end, "u_max": body.u_max, "mu": body.mu}
    with core_input(("body",)):
        LibrarySpec(step_lengths=(body.step_length,), height_changes=(body.height_change,),
                    slope_end=body.slope_end, u_max=body.u_max, mu=body.mu)
    shapes = len(body.offset1.values()) * len(body.offset2.values())
    require_fits("shape_sweep", shapes, limit, f"{shapes} shapes; use fewer offsets or a "
                 "longer time_limit (GET /api/jobs/limits)")
    return submit_job(services, "shape_sweep", "shape_sweep",
                      (model, body.offset1.values(), body.offset2.values(), options, new_id()),
                      limit)
