"""Controllers in requests: a discriminated union on ``kind``, so more kinds slot in.

``build`` returns a picklable factory ``model -> controller`` (or None, passive): the
controller is made inside the worker process that runs the simulation, because a
controller may hold closures that do not pickle (:mod:`server.compute.recipes`).

- ``passive``: no torque, any walker;
- ``vhc``: the compass gait's constraint controller ``y = q2 − φ(q1)``
  (gaitcore.ConstraintController), compass walkers only;
- ``joint_pd``: PD on every actuated joint (gaitcore.JointPD), any walker;
- ``hzd``: feedback linearisation of a walker's outputs ``y = H₀ q − h_d(θ)``
  (gaitcore.HZDController), any walker; its ``constraint`` is an optimised gait's.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Annotated, Literal

import numpy as np
from pydantic import Field, model_validator

from gaitcore import CompassGait, Walker, as_walker
from server.api.schemas.common import Angle, Request
from server.api.schemas.constraint import ConstraintSpec
from server.api.schemas.outputs import MAX_COORDINATES, OutputsSpec
from server.compute.recipes import Gains, HZDFactory, PDFactory, VHCFactory

ControllerFactory = Callable[[CompassGait | Walker], object] | None

#: Most constraints in one controller's sequence.
MAX_CONSTRAINTS = 1000

Gain = Annotated[float, Field(ge=0.0, le=1e5)]
Limit = Annotated[float, Field(gt=0.0, le=1e5)]
#: One per motor.
Angles = Annotated[list[Angle], Field(min_length=1, max_length=MAX_COORDINATES)]
GainList = Annotated[list[Gain], Field(min_length=1, max_length=MAX_COORDINATES)]
Limits = Annotated[list[Limit], Field(min_length=1, max_length=MAX_COORDINATES)]


def _per_motor(value: float | list[float] | None) -> Gains | None:
    return tuple(value) if isinstance(value, list) else value


class PassiveController(Request):
    """No torque: the passive walker."""

    kind: Literal["passive"]

    def build(self, model: CompassGait | Walker) -> ControllerFactory:
        return None


class VHCController(Request):
    """Feedback linearisation of ``y = q2 − φ(q1)`` with ``ÿ = −kp y − kd ẏ``
    (gaitcore.ConstraintController): one constraint every step, or one per step. The
    compass gait's only; any other walker: kind 'hzd'."""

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

    def build(self, model: CompassGait | Walker) -> VHCFactory:
        assert isinstance(model, CompassGait)  # SimulateRequest._fits_the_walker
        specs = self.constraints
        if specs is None:
            assert self.constraint is not None  # _one_source: exactly one of the two
            specs = [self.constraint]
        return VHCFactory(tuple(s.build(model) for s in specs), self.kp, self.kd,
                          self.u_max, self.cycle)


class JointPDController(Request):
    """``u_j = kp_j (target_j − q_j) − kd_j q̇_j`` on every actuated joint, saturated at
    ``u_max_j`` (gaitcore.JointPD); each a number (every motor) or one per motor."""

    kind: Literal["joint_pd"]
    target: Angle | Angles | None = (
        Field(None, description="joint angles to hold [rad]; null: the initial state's"))
    kp: Gain | GainList = Field(
        50.0, description="[N·m/rad]")
    kd: Gain | GainList = Field(
        5.0, description="[N·m·s/rad]")
    u_max: Limit | Limits | None = (
        Field(None, description="torque limits [N·m]; null: no saturation"))

    def build(self, model: CompassGait | Walker, q0: np.ndarray | None = None) -> PDFactory:
        """The recipe; ``target`` null holds the actuated joints of ``q0``. gaitcore's
        ValueError (named ``controller``) when the lists do not fit the walker's motors."""
        joints = as_walker(model).actuated
        target = self.target
        if target is None:
            assert q0 is not None  # a PD start is always a given state (_one_start)
            target = [float(q0[j]) for j in joints]
        values = [_per_motor(v) for v in (target, self.kp, self.kd, self.u_max)]
        if isinstance(model, CompassGait):  # the hip's one motor: numbers, as JointPD's own
            values = [v[0] if isinstance(v, tuple) and len(v) == 1 else v for v in values]
        sizes = {len(v) for v in values if isinstance(v, tuple)}
        if sizes - {len(joints)}:
            raise ValueError(f"controller: target, kp, kd and u_max must be numbers or "
                             f"lists of {len(joints)} (one per motor of the walker), got "
                             f"lengths {sorted(sizes)}")
        return PDFactory(*values)  # type: ignore[arg-type]  # a number or a tuple each


class HZDControllerSpec(Request):
    """Feedback linearisation of the outputs ``y = H₀ q − h_d(c q)`` with
    ``ÿ = −kp y − kd ẏ`` (gaitcore.HZDController): one constraint every step (an
    optimised gait's ``constraint``, as POST /api/gaits/optimize returns it), or one per
    step, then the last one again."""

    kind: Literal["hzd"]
    constraint: OutputsSpec | None = Field(None, description="the outputs of every step "
                                                             "(or give constraints)")
    constraints: Annotated[list[OutputsSpec], Field(min_length=1,
                                                    max_length=MAX_CONSTRAINTS)] | None = (
        Field(None, description="step k walks constraints[k], then the last one again"))
    kp: float = Field(400.0, ge=0.0, le=1e5, description="gain on y [1/s²]")
    kd: float = Field(40.0, ge=0.0, le=1e3, description="gain on ẏ [1/s]")
    u_max: Limit | Limits | None = (
        Field(None, description="torque limits [N·m], one number or one per motor; null: "
                                "the walker's own joint limits (none where it has none)"))

    @model_validator(mode="after")
    def _one_source(self) -> HZDControllerSpec:
        if (self.constraint is None) == (self.constraints is None):
            raise ValueError("give exactly one of constraint (every step) and constraints "
                             "(one per step)")
        return self

    def build(self, model: CompassGait | Walker) -> HZDFactory:
        """The recipe, tried once on ``model``: gaitcore's ValueError (named
        ``controller.constraint``) when the outputs do not fit the walker."""
        field = "controller.constraint" if self.constraint is not None else \
            "controller.constraints"
        specs = [self.constraint] if self.constraint is not None else self.constraints
        assert specs is not None  # _one_source
        try:
            factory = HZDFactory(tuple(s.build() for s in specs if s is not None), self.kp,
                                 self.kd, _per_motor(self.u_max))
            factory(model)  # the outputs' shape against the walker's n and m
        except ValueError as exc:
            where = "controller" if str(exc).startswith("u_max") else field
            raise ValueError(f"{where}: {exc}") from exc
        return factory


ControllerSpec = Annotated[PassiveController | VHCController | JointPDController
                           | HZDControllerSpec, Field(discriminator="kind")]
#: The kinds that walk on a constraint (a start on it is possible).
CONSTRAINT_KINDS = ("vhc", "hzd")
