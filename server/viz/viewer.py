"""The 3D view in the app: the viz service as configured, and stored walks for it.

The result store keeps what workers built (JSON, a table); the table of a simulation or
of a plan execution already holds the samples the view plays (``t, step, q, dq,
energy, stance_foot``), and its :class:`~server.api.convert.WalkContext` the model and
terrain (and, for an execution, the footholds walked, which the view marks), so
:func:`stored_walk` rebuilds a light, Simulation-like object from them: nothing extra is
kept, and the store's size bound covers it.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np
from fastapi import APIRouter, HTTPException
from fastapi.routing import APIRoute

from gaitcore import CompassGait, Terrain
from server.api.convert import TRAJECTORY_COLUMNS, Output
from server.api.errors import json_error_responses
from server.settings import Settings
from server.state.results import ResultStore
from server.viz.routes import Exporter, make_router
from server.viz.service import VizService

DISABLED = ("the live 3D view is disabled on this server (started with --no-viz or "
            "GAIT_EXPLORER_VIZ_ENABLED=0); exports still work: "
            "GET /api/viz/export/{result_id}.viser or .html")


#: Live playback rate in the explorer: the browser renders between frames anyway, and
#: under software WebGL (many laptops, CI) it cannot draw 60 a second.
APP_FPS = 30.0


class AppViz(VizService):
    """The viz service with the app's settings; when disabled it never starts and
    :meth:`show` says so (the route makes that a 409)."""

    def __init__(self, settings: Settings):
        super().__init__(settings.viz_host, settings.viz_port, fps=APP_FPS)
        self.enabled = settings.viz_enabled

    def start(self) -> None:
        if self.enabled:
            super().start()

    def show(self, result: Any, client_id: int | None = None, **kwargs: Any) -> list[int]:
        if not self.enabled:
            raise RuntimeError(DISABLED)
        return super().show(result, client_id, **kwargs)

    def set_visible(self, session: str, visible: bool) -> list[int]:
        if not self.enabled:
            raise RuntimeError(DISABLED)
        return super().set_visible(session, visible)


@dataclass(frozen=True, eq=False)
class Samples:
    """The sample arrays of a :class:`gaitcore.Simulation`, read back from a table."""

    t: np.ndarray
    step: np.ndarray
    q: np.ndarray
    dq: np.ndarray
    energy: np.ndarray
    stance_foot: np.ndarray
    status: str
    message: str


@dataclass(frozen=True, eq=False)
class StoredWalk:
    """A :class:`server.viz.service.VizSource`."""

    simulation: Samples
    terrain: Terrain
    model: CompassGait
    footholds: np.ndarray | None


def stored_walk(out: Output) -> StoredWalk:
    assert out.walk is not None
    source = out.table if out.walk.samples is None else out.walk.samples
    # Samples stored before the trajectory gained Drake's columns hold the first ones.
    columns = (out.columns if out.walk.samples is None
               else TRAJECTORY_COLUMNS[:np.shape(source)[-1]])
    col = {name: i for i, name in enumerate(columns)}
    table = source.reshape(-1, len(columns))

    def cols(*names: str) -> np.ndarray:
        return table[:, [col[n] for n in names]]

    samples = Samples(t=table[:, col["t"]], step=table[:, col["step"]],
                      q=cols("q1", "q2"), dq=cols("dq1", "dq2"), energy=table[:, col["energy"]],
                      stance_foot=cols("stance_foot_x", "stance_foot_y"),
                      status=str(out.summary.get("status", "")),
                      message=str(out.summary.get("message", "")))
    return StoredWalk(samples, out.walk.terrain, out.walk.model, out.walk.footholds)


def walk_lookup(store: Callable[[], ResultStore]) -> Callable[[str], StoredWalk]:
    """``lookup(result_id)`` for :func:`server.viz.routes.make_router`: KeyError (404) for
    an unknown id, 422 for a stored result that is not a walk."""

    def lookup(result_id: str) -> StoredWalk:
        out = store().get(result_id)
        if out is None:
            raise KeyError(result_id)
        if out.walk is None:
            hint = (": walk it with POST /api/plan/execute" if out.kind == "plan" else "")
            raise HTTPException(422, f"result {result_id!r} is a {out.kind.replace('_', ' ')}, "
                                     "not a walk: only simulations, plan executions and "
                                     f"converged limit cycles can be shown{hint}")
        return stored_walk(out)

    return lookup


SHOW_EXAMPLES = {
    "all": {"summary": "Show a stored simulation to every open viewer",
            "value": {"result_id": "<result_id of a POST /api/simulate response>"}},
    "cycle": {"summary": "Show a limit cycle (a few periods from its fixed point)",
              "value": {"result_id": "<result_id of a POST /api/limit-cycle response>"}},
    "execution": {"summary": "Show a plan execution, with its footholds",
                  "value": {"result_id": "<result_id of a POST /api/plan/execute job>"}},
}


VISIBILITY_EXAMPLES = {
    "hidden": {"summary": "A page's view went off-screen: pause its playback",
               "value": {"session": "c0ffee0123456789abcdef01", "visible": False}},
}


def viz_router(service: VizService, store: Callable[[], ResultStore],
               exporter: Exporter | None = None) -> APIRouter:
    """viz's router, with its error responses and an example documented."""
    router = make_router(service, walk_lookup(store), exporter)
    for route in router.routes:
        assert isinstance(route, APIRoute)  # make_router's routes are all HTTP routes
        path = getattr(route, "path", "")
        if path.endswith("/show"):
            route.responses.update(json_error_responses(404, 409, 422))
            route.openapi_extra = {"requestBody": {"content": {"application/json": {
                "examples": SHOW_EXAMPLES}}}}
        elif path.endswith("/visibility"):
            route.responses.update(json_error_responses(409, 422))
            route.openapi_extra = {"requestBody": {"content": {"application/json": {
                "examples": VISIBILITY_EXAMPLES}}}}
        elif "/export/" in path:
            route.responses.update(json_error_responses(404, 422))
    return router
