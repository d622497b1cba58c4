"""Controllers in requests: a discriminated union on ``kind``, so more kinds slot in.

``build`` returns a picklable factory ``model -> controller`` (or None, passive): the
controller is made inside the worker process that runs the simulation, because a
controller may hold closures that do not pickle.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Annotated, Literal

from pydantic import Field

from gaitcore import CompassGait
from server.schemas.common import Request

ControllerFactory = Callable[[CompassGait], object] | None


class PassiveController(Request):
    """No hip torque: the passive walker."""

    kind: Literal["passive"]

    def build(self, model: CompassGait) -> ControllerFactory:
        return None


ControllerSpec = Annotated[PassiveController, Field(discriminator="kind")]
