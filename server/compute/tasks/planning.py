"""Planning work in worker processes: build, read and use primitive libraries.

Libraries travel as ``.npz`` paths, never pickled per request: each worker loads a file
once and keeps the few it used last (:func:`library_at`), together with what gaitcore
caches on the library (interval trees, viable speeds), so a plan costs only its search.
A file is known by its path, size and modification time, so a library rebuilt under the
same path is read again.

A library is the compass gait's (gaitcore.build_library) or any other walker's
(gaitcore.build_walker_library, after its optimal flat gaits); plans, executions and the
viability map are gaitcore's for both. A request naming a walker is checked against the
library's own (:func:`run_library_walker`: gaitcore's sentence names both).
"""

from __future__ import annotations

import math
import os
import time
from collections import OrderedDict
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

from gaitcore import (
    CompassGait,
    GaitLibrarySpec,
    LibrarySpec,
    PlanStart,
    PrimitiveLibrary,
    Terrain,
    Walker,
    build_library,
    build_walker_library,
    execute,
    plan,
)
from gaitcore.planning.walker_library import optimal_gaits
from server.api.convert import (
    TRAJECTORY_COLUMNS,
    Output,
    WalkContext,
    trajectory_table,
    walker_columns,
)
from server.api.schemas.library import LibraryDetail, LibraryInfo, library_summary
from server.api.schemas.plan import ExecutionResult, GoalSpec, PlanResult, StartRecipe
from server.api.schemas.walker import CompassWalker, LinksWalker, UrdfWalker, build_walker
from server.compute.progress import Progress, Reporter

#: The CSV columns of a plan: one row per step.
PLAN_COLUMNS = ("step", "primitive", "start_configuration", "end_configuration", "shape",
                "step_length", "height_change", "foothold_x", "foothold_y", "z_plus",
                "z_minus", "z_lo", "z_hi", "energy", "step_time")
#: Libraries a worker keeps loaded (the default, and the last few others used).
CACHED_LIBRARIES = 3

_loaded: OrderedDict[tuple[str, int, int], PrimitiveLibrary] = OrderedDict()


def library_at(path: str) -> PrimitiveLibrary:
    """The library in ``path``, from this worker's cache when the file is unchanged."""
    try:
        st = os.stat(path)
    except FileNotFoundError as exc:
        raise ValueError("the library's file is gone: it was evicted while this request "
                         "waited; list them again (GET /api/libraries)") from exc
    key = (path, st.st_size, st.st_mtime_ns)
    lib = _loaded.get(key)
    if lib is None:
        lib = PrimitiveLibrary.load(path)
        _loaded[key] = lib
        while len(_loaded) > CACHED_LIBRARIES:
            _loaded.popitem(last=False)
    _loaded.move_to_end(key)
    return lib


def resolve_start(lib: PrimitiveLibrary, recipe: StartRecipe) -> PlanStart:
    """The recipe's configuration and entry speed in this library (ValueError naming the
    field when the library has no such configuration or no default speed)."""
    n = len(lib.configurations)
    if recipe.configuration is not None:
        if recipe.configuration >= n:
            raise ValueError(f"start.configuration must be an index in [0, {n - 1}] for this "
                             f"library, got {recipe.configuration}")
        c = recipe.configuration
    else:
        found = lib.configuration_of(recipe.step_length, recipe.height_change)
        if found is None:
            raise ValueError(f"start: the library has no configuration with step_length "
                             f"{recipe.step_length} m and height_change {recipe.height_change} "
                             f"m; its configurations: {lib.configurations.tolist()}")
        c = found
    z = recipe.z
    if z is None:
        k = np.flatnonzero((lib.start == c) & (lib.end == c) & lib.feasible)
        lo = float(lib.z_lo[k].max()) if k.size else math.inf
        hi = float(lib.z_hi[k].min()) if k.size else -math.inf
        if not (lo <= hi and math.isfinite(hi)):
            raise ValueError(f"start.z: the intervals of the primitives that repeat "
                             f"configuration {c} have no bounded intersection, so there is "
                             "no default speed; give start.z")
        z = 0.5 * (lo + hi)
    return PlanStart(recipe.x, c, z)


def run_library_build(model: CompassGait | Walker, spec: LibrarySpec | GaitLibrarySpec,
                      path: str, header: dict[str, Any], result_id: str,
                      progress: Progress | None = None) -> Output:
    """gaitcore.build_library (a compass gait) or, for any other walker, its optimal flat
    gaits then gaitcore.build_walker_library, in this process (workers are daemons: no
    children); saved to ``path`` through a temporary file, so a cancelled build leaves no
    library. ``header``: the LibraryInfo fields besides the library's own; ``result_id``
    is its id."""
    if isinstance(model, Walker):
        assert isinstance(spec, GaitLibrarySpec)
        gaits = optimal_gaits(model, spec, progress=Reporter(progress, "gaits"))
        lib = build_walker_library(model, spec, gaits=gaits, workers=1,
                                   progress=Reporter(progress, "primitives"))
    else:
        assert isinstance(spec, LibrarySpec)
        lib = build_library(model, spec, workers=1, progress=Reporter(progress, "primitives"))
    tmp = Path(f"{path}.{os.getpid()}.partial")
    lib.save(tmp)
    os.replace(tmp, path)
    return library_output(lib, header)


def library_output(lib: PrimitiveLibrary, header: dict[str, Any]) -> Output:
    """A built library as a stored result (its LibraryInfo); the summary carries the
    fields the registry keeps."""
    summary = library_summary(lib)
    body = LibraryInfo.from_core(lib, header)
    configs = lib.configurations
    table = np.column_stack([np.arange(len(configs)), configs, lib.delta])
    message = f"built {len(lib)} primitives, {summary['feasible']} feasible"
    return Output("library", body.__pydantic_serializer__.to_json(body),
                  ("configuration", "step_length", "height_change", "delta"), table,
                  {"status": "built", "message": message, "library": summary})


def run_library_check(path: str, model: CompassGait, spec: LibrarySpec,
                      progress: Progress | None = None) -> dict[str, Any] | None:
    """The summary of the library in ``path`` if it was built for ``model`` and ``spec``
    (a cached default library), else None."""
    try:
        lib = library_at(path)
    except (OSError, ValueError, KeyError):
        return None
    if lib.model != model or lib.spec != spec:
        return None
    return library_summary(lib)


def run_library_walker(path: str, walker: str | CompassWalker | LinksWalker | UrdfWalker,
                       progress: Progress | None = None) -> str | None:
    """None if the library in ``path`` was made for ``walker``, else gaitcore's sentence
    naming both walkers; a walker spec gaitcore rejects raises its ValueError."""
    lib, built = library_at(path), build_walker(walker)
    try:
        lib.check_walker(built)
    except ValueError as exc:
        return str(exc)
    return None


def run_library_detail(path: str, header: dict[str, Any], offset: int, limit: int,
                       progress: Progress | None = None) -> bytes:
    body = LibraryDetail.from_core(library_at(path), header, offset, limit)
    return body.__pydantic_serializer__.to_json(body)


def run_plan(path: str, library_id: str, terrain: Terrain, start: StartRecipe, goal: GoalSpec,
             options: dict[str, Any], result_id: str, progress: Progress | None = None
             ) -> Output:
    """gaitcore.plan from the resolved start."""
    lib = library_at(path)
    s = resolve_start(lib, start)
    p = plan(lib, terrain, s, goal.build(), **options)
    body = PlanResult.from_core(p, lib, library_id, s, goal, result_id)
    ks = p.primitives
    n, ends = ks.size, lib.end[ks]
    table = np.column_stack([np.arange(n), ks, lib.start[ks], ends, lib.shape[ks],
                             lib.configurations[ends].reshape(n, 2),
                             p.footholds[1:].reshape(n, 2), p.z_plus, p.z_minus, lib.z_lo[ks],
                             lib.z_hi[ks], p.energy, p.step_times]).reshape(n, len(PLAN_COLUMNS))
    return Output("plan", body.__pydantic_serializer__.to_json(body), PLAN_COLUMNS, table,
                  {"status": p.status.value, "message": p.message, "steps": n})


def run_execute(path: str, library_id: str, terrain: Terrain, start: StartRecipe,
                goal: GoalSpec, options: dict[str, Any], result_id: str,
                progress: Progress | None = None) -> Output:
    """gaitcore.planning.execute, reporting every executed step."""
    lib = library_at(path)
    s = resolve_start(lib, start)
    t0 = time.monotonic()

    def stepped(done: int, x: float) -> None:
        if progress is not None:
            progress({"unit": "steps", "done": done, "total": goal.steps, "t": None,
                      "elapsed": time.monotonic() - t0})

    run = execute(lib, terrain, s, goal.build(), progress=stepped, **options)
    body = ExecutionResult.from_core(run, lib, library_id, s, goal, options["planner"],
                                     options["horizon"], result_id)
    # The table is the joined walk's samples, so the 3D view plays it with its footholds.
    columns = (TRAJECTORY_COLUMNS if isinstance(lib.model, CompassGait)
               else walker_columns(lib.model))
    table = trajectory_table(run.simulation, lib.model).reshape(-1, len(columns))
    return Output("execution", body.__pydantic_serializer__.to_json(body), columns,
                  table, {"status": run.status.value, "message": run.message,
                          "steps": len(run.steps)},
                  WalkContext(lib.model, run.terrain, np.asarray(run.footholds, dtype=float)))


TASKS: dict[str, Callable[..., Any]] = {
    "library_build": run_library_build, "library_check": run_library_check,
    "library_detail": run_library_detail, "library_walker": run_library_walker,
    "plan": run_plan, "plan_execute": run_execute,
}
