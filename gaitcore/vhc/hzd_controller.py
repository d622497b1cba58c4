"""The feedback-linearising controller of a walker's virtual constraints, with saturation.

``u = (J M⁻¹ B)⁻¹ (v + J M⁻¹ h + h_d'' (c q̇)²)``, ``v = −k_p y − k_d ẏ``, clipped to each
motor's limit (docs/theory.md §13.5, [WGC07 §5.1]). It is callable as ``u(t, q, dq)``
(a vector of ``m`` torques) and switches constraint per step through ``on_step``, like
:class:`~gaitcore.vhc.controller.ConstraintController`; :func:`gaitcore.simulate` runs it
inside its compiled kernel (the same law, from the arrays it hands the kernel). The
torque is evaluated by the compiled kernel :func:`~gaitcore.vhc.hzd_kernel.hzd_torque`;
:meth:`reference_torque` is its numpy twin.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from gaitcore.model.walker import Walker
from gaitcore.vhc.hzd_kernel import hzd_torque
from gaitcore.vhc.outputs import VirtualConstraint


def _gain(name: str, value: float) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)) \
            or not math.isfinite(value) or value < 0.0:
        raise ValueError(f"{name} must be a finite number ≥ 0, got {value!r}")
    return float(value)


class HZDController:
    """Feedback linearisation of ``y = H₀ q − h_d(c q)`` with PD gains on ``y``.

    Args:
        walker: the walker.
        constraints: one constraint for every step, or one per step (then the last one).
        kp, kd: gains [1/s², 1/s], ≥ 0: ``ÿ + k_d ẏ + k_p y = 0`` while unsaturated.
        u_max: torque limits [N·m], a number or one per motor; default the walker's
            own joint limits (``inf`` where it has none).
    """

    def __init__(self, walker: Walker, constraints: VirtualConstraint | Sequence[
            VirtualConstraint], *, kp: float = 400.0, kd: float = 40.0,
                 u_max: float | Sequence[float] | None = None) -> None:
        if isinstance(constraints, VirtualConstraint):
            constraints = (constraints,)
        constraints = tuple(constraints)
        if not constraints or not all(isinstance(c, VirtualConstraint) for c in constraints):
            raise ValueError("constraints must be a VirtualConstraint or a non-empty sequence "
                             "of them")
        m = len(walker.actuated)
        if any(c.n != walker.n or c.m != m for c in constraints):
            raise ValueError(f"constraints must have {m} outputs on {walker.n} coordinates")
        limits = walker.torque_limits if u_max is None else np.array(u_max, dtype=float)
        if limits.ndim == 0 or limits.shape == (1,):
            limits = np.full(m, float(limits.reshape(-1)[0]))
        if limits.shape != (m,) or np.any(~(limits > 0.0)):
            raise ValueError(f"u_max must be > 0 (one number or {m}), got {u_max!r}")
        self.walker, self.constraints = walker, constraints
        self.kp, self.kd, self.u_max = _gain("kp", kp), _gain("kd", kd), limits
        self._data = walker.kernel_data()
        self._arrays = [self._constraint_arrays(c) for c in constraints]
        self.reset()

    @staticmethod
    def _constraint_arrays(c: VirtualConstraint) -> tuple[np.ndarray, np.ndarray, np.ndarray,
                                                          np.ndarray, np.ndarray, bool,
                                                          float, float]:
        a = np.ascontiguousarray(c.coefficients)
        if c.linear:
            d1 = d2 = np.zeros((c.m, 1))
        else:
            big_m = c.degree
            d1 = big_m * np.diff(a, axis=1) / c.span
            d2 = big_m * (big_m - 1) * np.diff(a, 2, axis=1) / c.span**2
        return (np.ascontiguousarray(c.H0), np.ascontiguousarray(c.c), a,
                np.ascontiguousarray(d1), np.ascontiguousarray(d2), bool(c.linear),
                c.theta_plus, c.theta_minus)

    def reset(self) -> None:
        self.index = 0
        self.constraint = self.constraints[0]

    def on_step(self, index: int, t: float, q: np.ndarray, dq: np.ndarray) -> None:
        """Called at the start of step ``index``: use that step's constraint."""
        self.index = int(index)
        self.constraint = self.constraints[min(self.index, len(self.constraints) - 1)]

    def __call__(self, t: float, q: np.ndarray, dq: np.ndarray) -> np.ndarray:
        """The ``m`` motor torques [N·m] at state ``(q, q̇)``."""
        k = min(self.index, len(self.constraints) - 1)
        d = self._data
        return hzd_torque(d.parent, d.geom, d.gravity, d.actuated,
                          *self._arrays[k], self.kp, self.kd, self.u_max,
                          np.asarray(q, dtype=float), np.asarray(dq, dtype=float))

    def reference_torque(self, q: np.ndarray, dq: np.ndarray) -> np.ndarray:
        """The same law in numpy (the kernel's twin, for tests)."""
        w, c = self.walker, self.constraint
        q, dq = np.asarray(q, dtype=float), np.asarray(dq, dtype=float)
        h, dh, ddh = c.desired(c.phase(q))
        jac = c.H0 - np.outer(dh, c.c)
        mass = w.mass_matrix(q)
        sol = np.linalg.solve(mass, np.column_stack([w.bias(q, dq), w.B]))
        js = jac @ sol
        y, dy = c.H0 @ q - h, jac @ dq
        v = -self.kp * y - self.kd * dy + js[:, 0] + ddh * c.phase(dq) ** 2
        u = np.linalg.solve(js[:, 1:], v)
        return np.clip(u, -self.u_max, self.u_max)


__all__ = ["HZDController"]
