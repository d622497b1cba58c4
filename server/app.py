"""Application factory: ``create_app()`` builds the FastAPI app with its routers.

The lifespan opens the database (SQLite in the data directory, or ``database_url``; the
migrations bring it up to date), starts the worker processes (and warms them up with a
one-step walk), the result store, the job manager (marking jobs a restart cut off as
``interrupted``), the default primitive library (read from the data directory, or built
there once) and the live 3D view; nothing is computed at import. The browser UI is
mounted at ``/`` after every API route. In front of every route:
:class:`server.api.access.Access` (host allow-list, token, owner identity) and the body
limit.
"""

from __future__ import annotations

import gc
from collections.abc import AsyncIterator
from contextlib import asynccontextmanager

from fastapi import FastAPI
from fastapi.middleware.cors import CORSMiddleware

from gaitcore import __version__
from server.api.access import Access
from server.api.docs import install_docs
from server.api.errors import BodyLimit, install_error_handlers
from server.api.routes import (
    analysis,
    constraints,
    dynamics,
    gaits,
    jobs,
    libraries,
    limit_cycle,
    meta,
    plan,
    results,
    simulate,
    terrain,
    walkers,
    zero_dynamics,
)
from server.api.ui import install_ui
from server.compute.exports import make_exporter
from server.services import Services
from server.settings import Settings
from server.viz.viewer import AppViz, viz_router

DESCRIPTION = """Compass-gait dynamics, hybrid simulation, limit cycles and terrain over HTTP.

Every computation is gaitcore's; this layer validates, runs the work in worker processes
and converts. Bad input is a 422 whose `message` names the field and its bound. Long runs
are jobs (`POST /api/jobs/simulate`, `POST /api/jobs/limit-cycle`) with progress as
server-sent events, cancellation and a time limit. Results are kept for download as JSON
or CSV (`GET /api/results/{id}.json|.csv`) in a store bounded by size, across restarts.

Every client has an owner identity: the `X-Client-Id` header (a random string of 8–128
letters, digits, `-`, `_`; keep it secret), or the `gait_client` cookie the server sets.
`GET /api/jobs` lists, and `DELETE /api/jobs/{id}` cancels, only the caller's jobs; each
client may have a few jobs active at once. A job that a restart cut off is `interrupted`;
`POST /api/jobs/{id}/requeue` runs it again. A server started with a token
(`--auth-token`) wants `Authorization: Bearer <token>`. Requests that would wait longer
than the request time limit get 503 with `Retry-After`; work that cannot finish within its
time limit is refused (422) with the estimate.

Virtual constraints: `POST /api/constraints/evaluate` samples one, `POST /api/zero-dynamics`
gives its closed-form zero dynamics, limits and periodic gait; the `vhc` controller walks
them.

Planning: `GET /api/libraries` lists the motion-primitive libraries (a default one for the
heavy-hip walker; `POST /api/libraries` builds more as a job), `POST /api/plan` plans
footsteps over a terrain with one of the planners of `GET /api/plan/planners`, and
`POST /api/plan/execute` walks a plan in the full simulation with a receding horizon (a
job). A stored walk or execution plays in the live 3D view (`POST /api/viz/show`, viewer
at the `url` of `GET /api/viz`) or downloads as a recording
(`GET /api/viz/export/{id}.viser|.html`).

Any walker: `GET /api/walkers` describes the presets (links, motors, masses, parameters
with units and bounds, a drawing), `POST /api/walkers/describe` any walker (a preset name,
compass parameters, links or a URDF document), and `POST /api/gaits/optimize` finds an
optimal periodic gait of one for a speed (a job).

Analysis at scale, each a job: `POST /api/analysis/bifurcation` (the passive gait's
period-doubling diagram over a range of slopes), `POST /api/analysis/basin` (the basin of
attraction of a limit cycle on a grid of post-impact rates) and
`POST /api/analysis/shape-sweep` (admissible-interval widths over a grid of Bézier shapes);
grids are capped, results download as JSON or CSV.
"""


def create_app(settings: Settings | None = None, *,
               cors_origins: tuple[str, ...] | list[str] | None = None) -> FastAPI:
    """The gait explorer's API.

    Args:
        settings: limits and switches; default :meth:`Settings.from_env`.
        cors_origins: overrides ``settings.cors_origins`` (CORS is off when empty).
    """
    settings = Settings.from_env() if settings is None else settings
    if cors_origins is not None:
        settings = Settings(**{**settings.__dict__, "cors_origins": tuple(cors_origins)})

    viz = AppViz(settings)

    @asynccontextmanager
    async def lifespan(app: FastAPI) -> AsyncIterator[None]:
        services = Services.create(settings, viz)
        try:
            await services.start()
            # What start-up made lives as long as the server: kept out of the collector's
            # full passes, which would otherwise traverse it all (tens of ms on the event
            # loop) every so many requests.
            gc.freeze()
            app.state.services = services
            app.state.drain = services.drain
            yield
        finally:
            await services.close()

    app = FastAPI(title="Gait explorer", version=__version__, description=DESCRIPTION,
                  lifespan=lifespan, docs_url=None, redoc_url=None)
    app.state.settings = settings
    if settings.cors_origins:
        app.add_middleware(CORSMiddleware, allow_origins=list(settings.cors_origins),
                           allow_methods=["GET", "POST", "DELETE"], allow_headers=["*"])
    app.add_middleware(BodyLimit, max_body_bytes=settings.max_body_bytes,
                       timeout=settings.body_timeout)
    app.add_middleware(Access, settings=settings)  # outermost: host, token, owner
    install_error_handlers(app)
    for module in (meta, dynamics, constraints, zero_dynamics, simulate, limit_cycle, terrain,
                   libraries, plan, analysis, jobs, results, walkers, gaits):
        app.include_router(module.router, prefix="/api")
    app.include_router(viz_router(viz, lambda: app.state.services.store,
                                  make_exporter(lambda: app.state.services)), prefix="/api")
    install_docs(app)
    install_ui(app, settings)
    return app
