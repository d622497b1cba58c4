"""Controllers in requests: a discriminated union on ``kind``, so more kinds slot in.

``build`` returns a picklable factory ``model -> controller`` (or None, passive): the
controller is made inside the worker process that runs the simulation, because a
controller may hold closures that do not pickle (:mod:`server.compute.recipes`).
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Annotated, Literal

from pydantic import Field, model_validator

from gaitcore import CompassGait
from server.api.schemas.common import Request
from server.api.schemas.constraint import ConstraintSpec
from server.compute.recipes import VHCFactory

ControllerFactory = Callable[[CompassGait], object] | None

#: Most constraints in one controller's sequence.
MAX_CONSTRAINTS = 1000


class PassiveController(Request):
    """No hip torque: the passive walker."""

    kind: Literal["passive"]

    def build(self, model: CompassGait) -> ControllerFactory:
        return None


class VHCController(Request):
    """Feedback linearisation of ``y = q2 − φ(q1)`` with ``ÿ = −kp y − kd ẏ``
    (gaitcore.ConstraintController): one constraint every step, or one per step."""

    kind: Literal["vhc"]
    constraint: ConstraintSpec | None = Field(None, description="the constraint of every "
                                                                "step (or give constraints)")
    constraints: Annotated[list[ConstraintSpec], Field(min_length=1,
                                                       max_length=MAX_CONSTRAINTS)] | None = (
        Field(None, description="step k walks constraints[k], then the last one again "
                                "(or from the first again if cycle)"))
    cycle: bool = Field(False, description="repeat the sequence instead of holding its last")
    kp: float = Field(400.0, ge=0.0, le=1e5, description="gain on y [1/s²]")
    kd: float = Field(40.0, ge=0.0, le=1e3, description="gain on ẏ [1/s]; kd² ≥ 4 kp: "
                                                        "no overshoot")
    u_max: float | None = Field(None, gt=0.0, le=1e5, description="torque saturation [N·m]")

    @model_validator(mode="after")
    def _one_source(self) -> VHCController:
        if (self.constraint is None) == (self.constraints is None):
            raise ValueError("give exactly one of constraint (every step) and constraints "
                             "(one per step)")
        return self

    def build(self, model: CompassGait) -> VHCFactory:
        specs = self.constraints
        if specs is None:
            assert self.constraint is not None  # _one_source: exactly one of the two
            specs = [self.constraint]
        return VHCFactory(tuple(s.build(model) for s in specs), self.kp, self.kd,
                          self.u_max, self.cycle)


ControllerSpec = Annotated[PassiveController | VHCController, Field(discriminator="kind")]
