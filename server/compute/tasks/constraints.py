"""Constraint analyses in worker processes: one set of gaitcore calls, then the response
schema's ``from_core`` (JSON bytes; not stored)."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from gaitcore import (
    CompassGait,
    Constraint,
    StepPrediction,
    ZeroDynamics,
    admissible_interval,
    feasible_band,
    fixed_point,
    impact_factor,
    predict_steps,
    restricted_map,
    zero_dynamics,
)
from server.api.schemas.constraint import EvaluateResult
from server.api.schemas.zero_dynamics import ZeroDynamicsAnalysis, ZeroDynamicsResult
from server.compute.progress import Progress

#: Points of the default return-map graph, and how far past its largest speed it reaches.
RETURN_MAP_POINTS, RETURN_MAP_REACH = 61, 1.6


def _json(body: EvaluateResult | ZeroDynamicsResult) -> bytes:
    return body.__pydantic_serializer__.to_json(body)


def run_constraint_evaluation(model: CompassGait, constraint: Constraint,
                              theta_start: float | None, theta_end: float | None, num: int,
                              progress: Progress | None = None) -> bytes:
    """``φ, φ', φ''`` and the swing-foot and hip paths on ``num`` samples of θ."""
    a = constraint.theta0 if theta_start is None else theta_start
    b = constraint.thetaf if theta_end is None else theta_end
    if not a < b:
        raise ValueError(f"the θ range must have theta_start < theta_end, got [{a}, {b}] "
                         "(the constraint's own range is the default of the one not given)")
    theta = np.linspace(a, b, num)
    q = constraint.configuration(theta)
    return _json(EvaluateResult.from_core(constraint, theta, q, model.points(q, np.zeros(2))))


def response_grid(num: int, max_points: int) -> np.ndarray:
    """Indices of at most ``max_points`` evenly spread grid points, both ends included."""
    if num <= max_points:
        return np.arange(num)
    return np.unique(np.round(np.linspace(0, num - 1, max_points)).astype(int))


def default_return_map_z(z_lo: float, z_hi: float, z_star: float) -> np.ndarray:
    """Where the return map is drawn by default: 0 to :data:`RETURN_MAP_REACH` × the largest
    of the interval's ends, ``Z*`` and 0.1, and ``Z*`` itself [rad²/s²]."""
    ends = [v for v in (z_lo, z_hi, z_star) if np.isfinite(v) and v > 0.0]
    top = RETURN_MAP_REACH * max([0.1, *ends])
    z = np.linspace(0.0, top, RETURN_MAP_POINTS)
    return np.unique(np.append(z, z_star)) if np.isfinite(z_star) and 0 < z_star < top else z


def _iterates(steps: list[tuple[ZeroDynamics, float]], z0: float) -> StepPrediction:
    if z0 > 0.0:
        return predict_steps(steps, z0)
    return StepPrediction(np.array([z0]), np.empty(0), 0, "Z0 = 0: the walker does not start")


def run_zero_dynamics(model: CompassGait, constraint: Constraint, after: Constraint,
                      normal: np.ndarray, limits: dict[str, float | None], num: int,
                      max_points: int, step_time_z0: Sequence[float],
                      portrait_z0: Sequence[float], iterate_steps: int = 10,
                      return_map_z: Sequence[float] | None = None,
                      progress: Progress | None = None) -> bytes:
    """Everything POST /api/zero-dynamics reports (see :class:`ZeroDynamicsResult`).

    Raises :class:`gaitcore.SingularConstraintError` (a ``ValueError``: 422) when ``α``
    vanishes on the step.
    """
    zd = zero_dynamics(model, constraint, num=num, normal=normal)
    factor = impact_factor(model, constraint, after)
    u_max, fmin, mu = (limits.get(k) for k in ("u_max", "min_normal_force", "mu"))
    interval = admissible_interval(zd, u_max=u_max, min_normal_force=fmin, mu=mu)
    fp = fixed_point(zd, factor)
    z_map = (default_return_map_z(interval.z_lo, interval.z_hi, fp.z_star)
             if return_map_z is None else np.sort(np.asarray(return_map_z, dtype=float)))
    steps = [(zd, factor.delta)] * iterate_steps
    with np.errstate(over="ignore", invalid="ignore"):
        analysis = ZeroDynamicsAnalysis(
            zd=zd, after=after, factor=factor, interval=interval, fixed_point=fp,
            grid=response_grid(num, max_points), step_time_z0=step_time_z0,
            step_times=(zd.step_time(np.asarray(step_time_z0, dtype=float))
                        if len(step_time_z0) else np.empty(0)),
            portrait_z0=portrait_z0,
            portrait=zd.speed_squared(np.asarray(portrait_z0, dtype=float)).reshape(
                len(portrait_z0), zd.theta.size),
            band=feasible_band(zd, u_max=u_max, min_normal_force=fmin, mu=mu),
            return_map=(z_map, restricted_map(z_map, factor.delta, zd.Gamma_f, zd.Psi_f)),
            iterates=[_iterates(steps, z0) for z0 in portrait_z0])
        return _json(ZeroDynamicsResult.from_core(analysis))
