"""Virtual holonomic constraints ``q2 = φ(q1)``: the linear one and Bézier curves.

The phase variable is ``θ = q1`` (the stance-leg angle, increasing through a step), so a
constraint is ``Φ(θ) = [θ, φ(θ)]`` on a step ``[θ0, θf]`` with ``θ0 < θf`` (docs/theory.md §7).

- :class:`LinearConstraint` — ``q2 = slope · q1 + offset``; the course notes' (2.1) is
  ``slope = −2, offset = 0`` (swing foot level with the stance foot on flat ground).
- :class:`BezierConstraint` — the monotone formulation (2.3)–(2.6) of any degree
  ``n ≥ 2``: ``t = (θ − θ0)/(θf − θ0)``, ``φ = Σ C(n,i) (1−t)^{n−i} t^i ϑ_i``. Outside
  ``[θ0, θf]`` it is held flat at its end value (docs/theory.md §7.2), so the controller is
  defined on the whole range of motion.

Both answer ``phi, dphi, ddphi`` vectorised over θ, and ``evaluate(θ)`` on a float for the
controller's hot loop. Constructors: :meth:`BezierConstraint.from_configurations` (end
configurations, end slopes, shape points) and :func:`step_constraint` ("a step of length
L and height change Δh"), with :func:`step_on_terrain` reading Δh off a terrain.
"""

from __future__ import annotations

import abc
import math
from dataclasses import dataclass, field
from math import comb

import numpy as np
import numpy.typing as npt

from gaitcore.hybrid.impact import relabel
from gaitcore.model.compass import CompassGait
from gaitcore.terrain.profiles import Terrain
from gaitcore.validation import finite as _finite


def _check_range(theta0: float, thetaf: float) -> tuple[float, float]:
    theta0, thetaf = _finite("theta0", theta0), _finite("thetaf", thetaf)
    if not theta0 < thetaf:
        raise ValueError(f"theta0 must be < thetaf (the phase q1 grows through a step), got "
                         f"theta0 = {theta0}, thetaf = {thetaf}")
    return theta0, thetaf


class _Constraint(abc.ABC):
    """Shared behaviour: ``Φ``, ``Φ'``, ``Φ''`` and states on the constraint."""

    theta0: float
    thetaf: float

    @abc.abstractmethod
    def phi(self, theta: np.ndarray) -> np.ndarray:
        """``φ(θ)``, vectorised over ``θ``."""

    @abc.abstractmethod
    def dphi(self, theta: np.ndarray) -> np.ndarray:
        """``φ'(θ)``, vectorised over ``θ``."""

    @abc.abstractmethod
    def ddphi(self, theta: np.ndarray) -> np.ndarray:
        """``φ''(θ)``, vectorised over ``θ``."""

    def configuration(self, theta: npt.ArrayLike) -> np.ndarray:
        """``Φ(θ) = [θ, φ(θ)]``, shape ``θ.shape + (2,)``."""
        theta = np.asarray(theta, dtype=float)
        return np.stack([theta, self.phi(theta)], axis=-1)

    def tangent(self, theta: npt.ArrayLike) -> np.ndarray:
        """``Φ'(θ) = [1, φ'(θ)]``, shape ``θ.shape + (2,)``."""
        theta = np.asarray(theta, dtype=float)
        return np.stack([np.ones_like(theta), self.dphi(theta)], axis=-1)

    def curvature(self, theta: npt.ArrayLike) -> np.ndarray:
        """``Φ''(θ) = [0, φ''(θ)]``, shape ``θ.shape + (2,)``."""
        theta = np.asarray(theta, dtype=float)
        return np.stack([np.zeros_like(theta), self.ddphi(theta)], axis=-1)

    def state(self, theta: float, theta_dot: float) -> tuple[np.ndarray, np.ndarray]:
        """The state on the constraint: ``q = Φ(θ)``, ``q̇ = Φ'(θ) θ̇`` (seed coordinates)."""
        return self.configuration(theta), self.tangent(theta) * float(theta_dot)

    @property
    def start(self) -> np.ndarray:
        """Configuration ``Φ(θ0)`` at the start of the step."""
        return self.configuration(self.theta0)

    @property
    def end(self) -> np.ndarray:
        """Configuration ``Φ(θf)`` at the end of the step."""
        return self.configuration(self.thetaf)


@dataclass(frozen=True)
class LinearConstraint(_Constraint):
    """``q2 = slope · q1 + offset`` on ``[theta0, thetaf]`` (by default (2.1), docs/theory.md §7.1).

    With ``slope = −2, offset = 0`` the swing foot stays level with the stance foot; the
    step ``[π − θf, θf]`` is then periodic on flat ground. Unlike a Bézier constraint it
    is not held flat outside the step (it is defined everywhere already).

    Attributes:
        theta0, thetaf: phase at the start and end of the step [rad], ``theta0 < thetaf``.
        slope: ``dq2/dq1`` [–]; offset: [rad].
    """

    theta0: float = math.pi / 2 - 0.25
    thetaf: float = math.pi / 2 + 0.25
    slope: float = -2.0
    offset: float = 0.0

    def __post_init__(self) -> None:
        theta0, thetaf = _check_range(self.theta0, self.thetaf)
        object.__setattr__(self, "theta0", theta0)
        object.__setattr__(self, "thetaf", thetaf)
        object.__setattr__(self, "slope", _finite("slope", self.slope))
        object.__setattr__(self, "offset", _finite("offset", self.offset))

    def phi(self, theta: np.ndarray) -> np.ndarray:
        """``φ(θ) = slope · θ + offset`` (docs/theory.md §7.1)."""
        return self.slope * np.asarray(theta, dtype=float) + self.offset

    def dphi(self, theta: np.ndarray) -> np.ndarray:
        return np.full(np.shape(theta), self.slope)

    def ddphi(self, theta: np.ndarray) -> np.ndarray:
        return np.zeros(np.shape(theta))

    def evaluate(self, theta: float) -> tuple[float, float, float]:
        """``(φ, φ', φ'')`` at one float θ, for the controller's inner loop."""
        return self.slope * theta + self.offset, self.slope, 0.0


@dataclass(frozen=True, eq=False)
class BezierConstraint(_Constraint):
    """Bézier constraint of degree ``n = len(coefficients) − 1 ≥ 2`` (docs/theory.md §7.2).

    ``φ(θ) = Σ_i C(n,i) (1−t)^{n−i} t^i ϑ_i`` with ``t = (θ − θ0)/(θf − θ0)`` clipped to
    ``[0, 1]``: outside the step the curve is held at its end value and its derivatives
    are zero (docs/theory.md §7.2).

    Attributes:
        coefficients: ``ϑ_0 … ϑ_n`` [rad], finite, at least three.
        theta0, thetaf: phase at the start and end of the step [rad], ``theta0 < thetaf``.
    """

    coefficients: np.ndarray = field(
        default_factory=lambda: -2.0 * np.linspace(math.pi / 2 - 0.25, math.pi / 2 + 0.25, 6))
    theta0: float = math.pi / 2 - 0.25
    thetaf: float = math.pi / 2 + 0.25
    _power: tuple[float, ...] = field(init=False, repr=False)

    def __post_init__(self) -> None:
        try:
            coeffs = np.array(self.coefficients, dtype=float)
        except (TypeError, ValueError) as exc:
            raise ValueError(f"coefficients must be an array of numbers, got "
                             f"{self.coefficients!r}") from exc
        if coeffs.ndim != 1 or coeffs.size < 3:
            raise ValueError(f"coefficients must be a 1-D array of at least 3 numbers "
                             f"(degree ≥ 2), got shape {coeffs.shape}")
        if not np.all(np.isfinite(coeffs)):
            raise ValueError("coefficients must all be finite")
        theta0, thetaf = _check_range(self.theta0, self.thetaf)
        coeffs.flags.writeable = False
        object.__setattr__(self, "coefficients", coeffs)
        object.__setattr__(self, "theta0", theta0)
        object.__setattr__(self, "thetaf", thetaf)
        object.__setattr__(self, "_power", tuple(float(p) for p in _bernstein_to_power(coeffs)))

    # -- constructors ----------------------------------------------------------------
    @classmethod
    def from_coefficients(cls, coefficients: np.ndarray, theta0: float, thetaf: float
                          ) -> BezierConstraint:
        """The constraint with Bézier coefficients ``ϑ_0 … ϑ_n`` on ``[θ0, θf]``."""
        return cls(coefficients=coefficients, theta0=theta0, thetaf=thetaf)

    @classmethod
    def from_configurations(cls, q_start: np.ndarray, q_end: np.ndarray,
                            slope_start: float, slope_end: float,
                            shape_points: npt.ArrayLike | None = None, degree: int = 5
                            ) -> BezierConstraint:
        """From the end configurations, the end slopes ``φ'`` and the inner shape points.

        Uses the end identities of docs/theory.md §7.2: ``ϑ_0 = q2_start``, ``ϑ_n = q2_end``,
        ``ϑ_1 = ϑ_0 + φ'(θ0) (θf − θ0)/n``, ``ϑ_{n−1} = ϑ_n − φ'(θf) (θf − θ0)/n``.

        Args:
            q_start, q_end: ``(q1, q2)`` at the start and end of the step [rad].
            slope_start, slope_end: ``φ'(θ0)``, ``φ'(θf)`` [–].
            shape_points: ``ϑ_2 … ϑ_{n−2}`` [rad] (``n − 3`` numbers); ``None`` puts them
                on the straight line between ``ϑ_1`` and ``ϑ_{n−1}``. Their count fixes
                the degree when given.
            degree: ``n ≥ 3`` when ``shape_points`` is None (slopes need two free
                coefficients per end); default quintic.
        """
        q_start, q_end = _pair("q_start", q_start), _pair("q_end", q_end)
        theta0, thetaf = _check_range(q_start[0], q_end[0])
        slope_start = _finite("slope_start", slope_start)
        slope_end = _finite("slope_end", slope_end)
        if shape_points is None:
            if isinstance(degree, bool) or not isinstance(degree, int) or degree < 3:
                raise ValueError(f"degree must be an integer ≥ 3 to set both end slopes, "
                                 f"got {degree!r}")
            n = degree
        else:
            shape_points = np.atleast_1d(np.asarray(shape_points, dtype=float))
            if shape_points.ndim != 1 or not np.all(np.isfinite(shape_points)):
                raise ValueError("shape_points must be a 1-D array of finite numbers")
            n = shape_points.size + 3
        span = (thetaf - theta0) / n
        first = q_start[1] + slope_start * span
        last = q_end[1] - slope_end * span
        inner = (np.linspace(first, last, n - 1)[1:-1] if shape_points is None
                 else shape_points)
        coeffs = np.concatenate([[q_start[1], first], inner, [last, q_end[1]]])
        return cls(coefficients=coeffs, theta0=theta0, thetaf=thetaf)

    def with_coefficient(self, index: int, value: float) -> BezierConstraint:
        """A copy with ``ϑ_index`` replaced by ``value``."""
        coeffs = self.coefficients.copy()
        coeffs[index] = _finite("value", value)
        return BezierConstraint(coefficients=coeffs, theta0=self.theta0, thetaf=self.thetaf)

    # -- evaluation ------------------------------------------------------------------
    @property
    def degree(self) -> int:
        return self.coefficients.size - 1

    def _t(self, theta: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        theta = np.asarray(theta, dtype=float)
        t = (theta - self.theta0) / (self.thetaf - self.theta0)
        return np.clip(t, 0.0, 1.0), (t >= 0.0) & (t <= 1.0)

    def phi(self, theta: np.ndarray) -> np.ndarray:
        """``φ(θ)`` of (2.4)/(3.7), held at ``ϑ_0`` / ``ϑ_n`` outside ``[θ0, θf]``."""
        t, _ = self._t(theta)
        return bernstein(self.coefficients, t)

    def dphi(self, theta: np.ndarray) -> np.ndarray:
        """``φ'(θ) = n/(θf−θ0) Σ C(n−1,i) (1−t)^{n−1−i} t^i (ϑ_{i+1} − ϑ_i)`` (docs/theory.md §7.3),
        equal to the course notes' (3.8); zero outside ``[θ0, θf]``."""
        t, inside = self._t(theta)
        n, span = self.degree, self.thetaf - self.theta0
        d = n * np.diff(self.coefficients) / span
        return np.where(inside, bernstein(d, t), 0.0)

    def ddphi(self, theta: np.ndarray) -> np.ndarray:
        """``φ''(θ) = n(n−1)/(θf−θ0)² Σ C(n−2,i) … Δ²ϑ_i``, equal to the course notes' (3.9);
        zero outside ``[θ0, θf]``."""
        t, inside = self._t(theta)
        n, span = self.degree, self.thetaf - self.theta0
        d2 = n * (n - 1) * np.diff(self.coefficients, 2) / span**2
        return np.where(inside, bernstein(d2, t), 0.0)

    def evaluate(self, theta: float) -> tuple[float, float, float]:
        """``(φ, φ', φ'')`` at one float θ by Horner's rule on the power form in ``t``.

        The controller calls this at every right-hand-side evaluation of the
        integrator, where numpy's per-call overhead would dominate.
        """
        span = self.thetaf - self.theta0
        t = (theta - self.theta0) / span
        p = self._power
        if t < 0.0:  # outside the step (the ends themselves belong to it, as in dphi)
            return p[0], 0.0, 0.0
        if t > 1.0:
            return float(self.coefficients[-1]), 0.0, 0.0
        v = d1 = d2 = 0.0
        for k in range(len(p) - 1, -1, -1):
            d2 = d2 * t + 2.0 * d1
            d1 = d1 * t + v
            v = v * t + p[k]
        return v, d1 / span, d2 / (span * span)


Constraint = LinearConstraint | BezierConstraint


def bernstein(coefficients: np.ndarray, t: np.ndarray) -> np.ndarray:
    """``Σ_i C(n,i) (1−t)^{n−i} t^i c_i`` by de Casteljau's algorithm, vectorised over ``t``.

    De Casteljau is a sequence of convex combinations, so it is stable and the result
    stays inside the hull of the coefficients for ``t ∈ [0, 1]``.
    """
    t = np.asarray(t, dtype=float)
    c = np.asarray(coefficients, dtype=float)
    if c.size == 1:
        return np.full(t.shape, c[0])
    b = np.broadcast_to(c, t.shape + c.shape).copy()
    tt = t[..., None]
    for k in range(c.size - 1, 0, -1):
        b = (1.0 - tt) * b[..., :k] + tt * b[..., 1:k + 1]
    return b[..., 0]


def _bernstein_to_power(coefficients: np.ndarray) -> np.ndarray:
    """Power-basis coefficients ``p_k`` with ``Σ_k p_k t^k = Σ_i C(n,i)(1−t)^{n−i} t^i c_i``."""
    n = coefficients.size - 1
    p = np.zeros(n + 1)
    for i, ci in enumerate(coefficients):
        for k in range(i, n + 1):  # (1−t)^{n−i} t^i = Σ_j C(n−i,j) (−1)^j t^{i+j}
            p[k] += comb(n, i) * comb(n - i, k - i) * (-1.0) ** (k - i) * ci
    return p


def _pair(name: str, value: np.ndarray) -> np.ndarray:
    arr = np.asarray(value, dtype=float)
    if arr.shape != (2,) or not np.all(np.isfinite(arr)):
        raise ValueError(f"{name} must be a finite configuration (q1, q2), got {value!r}")
    return arr


# -- steps between footholds ---------------------------------------------------------------
def feet_configuration(model: CompassGait, step_length: float, height_change: float = 0.0
                       ) -> np.ndarray:
    """The configuration with both feet on the ground, the swing foot ahead by
    ``(step_length, height_change)`` (world, horizontal and vertical) [m].

    The legs and the chord between the feet form an isosceles triangle with sides ``l``,
    so the interleg angle is ``ψ = 2 asin(d / 2l)``; the stance leg leans ``(π − ψ)/2``
    above the chord, and ``q2`` follows from the hip → swing foot direction. On flat
    ground this is ``q1 = π/2 + ψ/2``, ``q2 = −2 q1`` (docs/theory.md §7.1).
    """
    dx, dy = _finite("step_length", step_length), _finite("height_change", height_change)
    if dx <= 0.0:
        raise ValueError(f"step_length must be > 0 (the swing foot lands ahead), got {dx}")
    chord = math.hypot(dx, dy)
    if chord >= 2.0 * model.leg_length:
        raise ValueError(f"the footholds are {chord:.4g} m apart, beyond the reach of two legs "
                         f"of length {model.leg_length} m")
    psi = 2.0 * math.asin(chord / (2.0 * model.leg_length))
    # The chord in the model frame: world x mirrored, as seed_to_world does (docs/theory.md §2.2).
    direction = math.atan2(dy, -dx) % (2.0 * math.pi)
    q1 = direction - (math.pi - psi) / 2.0
    hip = model.leg_length * np.array([math.cos(q1), math.sin(q1)])
    swing = np.array([-dx, dy]) - hip
    q12 = math.atan2(swing[1], swing[0])
    q2 = -2.0 * math.pi + (q12 - q1) % (2.0 * math.pi)
    return np.array([q1, q2])


def step_constraint(model: CompassGait, step_length: float, height_change: float = 0.0, *,
                    previous_step_length: float | None = None,
                    previous_height_change: float | None = None,
                    slope_start: float = -1.0, slope_end: float = -1.0,
                    shape_points: npt.ArrayLike | None = None,
                    degree: int = 5) -> BezierConstraint:
    """"A step of length L and height change Δh": a Bézier from feet to feet.

    The step starts where the previous one landed, relabelled (docs/theory.md §6.2, the trailing
    foot ``previous_step_length`` behind and ``previous_height_change`` below), and ends
    with the swing foot on the ground ``step_length`` ahead and ``height_change`` above
    the stance foot (both default to this step's, i.e. a periodic step).

    Args:
        model: the walker (its leg length fixes the configurations).
        step_length, height_change: world horizontal / vertical foot displacement [m].
        previous_step_length, previous_height_change: the same for the step before.
        slope_start, slope_end: ``φ'`` at the ends (> −2 lifts the foot off at the start
            and brings it down at the end, on flat ground).
        shape_points, degree: as in :meth:`BezierConstraint.from_configurations`.
    """
    prev_l = step_length if previous_step_length is None else previous_step_length
    prev_h = height_change if previous_height_change is None else previous_height_change
    q_before = feet_configuration(model, prev_l, prev_h)
    q_start, _ = relabel(q_before, np.zeros(2))
    q_end = feet_configuration(model, step_length, height_change)
    return BezierConstraint.from_configurations(q_start, q_end, slope_start, slope_end,
                                                shape_points=shape_points, degree=degree)


def step_on_terrain(model: CompassGait, terrain: Terrain, stance_x: float, step_length: float,
                    previous_step_length: float | None = None, **shape) -> BezierConstraint:
    """:func:`step_constraint` for the stance foot at world ``x = stance_x`` on ``terrain``,
    landing at ``stance_x + step_length``; the height changes are read off the terrain.

    ``shape`` passes ``slope_start, slope_end, shape_points, degree`` on.
    """
    stance_x = _finite("stance_x", stance_x)
    prev = step_length if previous_step_length is None else previous_step_length
    h = float(terrain.height(stance_x))
    return step_constraint(model, step_length, float(terrain.height(stance_x + step_length)) - h,
                           previous_step_length=prev,
                           previous_height_change=h - float(terrain.height(stance_x - prev)),
                           **shape)


__all__ = ["BezierConstraint", "Constraint", "LinearConstraint", "bernstein",
           "feet_configuration", "step_constraint", "step_on_terrain"]
