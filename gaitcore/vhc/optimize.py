"""Periodic gaits found from the closed-form hybrid zero dynamics (docs/theory.md §13.6).

:func:`optimize_gait` searches the impact-invariant designs of
:mod:`gaitcore.vhc.gait_design` with scipy's SLSQP. Every constraint is a function
evaluation of the closed form (no ODE inside the loop):

- the fixed point ``Z* = δ²Ψ/(1 − δ²Γ)`` exists and is stable with a margin
  (``δ²Γ ≤ max_multiplier``);
- ``[Z*(1 − margin), Z*(1 + margin)]`` lies in the admissible interval: ``Z > 0``, every
  motor's torque limit, ``F_n ≥ 0`` and ``|F_t| ≤ μ F_n`` at both ends (each limit is
  affine in ``Z⁺`` at each θ, so the two ends suffice);
- the swing foot is on the ground at ``θ⁻``, coming down, above the ground inside the
  step and ``≥ min_clearance`` at mid-step; the impact pushes up, inside the friction
  cone, and lifts the trailing foot;
- the average speed and/or the step length.

Cost ``"torque²"``: ``∫ Σ u_j² dt / L`` [N²·m·s]; ``"cost_of_transport"``:
``∫ Σ |u_j q̇_j| dt / (m g L)`` [–] (positive and negative work both count).
"""

from __future__ import annotations

import dataclasses
import enum
import math
import warnings
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from scipy.optimize import minimize

from gaitcore.model.compass import CompassGait
from gaitcore.model.kernels import point_state
from gaitcore.model.walker import Walker, as_walker
from gaitcore.vhc.gait_design import constraint_from_design, design_size, initial_design
from gaitcore.vhc.hzd import HybridZeroDynamics, hybrid_zero_dynamics
from gaitcore.vhc.hzd import step_length as _step_length
from gaitcore.vhc.hzd_interval import limit_rows
from gaitcore.vhc.invariance import hzd_fixed_point, hzd_impact_factor, strike
from gaitcore.vhc.outputs import VirtualConstraint
from gaitcore.vhc.zero_dynamics import SingularConstraintError, cumulative_integral

COSTS = ("torque²", "cost_of_transport")


@dataclass(frozen=True)
class GaitLimits:
    """What an optimal gait must respect.

    Attributes:
        mu: friction coefficient at the stance foot and at impact, ≥ 0.
        min_clearance: swing-foot height at mid-step ``s = ½`` [m]; or None for straight
            legs, which pass the stance foot at ground level: then the foot must only be
            clear once it is 0.05 m ahead of the stance foot.
        torque_limits: ``|u_j|`` bounds [N·m] (one number or one per motor); None: the
            walker's own joint limits.
        margin: relative margin of ``Z*`` inside the admissible interval, in [0, 0.5).
        max_multiplier: ``δ²Γ ≤`` this, in (0, 1): stable with a margin.
        swing_path: impose the swing foot's path and the impact's validity (off: only
            the foot on the ground at ``θ⁻``, for studies of the zero dynamics alone).
    """

    mu: float = 0.6
    min_clearance: float | None = 0.1
    torque_limits: float | tuple[float, ...] | None = None
    margin: float = 0.05
    max_multiplier: float = 0.9
    swing_path: bool = True

    def __post_init__(self) -> None:
        if not (math.isfinite(self.mu) and self.mu >= 0.0):
            raise ValueError(f"mu must be a finite number ≥ 0, got {self.mu!r}")
        if self.min_clearance is not None and not (math.isfinite(self.min_clearance)
                                                   and self.min_clearance >= 0.0):
            raise ValueError(f"min_clearance must be ≥ 0 or None, got {self.min_clearance!r}")
        if not 0.0 <= self.margin < 0.5:
            raise ValueError(f"margin must lie in [0, 0.5), got {self.margin!r}")
        if not 0.0 < self.max_multiplier < 1.0:
            raise ValueError(f"max_multiplier must lie in (0, 1), got {self.max_multiplier!r}")


class OptimizeStatus(enum.StrEnum):
    OPTIMAL = "optimal"
    INFEASIBLE = "infeasible"
    STOPPED = "stopped"  # the callback returned False


@dataclass(frozen=True, eq=False)
class OptimalGait:
    """The result of :func:`optimize_gait`.

    Attributes:
        status, reason: ``optimal``, or ``infeasible`` with the constraint that could not be
            met, or ``stopped`` when the callback asked (the design reached, evaluated).
        constraint: the gait's (impact-invariant) virtual constraint.
        cost: the cost at the optimum (in its unit).
        z_star, multiplier, period, speed, step_length: the fixed point ``Z*`` [rad²/s²],
            ``δ²Γ``, step time [s], average speed [m/s], step length [m].
        binding: names of the constraints active at the optimum (within 1e-6).
        violations: name → worst violation (scaled) of every unmet constraint.
        optimizer_status, optimizer_message, iterations, evaluations: SLSQP's report.
    """

    status: OptimizeStatus
    reason: str
    constraint: VirtualConstraint | None
    cost: float
    z_star: float
    multiplier: float
    period: float
    speed: float
    step_length: float
    binding: tuple[str, ...]
    violations: dict
    optimizer_status: int
    optimizer_message: str
    iterations: int
    evaluations: int

    @property
    def ok(self) -> bool:
        return self.status is OptimizeStatus.OPTIMAL


class _Problem:
    """Cost and constraints of one design vector, evaluated once and cached."""

    def __init__(self, walker, c, degree, speed, length, cost, limits, num):
        self.walker, self.c, self.degree, self.num = walker, c, degree, num
        self.speed, self.length, self.cost_name, self.limits = speed, length, cost, limits
        self.weight = walker.total_mass * walker.gravity
        self._x, self._value = None, None
        self._jx, self._jac = None, None
        self.evaluations = 0
        self.foot_rows = True

    def evaluate(self, x: np.ndarray
                 ) -> tuple[float, np.ndarray, np.ndarray, list, list, str]:
        if self._x is not None and self._value is not None and np.array_equal(x, self._x):
            return self._value
        self.evaluations += 1
        try:
            value = self._evaluate(x)
        except (SingularConstraintError, ValueError, np.linalg.LinAlgError) as exc:
            value = self._failed(str(exc))
        self._x, self._value = np.array(x), value
        return value

    def jacobian(self, x: np.ndarray) -> np.ndarray:
        """Forward differences of ``[cost, eq, ineq]`` at once (one design sweep serves
        the cost and both constraint sets), cached for ``x``."""
        if self._jx is not None and self._jac is not None and np.array_equal(x, self._jx):
            return self._jac
        base = self._stack(x)
        jac = np.empty((base.size, x.size))
        for i in range(x.size):
            step = 1e-7 * max(1.0, abs(x[i]))
            xi = np.array(x)
            xi[i] += step
            jac[:, i] = (self._stack(xi) - base) / step
        self.evaluate(x)
        self._jx, self._jac = np.array(x), jac
        return jac

    def _stack(self, x: np.ndarray) -> np.ndarray:
        cost, eq, ineq = self.evaluate(x)[:3]
        return np.concatenate([[cost], eq, ineq])

    def _failed(self, why: str):
        eq, ineq = self._names()
        return (1e3, np.full(len(eq), 1.0), np.full(len(ineq), -1.0), eq, ineq, why)

    def _names(self) -> tuple[list, list]:
        """Equality names, and the inequality names of the last good evaluation (their
        count depends only on the walker, the limits and ``num``)."""
        eq = ["swing_foot_on_ground", "fixed_point"]
        eq += (["speed"] if self.speed is not None else []) + (
            ["step_length"] if self.length is not None else [])
        return eq, getattr(self, "_ineq_names", ["design"])

    def _evaluate(self, x: np.ndarray):
        """``x = [design, Z⁺]``: the fixed point is an unknown held by an equality, so
        every quantity stays smooth while the search is away from a periodic gait."""
        w, lim = self.walker, self.limits
        vc = constraint_from_design(w, x[:-1], self.c, self.degree)
        zd = hybrid_zero_dynamics(w, vc, num=self.num)
        factor = hzd_impact_factor(w, vc)
        z = float(x[-1])
        rows, names = [], []

        def add(name, values):
            values = np.atleast_1d(np.asarray(values, dtype=float))
            rows.append(values)
            names.extend([name] * values.size)

        rho = factor.delta**2 * zd.Gamma_f
        add("stability", lim.max_multiplier - rho)
        add("impact_keeps_direction", factor.delta)
        for z0 in (z * (1 - lim.margin), z * (1 + lim.margin)):
            zz = zd.speed_squared(z0)
            for name, q_z, q_0 in limit_rows(zd, torque_limits=self._torque_limits(),
                                             min_normal_force=0.0, mu=lim.mu):
                if name == "positive_speed" and z0 > z:
                    continue  # Γ > 0: Z grows with Z⁺, the lower end decides
                scale = (z if name == "positive_speed" else self.weight
                         if not name.startswith("torque") else self._scale())
                add(name, -(q_z * zz + q_0) / scale)
        if self.foot_rows:
            add_foot_rows(w, vc, zd, lim, add)
        foot_end = zd.swing_foot[-1]  # the grid ends at θ⁻
        length = float(foot_end[0])
        eq = [foot_end[1], (factor.delta**2 * (zd.Gamma_f * z + zd.Psi_f) - z) / z]
        zz = np.maximum(zd.speed_squared(z), 1e-3 * z)
        period = float(cumulative_integral(1.0 / np.sqrt(zz), zd.h)[-1])
        if self.speed is not None:
            eq.append(length / period - self.speed)
        if self.length is not None:
            eq.append(length - self.length)
        self._ineq_names = names
        return (self._cost(zd, z, length), np.array(eq), np.concatenate(rows),
                self._names()[0], names, "")

    def _torque_limits(self):
        t = self.limits.torque_limits
        m = len(self.walker.actuated)
        return None if t is None else np.broadcast_to(np.asarray(t, dtype=float), (m,))

    def _scale(self) -> float:
        limits = self._torque_limits()
        limits = self.walker.torque_limits if limits is None else limits
        finite = limits[np.isfinite(limits)]
        return float(finite.max()) if finite.size else 1.0

    def _cost(self, zd: HybridZeroDynamics, z: float, length: float) -> float:
        return gait_cost(zd, z, self.cost_name, length, smooth=1e-6)


def gait_cost(zd: HybridZeroDynamics, z0: float, cost: str, length: float | None = None,
              smooth: float = 0.0) -> float:
    """The step's cost from entry ``Z⁺ = z0``, by the closed form (module docstring).

    ``"torque²"``: ``∫ Σ u_j² dt / L`` [N²·m·s], with ``dt = dθ/θ̇``;
    ``"cost_of_transport"``: ``∫ Σ |u_j dq_j/dθ| dθ / (m g L)`` [–]. ``length`` defaults
    to the step length; ``smooth`` rounds ``|·|`` to ``√(x² + smooth)`` for the optimiser.
    """
    if cost not in COSTS:
        raise ValueError(f"cost must be one of {COSTS}, got {cost!r}")
    length = _step_length(zd.walker, zd.constraint) if length is None else length
    zz = np.maximum(zd.speed_squared(z0), 1e-9)
    u = zd.torque(zz)
    if cost == "torque²":
        density = np.sum(u * u, axis=-1) / np.sqrt(zz)
        return float(cumulative_integral(density, zd.h)[-1]) / max(length, 1e-6)
    work = np.sqrt((u * zd.joint_rate) ** 2 + smooth)
    weight = zd.walker.total_mass * zd.walker.gravity
    return float(cumulative_integral(work.sum(-1), zd.h)[-1]) / (weight * max(length, 1e-6))


def add_foot_rows(walker: Walker, vc: VirtualConstraint, zd: HybridZeroDynamics,
                  lim: GaitLimits, add) -> None:
    """Swing-foot and impact conditions as ``≥ 0`` rows (module docstring)."""
    s = (zd.theta - vc.theta_plus) / vc.span
    feet = zd.swing_foot
    inner = (s > 0.0) & (s < 1.0)
    if lim.min_clearance is not None:
        # A bump through mid-step keeps the foot above ground inside and crossing at ends.
        profile = lim.min_clearance * 4.0 * s * (1.0 - s) * 0.25
        add("swing_clearance_inside", (feet[inner, 1] - profile[inner]) / 0.1)
        mid = np.interp(0.5, s, feet[:, 1]) if zd.theta.size % 2 == 0 else feet[
            zd.theta.size // 2, 1]
        add("swing_clearance_mid_step", (mid - lim.min_clearance) / 0.1)
    else:
        # Straight legs pass the stance foot at ground level; a strike counts only ahead
        # of it (the simulator's guard rule, 0.05 m): from there the foot stays clear by
        # 5 mm · sin(πs), so the strike is at θ⁻.
        relax = 2.0 * np.maximum(0.0, 0.05 - feet[inner, 0])
        add("swing_clearance_ahead",
            (feet[inner, 1] - 0.005 * np.sin(np.pi * s[inner]) + relax) / 0.1)
    q_end, rate = vc.end, vc.tangent(np.asarray(vc.theta_minus))
    d = walker.kernel_data()
    add("swing_foot_descends", -point_state(d.parent, d.geom, q_end, rate, d.swing_link,
                                            d.swing_px, d.swing_py)[3])
    _, _, impulse, trailing = strike(walker, q_end, rate)
    imp = impulse / walker.total_mass
    add("impact_pushes_up", imp[1])
    add("impact_friction", lim.mu * imp[1] - abs(imp[0]))
    add("trailing_foot_lifts", trailing[1])


def optimize_gait(walker: Walker | CompassGait, *, speed: float | None = None,
                  step_length: float | None = None, cost: str = "torque²",
                  limits: GaitLimits = GaitLimits(), degree: int = 5, num: int = 61,
                  initial: np.ndarray | None = None, max_iter: int = 200,
                  callback: Callable[[int], bool | None] | None = None) -> OptimalGait:
    """An impact-invariant periodic gait of least ``cost`` meeting ``limits``.

    Args:
        walker: the walker (a compass gait is taken as its two-link instance).
        speed: average speed [m/s], > 0, or None (free).
        step_length: [m], > 0, or None; when both are None the step length is 0.4 of the
            leg reach. The initial guess is feet apart by ``step_length`` (or ``speed``
            × 0.6 s, clipped to [0.2, 0.6] m).
        cost: one of :data:`COSTS`.
        limits: see :class:`GaitLimits`.
        degree: Bézier degree ``M ≥ 4`` of every output.
        num: phase samples of the closed form inside the loop (the result is re-checked
            at 1001).
        initial: a design vector to start from instead of the generic guess.
        max_iter: SLSQP iterations.
        callback: called after every SLSQP iteration with the number done so far (both
            stages); returning ``False`` stops the search (status ``stopped``).
    Returns:
        An :class:`OptimalGait`; a request that cannot be met is ``status="infeasible"``
        with the violated constraints named, never an exception.
    """
    walker = as_walker(walker)
    for name, v in (("speed", speed), ("step_length", step_length)):
        if v is not None and not (isinstance(v, (int, float)) and math.isfinite(v) and v > 0):
            raise ValueError(f"{name} must be a finite number > 0 or None, got {v!r}")
    if cost not in COSTS:
        raise ValueError(f"cost must be one of {COSTS}, got {cost!r}")
    if isinstance(degree, bool) or not isinstance(degree, int) or degree < 4:
        raise ValueError(f"degree must be an integer ≥ 4, got {degree!r}")
    if not isinstance(limits, GaitLimits):
        raise ValueError("limits must be a GaitLimits")
    guess_length = step_length if step_length is not None else (
        min(0.6, max(0.2, 0.6 * speed)) if speed is not None else 0.4)
    x0, c = initial_design(walker, guess_length, degree)
    if initial is not None:
        x0 = np.asarray(initial, dtype=float)
        if x0.shape != (design_size(walker, degree),) or not np.all(np.isfinite(x0)):
            raise ValueError(f"initial must be {design_size(walker, degree)} finite numbers")
    hip = float(walker.points_world(x0[:walker.n], ("hip",))[0, 1])
    z0 = ((speed if speed is not None else 0.5) / hip) ** 2
    x0 = np.append(x0, z0)
    bounds = [(v - 1.5, v + 1.5) for v in x0[:-1]] + [(1e-4, 1e3)]
    problem = _Problem(walker, c, degree, speed, step_length, cost, limits, int(num))
    # Two stages from the generic guess: the gait's dynamics first (periodic, stable,
    # admissible, at speed), then the swing foot's path from there.
    x = x0
    stages = (False, True) if initial is None else (True,)
    hook = _Hook(callback)
    for foot_rows in (stages if limits.swing_path else (False,)):
        problem.foot_rows = foot_rows
        problem._x = problem._jx = None
        first = problem.evaluate(x)
        if first[5]:
            return _result(walker, problem, _NoRun(x), c, degree, limits)
        res = _slsqp(problem, x, bounds, max_iter, abs(first[0]), first[1].size, hook)
        x = res.x
        if hook.stopped:
            return _stopped(_result(walker, problem, res, c, degree, limits), hook.done)
    return _result(walker, problem, res, c, degree, limits)


class _Hook:
    """SLSQP's callback: counts iterations, stops the search when ``callback`` says so."""

    def __init__(self, callback: Callable[[int], bool | None] | None):
        self.callback, self.done, self.stopped = callback, 0, False

    def __call__(self, xk: np.ndarray) -> None:
        self.done += 1
        if self.callback is not None and self.callback(self.done) is False:
            self.stopped = True
            raise StopIteration


def _stopped(out: OptimalGait, done: int) -> OptimalGait:
    reason = f"stopped on request after {done} iterations"
    return dataclasses.replace(out, status=OptimizeStatus.STOPPED,
                               reason=f"{reason} ({out.reason})" if out.reason else reason)


def _slsqp(problem: _Problem, x0: np.ndarray, bounds, max_iter: int, scale: float,
           n_eq: int, hook: _Hook | None = None):
    scale = max(1e-9, scale)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        return minimize(lambda x: problem.evaluate(x)[0] / scale, x0, method="SLSQP",
                        jac=lambda x: problem.jacobian(x)[0] / scale,
                        constraints=[{"type": "eq", "fun": lambda x: problem.evaluate(x)[1],
                                      "jac": lambda x: problem.jacobian(x)[1:1 + n_eq]},
                                     {"type": "ineq", "fun": lambda x: problem.evaluate(x)[2],
                                      "jac": lambda x: problem.jacobian(x)[1 + n_eq:]}],
                        bounds=bounds, options={"maxiter": int(max_iter), "ftol": 1e-9},
                        callback=hook)


@dataclass
class _NoRun:
    """Stands for the optimiser's report when the initial design cannot be evaluated."""

    x: np.ndarray
    status: int = -1
    message: str = "the initial design cannot be evaluated"
    nit: int = 0


def _result(walker, problem, res, c, degree, limits) -> OptimalGait:
    cost, eq, ineq, eq_names, ineq_names, why = problem.evaluate(res.x)
    violations: dict = {}
    for name, v in zip(eq_names, np.abs(eq), strict=True):
        if v > 1e-6:
            violations[name] = max(violations.get(name, 0.0), float(v))
    for name, v in zip(ineq_names, ineq, strict=True):
        if v < -1e-6:
            violations[name] = max(violations.get(name, 0.0), float(-v))
    binding = tuple(sorted({n for n, v in zip(ineq_names, ineq, strict=True)
                            if abs(v) <= 1e-6}))
    common = dict(cost=cost, binding=binding, violations=violations,
                  optimizer_status=int(res.status), optimizer_message=str(res.message),
                  iterations=int(getattr(res, "nit", 0)), evaluations=problem.evaluations)
    nan = math.nan
    if why or violations:
        worst = sorted(violations, key=violations.__getitem__, reverse=True)
        reason = why or ("cannot meet " + ", ".join(worst) + f" (SLSQP: {res.message})")
        return OptimalGait(OptimizeStatus.INFEASIBLE, reason, None, z_star=nan,
                           multiplier=nan, period=nan, speed=nan, step_length=nan, **common)
    vc = constraint_from_design(walker, res.x[:-1], c, degree)
    zd = hybrid_zero_dynamics(walker, vc)
    fp = hzd_fixed_point(zd, hzd_impact_factor(walker, vc))
    length = _step_length(walker, vc)
    return OptimalGait(OptimizeStatus.OPTIMAL, fp.message, vc, z_star=fp.z_star,
                       multiplier=fp.multiplier, period=fp.period,
                       speed=length / fp.period, step_length=length, **common)


__all__ = ["COSTS", "GaitLimits", "OptimalGait", "OptimizeStatus", "gait_cost",
           "optimize_gait"]
