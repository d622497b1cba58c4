"""Virtual constraints for any walker: outputs ``y = H₀ q − h_d(θ)`` (docs/theory.md §13.1).

One output per actuator. The phase ``θ = c q`` is a linear function of the configuration
that grows monotonically through a step (by default the absolute angle of the line from
the stance foot to the hip, [WGC07 §6.2]); ``s = (θ − θ⁺)/(θ⁻ − θ⁺)`` normalises it to
``[0, 1]``. Each desired output ``h_d,i`` is a Bézier polynomial of degree ``M ≥ 3`` in ``s``
(or a straight line in ``θ``), held flat at its end values outside the step.

With ``H = [H₀; c]`` invertible, ``y = 0`` is the curve ``q = Φ(θ) = H⁻¹ [h_d(θ); θ]``, and

    Φ' = H⁻¹ [h_d'(θ); 1],     Φ'' = H⁻¹ [h_d''(θ); 0].

For the compass gait with ``H₀ = [0, 1]``, ``c = [1, 0]`` this is exactly the constraint
``q2 = φ(q1)`` of :class:`~gaitcore.vhc.constraints.BezierConstraint`.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass, field

import numpy as np

from gaitcore.model.walker import Walker
from gaitcore.vhc.constraints import BezierConstraint, LinearConstraint


def _matrix(name: str, value, shape: tuple[int, ...] | None = None) -> np.ndarray:
    try:
        arr = np.array(value, dtype=float)
    except (TypeError, ValueError) as exc:
        raise ValueError(f"{name} must be an array of numbers, got {value!r}") from exc
    if shape is not None and arr.shape != shape:
        raise ValueError(f"{name} must have shape {shape}, got {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"{name} must be finite")
    arr.flags.writeable = False
    return arr


@dataclass(frozen=True, eq=False)
class VirtualConstraint:
    """``y = H₀ q − h_d(θ)`` with ``θ = c q`` on the step ``[θ⁺, θ⁻]`` [WGC07 §6.2].

    Attributes:
        H0: output matrix, ``(m, n)`` [–]: ``H₀ q`` are the controlled quantities.
        c: phase row, ``(n,)`` [–].
        theta_plus, theta_minus: phase at the start and end of the step [rad],
            ``theta_plus < theta_minus``.
        coefficients: ``(m, M + 1)`` Bézier coefficients ``α_{i,k}`` [rad] of each
            output in ``s``, degree ``M ≥ 3``; or, when ``linear``, ``(m, 2)`` rows
            ``(slope, offset)`` with ``h_d = slope · θ + offset`` everywhere.
        linear: straight-line outputs instead of Bézier polynomials.
    """

    H0: np.ndarray
    c: np.ndarray
    theta_plus: float
    theta_minus: float
    coefficients: np.ndarray
    linear: bool = False
    _h_inv: np.ndarray = field(init=False, repr=False)  # H⁻¹, set by __post_init__

    def __post_init__(self) -> None:
        h0 = _matrix("H0", self.H0)
        if h0.ndim != 2 or h0.shape[0] >= h0.shape[1] or h0.shape[0] < 1:
            raise ValueError(f"H0 must be an (m, n) matrix with 1 ≤ m < n, got {h0.shape}")
        m, n = h0.shape
        c = _matrix("c", self.c, (n,))
        big_h = np.vstack([h0, c])
        if abs(np.linalg.det(big_h)) < 1e-12 * max(1.0, np.abs(big_h).max()) ** n:
            raise ValueError("H0 and c: H = [H0; c] must be invertible (the outputs and the "
                             "phase must fix the configuration)")
        a = _matrix("coefficients", self.coefficients)
        if a.ndim != 2 or a.shape[0] != m:
            raise ValueError(f"coefficients must have one row per output ({m}), got "
                             f"shape {a.shape}")
        if self.linear and a.shape[1] != 2:
            raise ValueError("coefficients of linear outputs must be (m, 2) rows "
                             "(slope, offset)")
        if not self.linear and a.shape[1] < 4:
            raise ValueError(f"Bézier outputs need degree ≥ 3 (at least 4 coefficients per "
                             f"row), got {a.shape[1]}")
        tp, tm = float(self.theta_plus), float(self.theta_minus)
        if not (math.isfinite(tp) and math.isfinite(tm) and tp < tm):
            raise ValueError(f"theta_plus must be < theta_minus (the phase grows through a "
                             f"step), got {self.theta_plus!r}, {self.theta_minus!r}")
        for name, v in (("H0", h0), ("c", c), ("coefficients", a)):
            object.__setattr__(self, name, v)
        object.__setattr__(self, "theta_plus", tp)
        object.__setattr__(self, "theta_minus", tm)
        object.__setattr__(self, "_h_inv", np.linalg.inv(big_h))

    # -- structure ---------------------------------------------------------------------
    @property
    def m(self) -> int:
        return self.H0.shape[0]

    @property
    def n(self) -> int:
        return self.H0.shape[1]

    @property
    def degree(self) -> int:
        return self.coefficients.shape[1] - 1

    @property
    def span(self) -> float:
        return self.theta_minus - self.theta_plus

    def with_coefficients(self, coefficients: np.ndarray, theta_plus: float | None = None,
                          theta_minus: float | None = None) -> VirtualConstraint:
        """A copy with new coefficients (and optionally a new phase range)."""
        return VirtualConstraint(
            self.H0, self.c, self.theta_plus if theta_plus is None else theta_plus,
            self.theta_minus if theta_minus is None else theta_minus, coefficients,
            self.linear)

    # -- desired outputs ------------------------------------------------------------------
    def phase(self, q: np.ndarray) -> np.ndarray:
        """``θ = c q`` [rad], shape ``q.shape[:-1]``."""
        return np.asarray(q, dtype=float) @ self.c

    def s(self, theta: np.ndarray) -> np.ndarray:
        """Normalised phase ``(θ − θ⁺)/(θ⁻ − θ⁺)`` (not clipped)."""
        return (np.asarray(theta, dtype=float) - self.theta_plus) / self.span

    def desired(self, theta: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``h_d, dh_d/dθ, d²h_d/dθ²``, each of shape ``θ.shape + (m,)``."""
        theta = np.asarray(theta, dtype=float)
        a = self.coefficients
        if self.linear:
            slope, offset = a[:, 0], a[:, 1]
            h = theta[..., None] * slope + offset
            return h, np.broadcast_to(slope, h.shape).copy(), np.zeros(h.shape)
        s = self.s(theta)
        inside = ((s >= 0.0) & (s <= 1.0))[..., None]
        t = np.clip(s, 0.0, 1.0)
        big_m, span = self.degree, self.span
        d1 = big_m * np.diff(a, axis=1) / span
        d2 = big_m * (big_m - 1) * np.diff(a, 2, axis=1) / span**2
        h, dh, ddh = _basis(t, big_m) @ a.T, _basis(t, big_m - 1) @ d1.T, \
            _basis(t, big_m - 2) @ d2.T
        return h, np.where(inside, dh, 0.0), np.where(inside, ddh, 0.0)

    # -- the curve q = Φ(θ) ----------------------------------------------------------------
    def curve(self, theta: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``Φ, Φ', Φ''`` of the zero-dynamics manifold, each ``θ.shape + (n,)``."""
        theta = np.asarray(theta, dtype=float)
        h, dh, ddh = self.desired(theta)
        ones = np.ones((*theta.shape, 1))
        hinv = self._h_inv
        q = np.concatenate([h, theta[..., None]], axis=-1) @ hinv.T
        dq = np.concatenate([dh, ones], axis=-1) @ hinv.T
        ddq = np.concatenate([ddh, 0.0 * ones], axis=-1) @ hinv.T
        return q, dq, ddq

    def configuration(self, theta: np.ndarray) -> np.ndarray:
        """``Φ(θ)``, shape ``θ.shape + (n,)``."""
        return self.curve(theta)[0]

    def tangent(self, theta: np.ndarray) -> np.ndarray:
        """``Φ'(θ)``, shape ``θ.shape + (n,)``."""
        return self.curve(theta)[1]

    def state(self, theta: float, theta_dot: float) -> tuple[np.ndarray, np.ndarray]:
        """``(Φ(θ), Φ'(θ) θ̇)``: the state on the manifold at phase ``θ`` and rate ``θ̇``."""
        q, dq, _ = self.curve(np.asarray(float(theta)))
        return q, dq * float(theta_dot)

    @property
    def start(self) -> np.ndarray:
        return self.configuration(np.asarray(self.theta_plus))

    @property
    def end(self) -> np.ndarray:
        return self.configuration(np.asarray(self.theta_minus))

    def output(self, q: np.ndarray, dq: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """``(y, ẏ) = (H₀q − h_d(θ), H₀q̇ − h_d'(θ) c q̇)``, each ``(..., m)``."""
        q, dq = np.asarray(q, dtype=float), np.asarray(dq, dtype=float)
        h, dh, _ = self.desired(self.phase(q))
        return q @ self.H0.T - h, dq @ self.H0.T - dh * self.phase(dq)[..., None]


def _basis(t: np.ndarray, degree: int) -> np.ndarray:
    """Bernstein basis ``C(M,k) tᵏ (1−t)^{M−k}``, shape ``t.shape + (M + 1,)``; the same
    polynomial as :func:`~gaitcore.vhc.constraints.bernstein`'s de Casteljau form.

    Grids repeat (every tabulation of a step samples the same ``s``), so it is cached."""
    if t.ndim == 1 and t.size > 8:
        return _cached_basis(t.tobytes(), degree)
    return _basis_of(t, degree)


@functools.lru_cache(maxsize=64)
def _cached_basis(key: bytes, degree: int) -> np.ndarray:
    out = _basis_of(np.frombuffer(key), degree)
    out.flags.writeable = False
    return out


def _basis_of(t: np.ndarray, degree: int) -> np.ndarray:
    k = np.arange(degree + 1)
    binom = np.array([math.comb(degree, i) for i in k], dtype=float)
    t = t[..., None]
    return binom * t**k * (1.0 - t) ** (degree - k)


# -- constructors ----------------------------------------------------------------------------
def hip_phase(walker: Walker, q: np.ndarray) -> np.ndarray:
    """The phase row ``c`` whose ``c q`` is the absolute angle of the stance-foot → hip line
    (model frame, counter-clockwise) to first order at ``q`` [WGC07 §6.2].

    The angle is linear in ``q`` whenever the links between the stance foot and the hip are
    one link (compass, three-link walker) or two of equal length (RABBIT's tibia and femur:
    the foot–knee–hip triangle is isosceles, so the line turns by half the knee angle);
    then ``c`` is exact everywhere.
    """
    q = np.asarray(q, dtype=float)
    hip = walker.points_world(q, ("hip",))[0]
    jac = walker.point_jacobians(q, ("hip",))[0]
    x, y = -hip[0], hip[1]  # model frame: the world's x mirrored
    jx, jy = -jac[0], jac[1]
    return (x * jy - y * jx) / (x * x + y * y)


def joint_outputs(walker: Walker) -> np.ndarray:
    """``H₀`` that selects the actuated joint coordinates, ``(m, n)`` (``Bᵀ``)."""
    return walker.B.T.copy()


def from_compass_constraint(constraint: BezierConstraint | LinearConstraint
                            ) -> VirtualConstraint:
    """The two-link instance of a compass-gait constraint ``q2 = φ(q1)``: ``H₀ = [0, 1]``,
    ``c = [1, 0]``, identical curve."""
    if isinstance(constraint, LinearConstraint):
        return VirtualConstraint(np.array([[0.0, 1.0]]), np.array([1.0, 0.0]), constraint.theta0,
                                 constraint.thetaf,
                                 np.array([[constraint.slope, constraint.offset]]), linear=True)
    if not isinstance(constraint, BezierConstraint) or constraint.degree < 3:
        raise ValueError("constraint must be a LinearConstraint or a BezierConstraint of "
                         "degree ≥ 3")
    return VirtualConstraint(np.array([[0.0, 1.0]]), np.array([1.0, 0.0]), constraint.theta0,
                             constraint.thetaf, constraint.coefficients[None, :])


__all__ = ["VirtualConstraint", "from_compass_constraint", "hip_phase", "joint_outputs"]
