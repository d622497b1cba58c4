"""Primitive libraries: list them, read one's primitives, build one (a job)."""

from __future__ import annotations

import math
import time
from typing import Annotated

from fastapi import APIRouter, Body, HTTPException, Query, Response

from gaitcore import CompassGait, GaitLibrarySpec, LibrarySpec, Walker
from server.api.access import current_owner
from server.api.errors import InputError, core_input, error_responses
from server.api.routes.jobs import job_time_limit, submit_job
from server.api.schemas.common import compass_of
from server.api.schemas.jobs import JobInfo
from server.api.schemas.library import (
    MAX_DETAIL,
    LibraryDetail,
    LibraryInfo,
    LibraryRequest,
)
from server.compute.estimates import library_job, require_fits
from server.services import Services, ServicesDep
from server.state.libraries import LibraryEntry, describe
from server.state.results import new_id

router = APIRouter(prefix="/libraries", tags=["planning"])

EXAMPLES = {
    "small": {"summary": "A small library for the heavy-hip walker (144 primitives)",
              "value": {"model": "heavy_hip", "name": "small",
                        "spec": {"step_lengths": [0.25, 0.3, 0.35, 0.4],
                                 "height_changes": [-0.025, 0.0, 0.025],
                                 "shapes": [[-0.6, -0.45]]}}},
    "rabbit": {"summary": "A small library for the five-link RABBIT (18 primitives, about a "
                          "minute: one optimal gait)",
               "value": {"model": "rabbit", "name": "rabbit, small",
                         "walker_spec": {"step_lengths": [0.3],
                                         "height_changes": [-0.05, 0.0, 0.05],
                                         "shapes": [1.0, 1.5], "grid": 201}}},
}


def library_entry(services: Services, library_id: str) -> LibraryEntry:
    """The library with this id, or 404."""
    entry = services.libraries.get(library_id)
    if entry is None:
        known = ", ".join(e.id for e in services.libraries.all(current_owner()))
        raise HTTPException(404, f"no library {library_id!r}: unknown, or evicted (the "
                                 f"server keeps {services.settings.max_libraries} built "
                                 f"ones); known: {known}")
    return entry


@router.get("", response_model=list[LibraryInfo], summary="The primitive libraries",
            description="The default library (the heavy_hip walker, built or read at "
                        "start-up) and those built by POST /api/libraries, oldest first; "
                        "each with the walker it was made for (`walker`).")
async def list_libraries(services: ServicesDep) -> list[LibraryInfo]:
    return [LibraryInfo.model_validate(e.info())
            for e in services.libraries.all(current_owner())]


@router.get("/{library_id}", response_model=LibraryDetail, responses=error_responses(404, 503),
            summary="One library and its primitives",
            description=f"As in the list, plus per-primitive arrays (configurations, shape, "
                        f"feasibility, admissible interval and its binding limits, Γ, Ψ, "
                        f"θ0, θf) for primitives `offset` … `offset + limit − 1` (at most "
                        f"{MAX_DETAIL}).")
async def get_library(library_id: str, services: ServicesDep,
                      offset: Annotated[int, Query(ge=0, le=1 << 20)] = 0,
                      limit: Annotated[int, Query(ge=1, le=MAX_DETAIL)] = MAX_DETAIL
                      ) -> Response:
    entry = library_entry(services, library_id)
    body = await services.compute("library_detail", str(entry.path), entry.header(), offset,
                                  limit)
    return Response(body, media_type="application/json")


def _check_reach(model: CompassGait, spec: LibrarySpec) -> None:
    for i, (length, height) in enumerate(spec.configurations):
        if math.hypot(length, height) >= 2 * model.leg_length:
            raise InputError(f"configuration {i} ({length}, {height}) m is beyond the reach of "
                             f"legs of length {model.leg_length} m", ("body", "spec"))


@router.post("", response_model=JobInfo, status_code=202,
             responses=error_responses(413, 422, 429, 503),
             summary="Build a library (a job)",
             description="A library for any walker: for a compass gait (a compass preset or "
                         "compass parameters) gaitcore.build_library from `spec` (a "
                         "LibrarySpec: at most 64 configurations, 8 shapes, grid 51–2001), "
                         "progress counting the primitives analysed; for any other walker "
                         "(RABBIT, links, a URDF) gaitcore.build_walker_library from "
                         "`walker_spec` (a GaitLibrarySpec), progress counting first the "
                         "optimal flat gaits (one per step length), then the primitives. "
                         "When it succeeds the library is listed by GET /api/libraries "
                         "with its walker, under the id of the job's stored result (its "
                         "LibraryInfo, GET /api/results/{result_id}.json). The server "
                         "keeps a bounded number of built libraries, oldest removed first. "
                         "A build whose estimated time exceeds its time limit is refused "
                         "(422 at `spec` or `walker_spec`) with the estimate and what to "
                         "shrink; a walker (a URDF document) is built in a worker first.")
async def build(body: Annotated[LibraryRequest, Body(openapi_examples=EXAMPLES)],
                services: ServicesDep) -> JobInfo:
    limit = job_time_limit(services, body.time_limit)
    compass = compass_of(body.model)
    spec: LibrarySpec | GaitLibrarySpec
    model: CompassGait | Walker
    if compass is not None:
        with core_input(("body", "spec")):
            spec = body.compass_spec()
            _check_reach(compass, spec)
        model = compass
        field, shrink = "spec", "use fewer configurations or shapes, a coarser grid"
    else:
        walker = await services.walker(body.model)
        if walker.mirror is None:
            raise InputError(f"walker {walker.name!r} has no mirror data: a foot strike "
                             "cannot relabel it, so it cannot walk a library's steps",
                             ("body", "model"))
        with core_input(("body", "walker_spec")):
            spec = body.general_spec()
        model = walker
        field, shrink = "walker_spec", ("use fewer step lengths (one optimal gait each), "
                                        "height changes or shapes, a coarser grid")
    kind, units, what = library_job(spec)
    require_fits(kind, units, limit, f"{what}; {shrink}, or a longer time_limit "
                 "(GET /api/jobs/limits)", ("body", field))
    library_id = new_id()
    preset = body.model if isinstance(body.model, str) else (
        None if isinstance(model, CompassGait) else model.name)
    name = body.name or describe(preset, spec)
    header = {"id": library_id, "name": name, "origin": "job", "created_at": time.time()}
    # Registered when the job succeeds by the "library" job hook (LibraryRegistry.add_built),
    # which also runs for a job re-queued after a restart.
    path = str(services.libraries.new_path(library_id))
    return submit_job(services, "library", "library_build", (model, spec, path, header,
                                                             library_id), limit)
