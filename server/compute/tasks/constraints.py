"""Constraint analyses in worker processes: one set of gaitcore calls, then the response
schema's ``from_core`` (JSON bytes; not stored)."""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np

from gaitcore import (
    CompassGait,
    Constraint,
    StepPrediction,
    VirtualConstraint,
    Walker,
    admissible_interval,
    as_walker,
    feasible_band,
    fixed_point,
    hybrid_zero_dynamics,
    hzd_admissible_interval,
    hzd_feasible_band,
    hzd_fixed_point,
    hzd_impact_factor,
    impact_factor,
    predict_steps,
    restricted_map,
    zero_dynamics,
)
from server.api.schemas.constraint import (
    EvaluateResult,
    InitialOutputsSpec,
    WalkerEvaluateResult,
)
from server.api.schemas.zero_dynamics import (
    WalkerZeroDynamicsAnalysis,
    WalkerZeroDynamicsResult,
    ZeroDynamicsAnalysis,
    ZeroDynamicsResult,
)
from server.compute.progress import Progress

#: Points of the default return-map graph, and how far past its largest speed it reaches.
RETURN_MAP_POINTS, RETURN_MAP_REACH = 61, 1.6


def _json(body: EvaluateResult | ZeroDynamicsResult | WalkerEvaluateResult
          | WalkerZeroDynamicsResult) -> bytes:
    return body.__pydantic_serializer__.to_json(body)


def _grid(lo: float, hi: float, theta_start: float | None, theta_end: float | None,
          num: int) -> np.ndarray:
    a = lo if theta_start is None else theta_start
    b = hi if theta_end is None else theta_end
    if not a < b:
        raise ValueError(f"the θ range must have theta_start < theta_end, got [{a}, {b}] "
                         "(the constraint's own range is the default of the one not given)")
    return np.linspace(a, b, num)


def _resolve(walker: Walker, constraint: VirtualConstraint | InitialOutputsSpec
             ) -> VirtualConstraint:
    """A walker's outputs; an 'initial' spec is solved here (a least-squares design)."""
    return constraint.build(walker) if isinstance(constraint, InitialOutputsSpec) else constraint


def run_constraint_evaluation(model: CompassGait | Walker,
                              constraint: Constraint | VirtualConstraint | InitialOutputsSpec,
                              theta_start: float | None, theta_end: float | None, num: int,
                              progress: Progress | None = None) -> bytes:
    """``φ, φ', φ''`` and the swing-foot and hip paths on ``num`` samples of θ; for any
    walker's outputs (a ``VirtualConstraint``) ``h_d, h_d', h_d''``, ``Φ`` and the paths."""
    if isinstance(constraint, VirtualConstraint | InitialOutputsSpec):
        walker = as_walker(model)
        constraint = _resolve(walker, constraint)
        theta = _grid(constraint.theta_plus, constraint.theta_minus, theta_start, theta_end,
                      num)
        q = constraint.configuration(theta)
        return _json(WalkerEvaluateResult.from_core(
            walker, constraint, theta, constraint.desired(theta), q,
            walker.points_world(q, ("swing_foot", "hip"))))
    assert isinstance(model, CompassGait)  # the route pairs compass constraints with it
    theta = _grid(constraint.theta0, constraint.thetaf, theta_start, theta_end, num)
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


def _iterates(steps: list[tuple[Any, float]], z0: float) -> StepPrediction:
    if z0 > 0.0:
        return predict_steps(steps, z0)  # the compass gait's or any walker's Γ_f, Ψ_f
    return StepPrediction(np.array([z0]), np.empty(0), 0, "Z0 = 0: the walker does not start")


def _report(zd: Any, factor: Any, interval: Any, fp: Any, num: int, max_points: int,
            step_time_z0: Sequence[float], portrait_z0: Sequence[float], iterate_steps: int,
            return_map_z: Sequence[float] | None) -> dict[str, Any]:
    """What the compass gait's and any walker's zero-dynamics reports share: the grid,
    step times, portrait, restricted return map and step iterates (call it under
    ``np.errstate``: a fast entry speed may overflow)."""
    z_map = (default_return_map_z(interval.z_lo, interval.z_hi, fp.z_star)
             if return_map_z is None else np.sort(np.asarray(return_map_z, dtype=float)))
    steps = [(zd, factor.delta)] * iterate_steps
    return dict(
        zd=zd, factor=factor, interval=interval, fixed_point=fp,
        grid=response_grid(num, max_points), step_time_z0=step_time_z0,
        step_times=(zd.step_time(np.asarray(step_time_z0, dtype=float))
                    if len(step_time_z0) else np.empty(0)),
        portrait_z0=portrait_z0,
        portrait=zd.speed_squared(np.asarray(portrait_z0, dtype=float)).reshape(
            len(portrait_z0), zd.theta.size),
        return_map=(z_map, restricted_map(z_map, factor.delta, zd.Gamma_f, zd.Psi_f)),
        iterates=[_iterates(steps, z0) for z0 in portrait_z0])


def run_zero_dynamics(model: CompassGait | Walker,
                      constraint: Constraint | VirtualConstraint | InitialOutputsSpec,
                      after: Constraint | VirtualConstraint | InitialOutputsSpec,
                      normal: np.ndarray, limits: dict[str, float | None], num: int,
                      max_points: int, step_time_z0: Sequence[float],
                      portrait_z0: Sequence[float], iterate_steps: int = 10,
                      return_map_z: Sequence[float] | None = None,
                      progress: Progress | None = None) -> bytes:
    """Everything POST /api/zero-dynamics reports (see :class:`ZeroDynamicsResult`).

    Raises :class:`gaitcore.SingularConstraintError` (a ``ValueError``: 422) when ``α``
    vanishes on the step. Any walker's outputs (``VirtualConstraint``) go to
    :func:`run_walker_zero_dynamics`.
    """
    if isinstance(constraint, VirtualConstraint | InitialOutputsSpec):
        assert isinstance(after, VirtualConstraint | InitialOutputsSpec)  # the route pairs them
        walker = as_walker(model)
        vc = _resolve(walker, constraint)
        next_vc = vc if after is constraint else _resolve(walker, after)
        return run_walker_zero_dynamics(walker, vc, next_vc, normal, limits, num, max_points,
                                        step_time_z0, portrait_z0, iterate_steps,
                                        return_map_z)
    assert isinstance(model, CompassGait)
    assert not isinstance(after, VirtualConstraint | InitialOutputsSpec)
    zd = zero_dynamics(model, constraint, num=num, normal=normal)
    factor = impact_factor(model, constraint, after)
    u_max, fmin, mu = (limits.get(k) for k in ("u_max", "min_normal_force", "mu"))
    interval = admissible_interval(zd, u_max=u_max, min_normal_force=fmin, mu=mu)
    fp = fixed_point(zd, factor)
    with np.errstate(over="ignore", invalid="ignore"):
        analysis = ZeroDynamicsAnalysis(
            after=after, **_report(zd, factor, interval, fp, num, max_points, step_time_z0,
                                   portrait_z0, iterate_steps, return_map_z),
            band=feasible_band(zd, u_max=u_max, min_normal_force=fmin, mu=mu))
        return _json(ZeroDynamicsResult.from_core(analysis))


def run_walker_zero_dynamics(walker: Walker, constraint: VirtualConstraint,
                             after: VirtualConstraint, normal: np.ndarray,
                             limits: dict[str, float | None], num: int, max_points: int,
                             step_time_z0: Sequence[float], portrait_z0: Sequence[float],
                             iterate_steps: int = 10,
                             return_map_z: Sequence[float] | None = None) -> bytes:
    """The same report for any walker's outputs, by gaitcore's hybrid zero dynamics
    (docs/theory.md §13): ``hybrid_zero_dynamics``, ``hzd_admissible_interval`` (every
    motor's limit ``u_max``, default the walker's own), ``hzd_feasible_band`` (the same
    limits at each θ), ``hzd_impact_factor`` and ``hzd_fixed_point``; see
    :class:`WalkerZeroDynamicsResult`."""
    zd = hybrid_zero_dynamics(walker, constraint, num=num, normal=normal)
    factor = hzd_impact_factor(walker, constraint, after)
    u_max, fmin, mu = (limits.get(k) for k in ("u_max", "min_normal_force", "mu"))
    torque_limits = None if u_max is None else np.full(len(walker.actuated), float(u_max))
    limit_args: dict[str, Any] = dict(torque_limits=torque_limits, min_normal_force=fmin, mu=mu)
    interval = hzd_admissible_interval(zd, **limit_args)
    fp = hzd_fixed_point(zd, factor)
    with np.errstate(over="ignore", invalid="ignore"):
        analysis = WalkerZeroDynamicsAnalysis(
            after=after, **_report(zd, factor, interval, fp, num, max_points, step_time_z0,
                                   portrait_z0, iterate_steps, return_map_z),
            band=hzd_feasible_band(zd, **limit_args))
        return _json(WalkerZeroDynamicsResult.from_core(analysis))
