"""The explorer's HTTP layer: a FastAPI app over :mod:`gaitcore` (no physics here)."""

from server.app import create_app

__all__ = ["create_app"]
