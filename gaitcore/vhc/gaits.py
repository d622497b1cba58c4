"""Periodic HZD gaits that work out of the box.

Each named gait is one quintic Bézier constraint, repeated every step, for the
Goswami/Drake walker (:meth:`CompassGait.goswami`: point-mass legs, 10 kg hip):

- ``"flat"`` — flat ground, 0.225 m steps; the hip torque supplies the energy the foot
  strike takes (``Ψ > 0`` because the stance leg's momentum ``α θ̇`` is larger when
  gravity accelerates it than when it decelerates it).
- ``"slope"`` — a 0.03 rad (1.7°) downhill slope, 0.4 m steps; gravity helps.

The curves are designed, not fitted: a step from feet to feet
(:func:`gaitcore.vhc.constraints.step_constraint`), an end slope and two shape offsets (the inner
coefficients ``ϑ_2, ϑ_3`` minus the straight line between ``ϑ_0`` and ``ϑ_5``), and the
start slope ``ϑ_1`` solved by :func:`gaitcore.vhc.impact_factor.make_impact_invariant` so the
foot strike lands exactly on the curve. The shape was chosen offline for a wide margin
between the fixed point and the minimum entry speed, a swing foot clear of the ground
ahead of the stance foot, ``|u|`` of a few tens of N·m and ``|F_t| < 0.6 F_n``; the
tests check the resulting fixed point against the full hybrid simulation.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from gaitcore.model.compass import CompassGait
from gaitcore.model.walker import Walker
from gaitcore.terrain.profiles import Flat, Slope, Terrain
from gaitcore.vhc.constraints import BezierConstraint, Constraint, step_constraint
from gaitcore.vhc.controller import ConstraintController
from gaitcore.vhc.hzd import hybrid_zero_dynamics
from gaitcore.vhc.impact_factor import (
    GaitStatus,
    ImpactFactor,
    RestrictedFixedPoint,
    fixed_point,
    impact_factor,
    make_impact_invariant,
)
from gaitcore.vhc.invariance import hzd_fixed_point, hzd_impact_factor
from gaitcore.vhc.outputs import VirtualConstraint
from gaitcore.vhc.zero_dynamics import ZeroDynamics, zero_dynamics


@dataclass(frozen=True, eq=False)
class HZDGait:
    """A periodic gait: one impact-invariant constraint repeated on periodic terrain.

    Attributes:
        name, description: for listings.
        model: the walker.
        terrain: :class:`Flat` or :class:`Slope`.
        constraint: the (impact-invariant) Bézier curve of every step.
        step_length: horizontal distance between the feet at impact [m].
    """

    name: str
    description: str
    model: CompassGait
    terrain: Terrain
    constraint: BezierConstraint
    step_length: float

    def zero_dynamics(self, num: int = 1001) -> ZeroDynamics:
        """The constraint's zero dynamics, forces resolved on this terrain."""
        return zero_dynamics(self.model, self.constraint, num=num,
                             normal=np.asarray(self.terrain.normal(0.0)))

    def impact_factor(self) -> ImpactFactor:
        return impact_factor(self.model, self.constraint, self.constraint)

    def fixed_point(self, num: int = 1001) -> RestrictedFixedPoint:
        """The restricted fixed point ``Z* = δ²Ψ/(1 − δ²Γ)`` and its stability."""
        return fixed_point(self.zero_dynamics(num), self.impact_factor())

    def controller(self, kp: float = 2500.0, kd: float = 100.0,
                   u_max: float | None = None) -> ConstraintController:
        """A controller that holds this gait's constraint every step."""
        return ConstraintController(self.model, self.constraint, kp=kp, kd=kd, u_max=u_max)

    def initial_state(self, z0: float | None = None) -> tuple[np.ndarray, np.ndarray]:
        """The post-impact state on the constraint with ``θ̇² = z0`` (default ``Z*``):
        :func:`on_constraint_state`."""
        return on_constraint_state(self.model, self.constraint, z0=z0)


def on_constraint_state(model: CompassGait | Walker, constraint: Constraint | VirtualConstraint,
                        next_constraint: Constraint | VirtualConstraint | None = None, *,
                        z0: float | None = None, num: int = 1001
                        ) -> tuple[np.ndarray, np.ndarray]:
    """The state at the start of ``constraint``: ``q = Φ(θ0)``, ``q̇ = Φ'(θ0) √z0``.

    ``z0`` [rad²/s²] is the entry speed ``θ̇0²``; None takes the restricted fixed point
    ``Z* = δ²Ψ / (1 − δ²Γ)`` of ``constraint`` followed by ``next_constraint`` (default:
    itself; δ of that impact), on a ``num``-point zero-dynamics grid — the post-impact
    speed of the periodic gait, so an impact-invariant constraint starts on its orbit
    (docs/theory.md §10.3, §13.3, [WGC07 §6.3]).

    ``constraint`` is a compass gait's ``q2 = φ(q1)`` (a :class:`Constraint`, ``model`` a
    :class:`CompassGait`, θ0 its first phase), or any walker's outputs (a
    :class:`VirtualConstraint` of ``model``, a :class:`Walker` or a compass gait taken as
    its two-link walker; θ0 = θ⁺, and ``Z*`` from :func:`hybrid_zero_dynamics`,
    :func:`hzd_impact_factor` and :func:`hzd_fixed_point`); ``next_constraint`` is of the
    same kind.

    Raises ValueError naming ``z0`` when it is not a finite number > 0, or when it is
    left out and the constraints have no periodic speed (no fixed point, or one where
    the walker stalls or walks backwards).
    """
    if z0 is None:
        after = constraint if next_constraint is None else next_constraint
        fp = _restricted_fixed_point(model, constraint, after, num)
        if fp.status not in (GaitStatus.STABLE, GaitStatus.UNSTABLE):
            raise ValueError(f"z0 is needed: the constraint has no periodic speed to start "
                             f"from ({fp.message})")
        z = fp.z_star
    else:
        z = float(z0)
        if not (math.isfinite(z) and z > 0.0):
            raise ValueError(f"z0 must be a finite number > 0 (θ̇0² [rad²/s²]), got {z0!r}")
    if isinstance(constraint, VirtualConstraint):
        return constraint.state(constraint.theta_plus, math.sqrt(z))
    return constraint.state(constraint.theta0, math.sqrt(z))


def _restricted_fixed_point(model: CompassGait | Walker,
                            constraint: Constraint | VirtualConstraint,
                            after: Constraint | VirtualConstraint, num: int
                            ) -> RestrictedFixedPoint:
    """``Z*`` of ``constraint`` followed by ``after``: the compass gait's zero dynamics,
    or any walker's hybrid zero dynamics for a pair of :class:`VirtualConstraint`."""
    if isinstance(constraint, VirtualConstraint):
        if not isinstance(after, VirtualConstraint):
            raise ValueError("next_constraint must be a VirtualConstraint like constraint")
        return hzd_fixed_point(hybrid_zero_dynamics(model, constraint, num=num),
                               hzd_impact_factor(model, constraint, after))
    if not isinstance(model, CompassGait) or isinstance(after, VirtualConstraint):
        raise ValueError("a compass-gait constraint (q2 = φ(q1)) needs a CompassGait model "
                         "and a next_constraint of its kind; any walker's outputs are a "
                         "VirtualConstraint")
    return fixed_point(zero_dynamics(model, constraint, num=num),
                       impact_factor(model, constraint, after))


def _designed_step(model: CompassGait, terrain: Terrain, step_length: float,
                   slope_end: float, offsets: tuple[float, float]) -> BezierConstraint:
    """A periodic quintic step with inner offsets from the straight line, made invariant."""
    height = float(terrain.height(step_length) - terrain.height(0.0))
    curve = step_constraint(model, step_length, height, slope_start=0.0, slope_end=slope_end,
                            shape_points=[0.0, 0.0])
    line = np.linspace(curve.coefficients[0], curve.coefficients[-1], 6)
    curve = (curve.with_coefficient(2, line[2] + offsets[0])
             .with_coefficient(3, line[3] + offsets[1]))
    return make_impact_invariant(model, curve, curve)


#: name → (description, terrain, step length [m], end slope φ'(θf), shape offsets [rad]).
_DESIGNS: dict[str, tuple[str, Terrain, float, float, tuple[float, float]]] = {
    "flat": ("Goswami walker on flat ground, 0.225 m steps, powered by the hip",
             Flat(), 0.225, 2.03, (-0.128, -0.4625)),
    "slope": ("Goswami walker down a 0.03 rad slope, 0.4 m steps",
              Slope(0.03), 0.4, -0.77, (0.076, -0.2456)),
}

GAIT_NAMES: tuple[str, ...] = tuple(_DESIGNS)


def hzd_gait(name: str = "flat") -> HZDGait:
    """The named periodic gait (one of :data:`GAIT_NAMES`) for ``CompassGait.goswami()``."""
    if name not in _DESIGNS:
        raise ValueError(f"name must be one of {list(GAIT_NAMES)}, got {name!r}")
    description, terrain, length, slope_end, offsets = _DESIGNS[name]
    model = CompassGait.goswami()
    curve = _designed_step(model, terrain, length, slope_end, offsets)
    return HZDGait(name=name, description=description, model=model, terrain=terrain,
                   constraint=curve, step_length=length)


__all__ = ["GAIT_NAMES", "HZDGait", "hzd_gait", "on_constraint_state"]
