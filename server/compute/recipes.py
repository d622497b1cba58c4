"""Picklable recipes for the constraint controller and for a start on a constraint.

A :class:`gaitcore.ConstraintController` holds a closure (the model's compiled vector
field) and does not pickle, so a request carries these recipes to the worker, which
calls them with the model to make the controller and the initial state there.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from gaitcore import CompassGait, Constraint, ConstraintController, on_constraint_state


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


@dataclass(frozen=True)
class OnConstraintStart:
    """:func:`gaitcore.on_constraint_state` on the first constraint, followed by the
    second (``z0`` None: their restricted fixed point ``Z*``); gaitcore's ValueError
    names the request's field, ``start.z0``."""

    first: Constraint
    second: Constraint
    z0: float | None

    def __call__(self, model: CompassGait) -> tuple[np.ndarray, np.ndarray]:
        try:
            return on_constraint_state(model, self.first, self.second, z0=self.z0)
        except ValueError as exc:
            raise ValueError(f"start.{exc}") from exc
