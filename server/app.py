"""Application factory: ``create_app()`` builds the FastAPI app with its routers."""

from __future__ import annotations

from fastapi import FastAPI

from gaitcore import __version__
from server.routes import meta


def create_app() -> FastAPI:
    app = FastAPI(title="Gait explorer", version=__version__,
                  description="Compass-gait dynamics, simulation and limit cycles over HTTP.")
    app.include_router(meta.router, prefix="/api")
    return app
