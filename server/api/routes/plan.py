"""Footstep planning: POST /api/plan (in a worker), POST /api/plan/execute (a job), and
GET /api/plan/planners (what the planners and costs are)."""

from __future__ import annotations

from typing import Annotated, Any

import numpy as np
from fastapi import APIRouter, Body, Response

from gaitcore import COSTS, PLANNERS
from gaitcore.planning.execute import perturbed
from server.api.errors import InputError, core_input, error_responses
from server.api.routes.jobs import job_time_limit, submit_job
from server.api.routes.libraries import library_entry
from server.api.schemas.jobs import JobInfo
from server.api.schemas.plan import (
    ExecuteRequest,
    NamedOption,
    PlannerOptions,
    PlanRequest,
    PlanResult,
)
from server.services import Services, ServicesDep
from server.state.libraries import LibraryEntry
from server.state.results import new_id

router = APIRouter(prefix="/plan", tags=["planning"])

PLANNER_TEXT = {
    "greedy": "Depth-first, the longest feasible step first, back-tracking from dead ends "
              "[MU13]; fast, not optimal.",
    "best_first": "Best-first on the cost so far, no heuristic (docs/theory.md §11.4); optimal but "
                  "explores widely.",
    "best_first_energy": "Best-first, simple heuristic (docs/theory.md §11.4): steps still needed "
                         "and the distance from the nominal gait's energy.",
    "best_first_viability": "Best-first, improved heuristic (docs/theory.md §11.4): prunes speeds "
                            "outside the viable ones, prefers their middle, charges for climbs "
                            "ahead.",
}
COST_TEXT = {
    "steps": "One per step: the fewest footsteps.",
    "time": "The step time T(Z⁺) of each step: the quickest walk.",
    "effort": "∫u² dt along each step: the least hip-torque effort.",
}
assert set(PLANNER_TEXT) == set(PLANNERS) and set(COST_TEXT) == set(COSTS)

COURSE = {"generator": "random_blocks", "seed": 1, "length": 5.0,
          "height_change": [-0.025, 0.025], "height_step": 0.025, "max_height": 0.025}
EXAMPLES = {
    "blocks": {"summary": "Over seeded blocks to x = 3 m with the viability heuristic",
               "value": {"terrain": COURSE, "goal": {"x": 3.0},
                         "planner": "best_first_viability"}},
    "flat": {"summary": "100 footsteps on flat ground",
             "value": {"terrain": {"kind": "flat"}, "goal": {"steps": 100},
                       "planner": "best_first_energy"}},
}
EXECUTE_EXAMPLES = {
    "blocks": {"summary": "Walk the blocks, replanning 5 steps ahead after every step",
               "value": {"terrain": COURSE, "goal": {"x": 3.0}, "horizon": 5,
                         "planner": "best_first_viability"}},
}


def _plan_time_limit(services: Services, body: PlanRequest) -> None:
    limit = services.settings.plan_time_limit
    if body.time_limit > limit:
        raise InputError(f"time_limit must be ≤ the server's plan time limit {limit:g} s, "
                         f"got {body.time_limit:g}", ("body", "time_limit"))


async def check_walker(services: Services, entry: LibraryEntry, body: PlanRequest) -> None:
    """A 422 at ``model`` unless the library was made for the request's walker (gaitcore's
    sentence names the library's walker and the request's)."""
    if body.model is None:
        return
    try:
        mismatch = await services.compute("library_walker", str(entry.path), body.model)
    except InputError as exc:  # gaitcore rejected the walker itself
        raise InputError(exc.message, ("body", "model")) from exc
    if mismatch is not None:
        raise InputError(f"library {entry.id!r} belongs to walker "
                         f"{walker_label(entry.walker)}: {mismatch}; build one for this "
                         "walker (POST /api/libraries) or choose another "
                         "(GET /api/libraries)", ("body", "model"))


def walker_label(walker: dict[str, Any]) -> str:
    """A library's walker for a sentence: its preset, or its name."""
    return repr(walker["preset"] or walker["name"])


async def plan_args(services: Services, body: PlanRequest, result_id: str
                    ) -> tuple[Any, ...]:
    """Arguments shared by :func:`server.compute.tasks.planning.run_plan` and ``run_execute``,
    but for the options."""
    entry = library_entry(services, body.library)
    _plan_time_limit(services, body)
    with core_input(("body", "terrain")):
        terrain = body.terrain.build()
    await check_walker(services, entry, body)
    return str(entry.path), entry.id, terrain, body.start.recipe(), body.goal


@router.get("/planners", response_model=PlannerOptions, summary="The planners and costs",
            description="Every `planner` and `cost` POST /api/plan accepts, with a line on "
                        "each; to compare planners, send one request per planner.")
async def planners() -> PlannerOptions:
    return PlannerOptions(
        planners=[NamedOption(name=n, description=PLANNER_TEXT[n]) for n in PLANNERS],
        costs=[NamedOption(name=n, description=COST_TEXT[n]) for n in COSTS])


@router.post("", response_model=PlanResult, responses=error_responses(404, 413, 422, 503),
             summary="Plan footsteps with a primitive library",
             description="gaitcore.plan from `start` (default: 0.9 m of run-up, the flat "
                         "0.3 m configuration, the middle of its periodic primitives' common "
                         "interval) to `goal` over `terrain`. No plan is an answer, not an "
                         "error: a 200 with `status` no_plan, node_limit or time_limit and a "
                         "message. Stored under `result_id` (CSV: a row per step). An "
                         "unknown `library` is a 404.")
async def make_plan(body: Annotated[PlanRequest, Body(openapi_examples=EXAMPLES)],
                    services: ServicesDep) -> Response:
    result_id = new_id()
    out = await services.run("plan", *await plan_args(services, body, result_id),
                             body.plan_options(), result_id)
    return Response(out.json, media_type="application/json")


@router.post("/execute", response_model=JobInfo, status_code=202,
             responses=error_responses(404, 413, 422, 429),
             summary="Walk a plan in the full simulation (a job)",
             description="gaitcore.planning.execute: plan (as POST /api/plan), walk the first step "
                         "with the constraint controller through the impact, measure, replan "
                         "(`horizon` steps ahead, or to the goal); optional terrain and "
                         "velocity noise. Progress counts executed steps. The stored result "
                         "(ExecutionResult) compares predicted and simulated θ̇ and planned "
                         "and actual footholds, and plays in the 3D view: POST /api/viz/show "
                         "{result_id}.")
async def execute_plan(body: Annotated[ExecuteRequest, Body(openapi_examples=EXECUTE_EXAMPLES)],
                       services: ServicesDep) -> JobInfo:
    limit = job_time_limit(services, body.job_time_limit, "job_time_limit")
    result_id = new_id()
    args = await plan_args(services, body, result_id)
    with core_input(("body", "terrain_noise")):
        perturbed(args[2], body.terrain_noise, np.random.default_rng(0))
    return submit_job(services, "plan_execute", "plan_execute",
                      (*args, body.execute_options(), result_id), limit)
