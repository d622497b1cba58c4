"""Walker descriptions and gait optimisation in worker processes.

``describe_walker`` builds any walker spec (a URDF is parsed here, not in the event loop)
and returns its description as JSON bytes; ``walker_presets`` does so for every preset.
``optimize_gait`` runs gaitcore.optimize_gait, reporting SLSQP iterations as progress
through the optimiser's ``callback``; the result (a status, never an exception) is stored
for download.
"""

from __future__ import annotations

import json
import math
from collections.abc import Callable
from typing import Any

import numpy as np

from gaitcore import WALKERS, Walker, optimize_gait, walker_preset
from server.api.convert import Output
from server.api.schemas.gaits import OptimizeResult
from server.api.schemas.walker import CompassWalker, LinksWalker, UrdfWalker, build_walker
from server.api.schemas.walker_description import WalkerDescription, preset_text
from server.compute.progress import Progress, Reporter

SPEC_TEXT = {CompassWalker: "A compass gait from its parameters (two legs, a hip mass).",
             LinksWalker: "A planar walker from its links.",
             UrdfWalker: "A planar walker read from a URDF document."}


def run_describe_walker(spec: str | CompassWalker | LinksWalker | UrdfWalker,
                        q: list[float] | None, progress: Progress | None = None) -> bytes:
    """The description (drawing, parameters) of any walker spec, as JSON."""
    walker = build_walker(spec)
    if isinstance(spec, str):
        out = WalkerDescription.from_core(walker, spec, preset_text(spec), q)
    else:
        out = WalkerDescription.from_core(walker, None, SPEC_TEXT[type(spec)], q)
    return out.model_dump_json().encode()


def run_walker_presets(progress: Progress | None = None) -> bytes:
    """Every preset's description, as a JSON list."""
    items = [WalkerDescription.from_core(walker_preset(name), name, preset_text(name))
             .model_dump(mode="json") for name in WALKERS]
    return json.dumps(items, ensure_ascii=False).encode()


def run_build_walker(spec: str | CompassWalker | LinksWalker | UrdfWalker,
                     progress: Progress | None = None) -> Walker:
    """The walker of a spec (gaitcore's ValueError for what it rejects)."""
    return build_walker(spec)


def run_optimize_gait(walker: Walker, options: dict[str, Any], request: dict[str, Any] | None,
                      result_id: str, progress: Progress | None = None) -> Output:
    """gaitcore.optimize_gait; progress counts SLSQP iterations (both stages)."""
    report = Reporter(progress, "iterations")
    done = [0]

    def on_iteration(k: int) -> None:
        done[0] = k
        report(k)

    report(0)
    gait = optimize_gait(walker, callback=on_iteration, **options)
    report.last = -math.inf  # the final count always goes out
    report(done[0])
    return gait_output(OptimizeResult.from_core(gait, walker.name, options["cost"], result_id,
                                           request))



def gait_output(result: OptimizeResult) -> Output:
    """The stored result: its JSON, and the coefficients as a table (empty without a gait)."""
    c = result.constraint
    if c is None:
        columns: tuple[str, ...] = ("output",)
        table = np.zeros((0, 1))
    else:
        columns = ("output", *(f"alpha_{k}" for k in range(c.degree + 1)))
        table = np.column_stack([np.arange(len(c.coefficients)), np.array(c.coefficients)])
    summary = {"status": result.status, "message": result.reason}
    return Output("gait_optimize", result.model_dump_json().encode(), columns, table, summary)


TASKS: dict[str, Callable[..., Any]] = {
    "describe_walker": run_describe_walker, "walker_presets": run_walker_presets,
    "build_walker": run_build_walker, "optimize_gait": run_optimize_gait,
}
