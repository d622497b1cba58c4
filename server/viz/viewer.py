"""The 3D view in the app: the viz service as configured, and stored walks for it.

A walk is shown from its arrays as the result store keeps them
(:meth:`server.state.results.ResultStore.walk`: the samples by name, the model, terrain
and, for a plan execution, the footholds walked, which the view marks) — neither the
response body nor the CSV table is read back. A fresh simulation is shown straight from
the worker's :class:`~server.api.convert.Output` in memory (:func:`show_output`), when its
request names the page's session (``POST /api/simulate?show=<session>``), so the page
need not send the id back.
"""

from __future__ import annotations

import asyncio
import logging
from collections.abc import Callable
from typing import Any

from fastapi import APIRouter, HTTPException
from fastapi.routing import APIRoute

from server.api.convert import Output
from server.api.errors import json_error_responses
from server.settings import Settings
from server.state.results import NotAWalkError, ResultStore, StoredWalk, stored_walk
from server.viz.routes import Exporter, make_router
from server.viz.service import VizService

log = logging.getLogger("server.viz")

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


def walk_lookup(store: Callable[[], ResultStore]) -> Callable[[str], StoredWalk]:
    """``lookup(result_id)`` for :func:`server.viz.routes.make_router`: KeyError (404) for
    an unknown id, 422 for a stored result that is not a walk."""

    def lookup(result_id: str) -> StoredWalk:
        try:
            walk = store().walk(result_id)
        except NotAWalkError as exc:
            hint = (": walk it with POST /api/plan/execute" if exc.kind == "plan" else "")
            raise HTTPException(422, f"{exc}: only simulations, plan executions and "
                                     f"converged limit cycles can be shown{hint}") from None
        if walk is None:
            raise KeyError(result_id)
        return walk

    return lookup


async def show_output(viz: VizService, out: Output, session: str) -> list[int]:
    """Show a fresh walk (in memory) to one page's viewers; the clients it went to. A view
    that is off or not running shows nothing (the walk is still the response)."""
    if out.walk is None:
        return []
    try:
        return await asyncio.to_thread(viz.show, stored_walk(out), None, session=session)
    except (RuntimeError, ValueError) as exc:
        log.info("walk %s not shown in the 3D view: %s", out.summary.get("status"), exc)
        return []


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
        if not isinstance(route, APIRoute):
            continue
        path = route.path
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
