"""Picklable recipes for the controllers and for a start on a constraint.

A :class:`gaitcore.ConstraintController` or :class:`gaitcore.HZDController` holds the
model's compiled data and does not travel well between processes, so a request carries
these recipes to the worker, which calls them with the model to make the controller and
the initial state there.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from gaitcore import (
    CompassGait,
    Constraint,
    ConstraintController,
    HZDController,
    JointPD,
    VirtualConstraint,
    Walker,
    as_walker,
    on_constraint_state,
)

#: A gain or limit: one number for every motor, or one per motor.
Gains = float | tuple[float, ...]


@dataclass(frozen=True, eq=False)
class VHCFactory:
    """``model -> ConstraintController`` with these constraints and gains."""

    constraints: tuple[Constraint, ...]
    kp: float
    kd: float
    u_max: float | None
    cycle: bool

    def __call__(self, model: CompassGait) -> ConstraintController:
        return ConstraintController(model, self.constraints, kp=self.kp, kd=self.kd,
                                    u_max=self.u_max, cycle=self.cycle)

    def constraint_for(self, index: int) -> Constraint:
        """Step ``index``'s constraint, as :meth:`ConstraintController.constraint_for`."""
        n = len(self.constraints)
        return self.constraints[index % n if self.cycle else min(index, n - 1)]


@dataclass(frozen=True, eq=False)
class HZDFactory:
    """``model -> HZDController`` with these constraints (one per step, then the last)
    and gains; a compass gait is controlled as its two-link walker (``as_walker``), the
    walker the simulation then runs."""

    constraints: tuple[VirtualConstraint, ...]
    kp: float
    kd: float
    u_max: Gains | None

    def __call__(self, model: CompassGait | Walker) -> HZDController:
        return HZDController(as_walker(model), self.constraints, kp=self.kp, kd=self.kd,
                             u_max=self.u_max)

    def constraint_for(self, index: int) -> VirtualConstraint:
        """Step ``index``'s constraint, as :meth:`HZDController.on_step` picks it."""
        return self.constraints[min(index, len(self.constraints) - 1)]


@dataclass(frozen=True)
class PDFactory:
    """``model -> JointPD`` on the walker's actuated joints."""

    target: Gains
    kp: Gains
    kd: Gains
    u_max: Gains | None

    def __call__(self, model: CompassGait | Walker) -> JointPD:
        return JointPD(self.target, self.kp, self.kd, self.u_max)


@dataclass(frozen=True)
class OnConstraintStart:
    """:func:`gaitcore.on_constraint_state` on the first constraint, followed by the
    second (``z0`` None: their restricted fixed point ``Z*``); gaitcore's ValueError
    names the request's field, ``start.z0``."""

    first: Constraint | VirtualConstraint
    second: Constraint | VirtualConstraint
    z0: float | None

    def __call__(self, model: CompassGait | Walker) -> tuple[np.ndarray, np.ndarray]:
        try:
            return on_constraint_state(model, self.first, self.second,  # type: ignore[arg-type]  # a pair of one kind (the request's controller)
                                       z0=self.z0)
        except ValueError as exc:
            raise ValueError(f"start.{exc}") from exc
