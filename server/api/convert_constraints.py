"""Constraints and their zero dynamics → response bodies (JSON bytes), in the worker.

Pure functions of gaitcore objects, like :mod:`server.api.convert`. Non-finite numbers go out
as ``null`` (pydantic's JSON serializer), and the response schemas allow it where the
mathematics allows it.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

import numpy as np

from gaitcore import (
    CompassGait,
    Constraint,
    admissible_interval,
    fixed_point,
    impact_factor,
    zero_dynamics,
)
from server.api.schemas.constraint import EvaluateResult, constraint_dict
from server.api.schemas.zero_dynamics import ZeroDynamicsResult


def _json(body: EvaluateResult | ZeroDynamicsResult) -> bytes:
    return body.__pydantic_serializer__.to_json(body)


def evaluate_constraint(model: CompassGait, constraint: Constraint,
                        theta_start: float | None, theta_end: float | None, num: int) -> bytes:
    """``φ, φ', φ''`` and the swing-foot and hip paths on ``num`` samples of θ."""
    a = constraint.theta0 if theta_start is None else theta_start
    b = constraint.thetaf if theta_end is None else theta_end
    if not a < b:
        raise ValueError(f"the θ range must have theta_start < theta_end, got [{a}, {b}] "
                         "(the constraint's own range is the default of the one not given)")
    theta = np.linspace(a, b, num)
    q = constraint.configuration(theta)
    points = model.points(q, (0.0, 0.0))
    return _json(EvaluateResult.model_validate({
        "constraint": constraint_dict(constraint), "theta": theta.tolist(),
        "phi": q[:, 1].tolist(), "dphi": constraint.dphi(theta).tolist(),
        "ddphi": constraint.ddphi(theta).tolist(),
        "swing_foot": points["swing_foot"].tolist(), "hip": points["hip"].tolist()}))


def response_grid(num: int, max_points: int) -> np.ndarray:
    """Indices of at most ``max_points`` evenly spread grid points, both ends included."""
    if num <= max_points:
        return np.arange(num)
    return np.unique(np.round(np.linspace(0, num - 1, max_points)).astype(int))


def _finite(x: float) -> float | None:
    return float(x) if math.isfinite(x) else None


def analyse_zero_dynamics(model: CompassGait, constraint: Constraint, after: Constraint,
                          normal: np.ndarray, limits: dict[str, Any], num: int,
                          max_points: int, step_time_z0: Sequence[float],
                          portrait_z0: Sequence[float]) -> bytes:
    """Everything POST /api/zero-dynamics reports (see :class:`ZeroDynamicsResult`).

    Raises :class:`gaitcore.SingularConstraintError` (a ``ValueError``: 422) when ``α``
    vanishes on the step.
    """
    zd = zero_dynamics(model, constraint, num=num, normal=normal)
    factor = impact_factor(model, constraint, after)
    interval = admissible_interval(zd, **limits)
    fp = fixed_point(zd, factor)
    n = zd.normal
    frame = np.array([n, [n[1], -n[0]]]).T  # columns: normal, forward tangent
    (fn_z, ft_z), (fn_0, ft_0) = (zd.force_z @ frame).T, (zd.force_0 @ frame).T
    k = response_grid(num, max_points)
    gam, psi = zd.Gamma[k], zd.Psi[k]
    z_all = zd.speed_squared(np.asarray(portrait_z0, dtype=float))
    times: np.ndarray | list[float] = (
        zd.step_time(np.asarray(step_time_z0, dtype=float)) if step_time_z0 else [])
    with np.errstate(over="ignore", invalid="ignore"):
        portrait = [{"z0": z0, "Z": (gam * z0 + psi).tolist(),
                     "completes": bool(np.all(z_all[i] > 0.0))}
                    for i, z0 in enumerate(portrait_z0)]
    arrays = {"alpha": zd.alpha, "beta": zd.beta, "gamma": zd.gamma, "Gamma": zd.Gamma,
              "Psi": zd.Psi, "kinetic": zd.kinetic, "potential": zd.potential,
              "torque_z": zd.torque_z, "torque_0": zd.torque_0, "normal_force_z": fn_z,
              "normal_force_0": fn_0, "tangential_force_z": ft_z, "tangential_force_0": ft_0}
    return _json(ZeroDynamicsResult.model_validate({
        "constraint": constraint_dict(constraint), "next_constraint": constraint_dict(after),
        "normal": zd.normal.tolist(), "num": num, "theta": zd.theta[k].tolist(),
        **{name: a[k].tolist() for name, a in arrays.items()},
        "Gamma_f": _finite(zd.Gamma_f), "Psi_f": _finite(zd.Psi_f),
        "min_entry_speed": _finite(zd.min_entry_speed),
        "admissible": {"z_lo": interval.z_lo, "z_hi": interval.z_hi,
                       "lower_limit": interval.lower_limit.value,
                       "upper_limit": interval.upper_limit.value,
                       "theta_lo": interval.theta_lo, "theta_hi": interval.theta_hi,
                       "feasible": interval.feasible, "message": interval.message},
        "impact": {"delta": factor.delta, "invariance_defect": factor.invariance_defect,
                   "defect": factor.defect.tolist(),
                   "post_velocity": factor.post_velocity.tolist(),
                   "slope_required": factor.slope_required,
                   "configuration_gap": factor.configuration_gap},
        "fixed_point": {"status": fp.status.value, "message": fp.message,
                        "z_star": fp.z_star, "theta_dot_plus": fp.theta_dot_plus,
                        "theta_dot_minus": fp.theta_dot_minus, "multiplier": fp.multiplier,
                        "period": fp.period},
        "step_times": [{"z0": z0, "T": float(t)} for z0, t in zip(step_time_z0, times,
                                                                   strict=True)],
        "portrait": portrait,
    }))
