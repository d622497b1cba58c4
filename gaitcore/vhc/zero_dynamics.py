"""The zero dynamics of a virtual constraint and their closed-form solution.

On the constraint ``q = Φ(θ)`` the walker is a one-degree-of-freedom system

    α(θ) θ̈ + β(θ) θ̇² + γ(θ) = 0                                            (3.1)

with ``α = B⊥ M Φ'``, ``β = B⊥ (M Φ'' + C(Φ, Φ') Φ')``, ``γ = B⊥ G``, ``B⊥ = [1, 0]``.
In ``Z = θ̇²`` it is linear, so ``Z(θ) = Γ(θ, θ0) Z0 + Ψ(θ, θ0)`` (3.3) with

    Γ(θ, θ0) = exp(−∫_{θ0}^{θ} 2β/α),   Ψ(θ, θ0) = −∫_{θ0}^{θ} Γ(θ, s) 2γ(s)/α(s) ds

(docs/theory.md §8.1–8.3, the course notes' (3.4) corrected; [WGC07 ch. 5], [SPC05]). Both
are computed once per constraint on a uniform grid by a sixth-order cumulative
quadrature — no ODE is solved. Everything else along the constraint (hip torque,
stance-foot reaction) is affine in ``Z`` at each θ, so the admissible entry speeds form
one interval (:func:`admissible_interval`, docs/theory.md §9).
"""

from __future__ import annotations

import enum
import functools
import math
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from gaitcore.model.compass import CompassGait, seed_to_world
from gaitcore.vhc.constraints import Constraint
from gaitcore.vhc.phase_grid import refine_max, resolve_dip


class SingularConstraintError(ValueError):
    """``α(θ) = B⊥ M Φ'`` vanishes or changes sign on the step: (3.1) cannot be solved for
    ``θ̈`` there, and the controller's decoupling term ``α / det M`` is zero."""


def alpha_beta_gamma(model: CompassGait, constraint: Constraint, theta: np.ndarray
                     ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``α, β, γ`` of docs/theory.md §8.1 with ``B⊥ = [1, 0]``, each of shape ``θ.shape``.

    ``α = B⊥ M(Φ) Φ'``, ``β = B⊥ (M(Φ) Φ'' + C(Φ, Φ') Φ')``, ``γ = B⊥ G(Φ)``.
    """
    q, dq, ddq = _phi_arrays(constraint, theta)
    m = model.mass_matrix(q)
    c = model.coriolis(q, dq)
    alpha = np.einsum("...j,...j->...", m[..., 0, :], dq)
    beta = (np.einsum("...j,...j->...", m[..., 0, :], ddq)
            + np.einsum("...j,...j->...", c[..., 0, :], dq))
    gamma = model.gravity_vector(q)[..., 0]
    return alpha, beta, gamma


def _phi_arrays(constraint: Constraint, theta: np.ndarray):
    theta = np.asarray(theta, dtype=float)
    return constraint.configuration(theta), constraint.tangent(theta), constraint.curvature(theta)


def _panel_weights(nodes: np.ndarray, a: float) -> np.ndarray:
    """Weights ``w`` with ``∫_a^{a+1} p = Σ w_k p(nodes_k)`` for every quintic ``p``."""
    powers = np.arange(nodes.size)
    vander = nodes[None, :] ** powers[:, None]
    moments = ((a + 1.0) ** (powers + 1) - a ** (powers + 1)) / (powers + 1)
    return np.linalg.solve(vander, moments)


_NODES = np.arange(6.0)
#: Sixth-order panel rules: centred (nodes i−2 … i+3) and the two one-sided end panels.
_CENTRED = _panel_weights(_NODES - 2.0, 0.0)
_FIRST, _SECOND = _panel_weights(_NODES, 0.0), _panel_weights(_NODES, 1.0)


def cumulative_integral(f: np.ndarray, h: float) -> np.ndarray:
    """``F_k = ∫_{x_0}^{x_k} f`` on a uniform grid of spacing ``h`` (``F_0 = 0``), 6th order.

    Each panel ``[x_i, x_{i+1}]`` integrates the quintic through six neighbouring samples
    (``h/1440 (11, −93, 802, 802, −93, 11)`` on ``f_{i−2} … f_{i+3}`` inside, one-sided
    stencils for the two panels at each end), then the panels are summed. Needs at
    least 6 samples; works along the last axis. Error ``O(h⁶)``: ~1e-13 at 1000 points
    across a step.
    """
    f = np.asarray(f, dtype=float)
    n = f.shape[-1]
    if n < 6:
        raise ValueError(f"cumulative_integral needs at least 6 samples, got {n}")
    panels = np.empty((*f.shape[:-1], n - 1))
    inner = np.zeros((*f.shape[:-1], n - 5))
    for k, w in enumerate(_CENTRED):
        inner += w * f[..., k:n - 5 + k]
    panels[..., 2:n - 3] = inner[..., :n - 5]
    head, tail = f[..., :6], f[..., -6:][..., ::-1]
    panels[..., 0] = head @ _FIRST
    panels[..., 1] = head @ _SECOND
    panels[..., -1] = tail @ _FIRST
    panels[..., -2] = tail @ _SECOND
    out = np.zeros(f.shape)
    np.cumsum(panels * h, axis=-1, out=out[..., 1:])
    return out


def gamma_psi(alpha: np.ndarray, beta: np.ndarray, gamma: np.ndarray, h: float
              ) -> tuple[np.ndarray, np.ndarray]:
    """``Γ(θ_k, θ_0)`` and ``Ψ(θ_k, θ_0)`` of (3.3) on a uniform grid (docs/theory.md §8.4).

    With ``I(θ) = ∫_{θ0}^{θ} 2β/α``: ``Γ = exp(−I)`` and, because
    ``Γ(θ, s) = Γ(θ, θ0) / Γ(s, θ0)``, ``Ψ(θ) = −Γ(θ) ∫_{θ0}^{θ} e^{I(s)} 2γ(s)/α(s) ds``:
    two cumulative quadratures.
    """
    integral = cumulative_integral(2.0 * beta / alpha, h)
    big_gamma = np.exp(-integral)
    psi = -big_gamma * cumulative_integral(np.exp(integral) * 2.0 * gamma / alpha, h)
    return big_gamma, psi


def check_alpha(theta: np.ndarray, alpha: np.ndarray, rel_tol: float = 1e-6) -> None:
    """Raise :class:`SingularConstraintError` if ``α`` vanishes or changes sign on the grid."""
    scale = float(np.max(np.abs(alpha))) if alpha.size else 0.0
    if not (np.all(np.isfinite(alpha)) and scale > 0.0):
        raise SingularConstraintError("α = B⊥ M Φ' is zero or not finite on the whole step")
    flips = np.nonzero(np.sign(alpha[1:]) != np.sign(alpha[:-1]))[0]
    if flips.size:
        i = int(flips[0])
        raise SingularConstraintError(
            f"singular constraint: α = B⊥ M Φ' changes sign between θ = {theta[i]:.6f} and "
            f"{theta[i + 1]:.6f} rad, so (3.1) cannot be solved for θ̈ there; make φ' "
            "less steep (α = M11 + M12 φ')")
    small = np.abs(alpha) <= rel_tol * scale
    if np.any(small):
        i = int(np.argmax(small))
        raise SingularConstraintError(
            f"singular constraint: α = B⊥ M Φ' nearly vanishes at θ = {theta[i]:.6f} rad "
            f"(|α| = {abs(alpha[i]):.3g})")


@dataclass(frozen=True, eq=False)
class ZeroDynamics:
    """A constraint's zero dynamics sampled on a uniform grid ``theta`` over one step.

    Attributes:
        model, constraint: what was analysed.
        theta: phase grid ``θ0 … θf`` [rad], shape ``(N,)``.
        alpha, beta, gamma: (3.1) on the grid [kg·m², kg·m², N·m].
        Gamma, Psi: ``Γ(θ, θ0)`` [–] and ``Ψ(θ, θ0)`` [rad²/s²] of (3.3).
        kinetic: ``½ Φ'ᵀ M(Φ) Φ'`` [kg·m²], so the kinetic energy is ``kinetic · Z``.
        potential: ``V(Φ)`` [J] (stance foot at height 0).
        torque_z, torque_0: hip torque ``u = torque_z · Z + torque_0`` [N·m].
        force_z, force_0: world stance-foot reaction ``F = force_z · Z + force_0``
            [N], shape ``(N, 2)``.
        normal: unit upward terrain normal under the stance foot (world).
    """

    model: CompassGait
    constraint: Constraint
    theta: np.ndarray
    alpha: np.ndarray
    beta: np.ndarray
    gamma: np.ndarray
    Gamma: np.ndarray
    Psi: np.ndarray
    kinetic: np.ndarray
    potential: np.ndarray
    torque_z: np.ndarray
    torque_0: np.ndarray
    force_z: np.ndarray
    force_0: np.ndarray
    normal: np.ndarray

    # -- the closed form (3.3) -------------------------------------------------------
    @property
    def Gamma_f(self) -> float:  # noqa: N802 - the course notes' name
        """``Γ(θf, θ0)``: the step's gain on ``Z``."""
        return float(self.Gamma[-1])

    @property
    def Psi_f(self) -> float:  # noqa: N802 - the course notes' name
        """``Ψ(θf, θ0)`` [rad²/s²]: the step's offset on ``Z``."""
        return float(self.Psi[-1])

    def speed_squared(self, z0: float | np.ndarray) -> np.ndarray:
        """``Z(θ; Z0) = Γ Z0 + Ψ`` on the grid, shape ``np.shape(z0) + (N,)`` [rad²/s²]."""
        return np.multiply.outer(np.asarray(z0, dtype=float), self.Gamma) + self.Psi

    def end_speed_squared(self, z0: float | np.ndarray) -> np.ndarray:
        """``Z(θf) = Γ(θf, θ0) Z0 + Ψ(θf, θ0)``."""
        return self.Gamma_f * np.asarray(z0, dtype=float) + self.Psi_f

    @property
    def min_entry_speed(self) -> float:
        """The least ``Z0`` with ``Z > 0`` on the whole step: ``max(0, max_θ −Ψ/Γ)``
        [rad²/s²] (docs/theory.md §8.7); entry ``θ̇0`` must exceed its square root. The
        maximum is taken on the interpolant between grid points, not only at them."""
        return max(0.0, self._speed_edge[0])

    @functools.cached_property
    def _speed_edge(self) -> tuple[float, float]:
        """``(max_θ −Ψ/Γ, where)`` on the interpolant (:func:`refine_max`)."""
        return refine_max(self.theta, -self.Psi / self.Gamma)

    def step_time(self, z0: float | np.ndarray) -> np.ndarray:
        """``T(Z0) = ∫_{θ0}^{θf} dθ / sqrt(Γ Z0 + Ψ)`` [s]; ``inf`` at or below the minimum
        entry speed (the walker stops and falls back)."""
        return self.elapsed_time(z0)[..., -1]

    def elapsed_time(self, z0: float | np.ndarray) -> np.ndarray:
        """Time to reach each grid θ from θ0 [s], shape ``np.shape(z0) + (N,)``.

        The grid quadrature of ``1/√Z``, except around a dip of ``Z`` too sharp for the
        grid (an entry speed just above the minimum), where :func:`resolve_dip`
        integrates it after a substitution (docs/theory.md §8.7)."""
        z0 = np.asarray(z0, dtype=float)
        z = self.speed_squared(z0)
        ok = np.all(z > 0.0, axis=-1) & (z0 > self.min_entry_speed)
        rate = 1.0 / np.sqrt(np.where(ok[..., None], z, 1.0))
        h = self.theta[1] - self.theta[0]
        panels = np.diff(cumulative_integral(rate, h), axis=-1)
        flat_z, flat_p = z.reshape(-1, z.shape[-1]), panels.reshape(-1, panels.shape[-1])
        for r in np.flatnonzero(ok.ravel() & _sharp_dip(flat_z)):
            flat_p[r] = resolve_dip(self.theta, flat_z[r], flat_p[r])
        t = np.zeros(z.shape)
        np.cumsum(flat_p.reshape(panels.shape), axis=-1, out=t[..., 1:])
        return np.where(ok[..., None], t, np.inf)

    # -- along-constraint quantities, affine in Z ------------------------------------
    def energy(self, z: float | np.ndarray) -> np.ndarray:
        """``H = ½ Φ'ᵀ M(Φ) Φ' θ̇² + V(Φ)`` [J] (docs/theory.md §8.6: the course notes' (3.6)
        with its ½ and ``V(Φ)`` corrected); ``z`` is ``Z`` on the grid (or broadcastable to it)."""
        return self.kinetic * np.asarray(z, dtype=float) + self.potential

    def torque(self, z: float | np.ndarray) -> np.ndarray:
        """Hip torque that holds the constraint, ``u(θ, Z)`` [N·m], ``z`` as in :meth:`energy`."""
        return self.torque_z * np.asarray(z, dtype=float) + self.torque_0

    def reaction(self, z: float | np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Stance-foot reaction ``(F_n, F_t)`` [N] along the terrain normal and the forward
        tangent; ``z`` as in :meth:`energy`."""
        fz, f0 = self.resolved_forces()
        z = np.asarray(z, dtype=float)
        return fz[0] * z + f0[0], fz[1] * z + f0[1]

    def resolved_forces(self) -> tuple[np.ndarray, np.ndarray]:
        """The reaction's coefficients in the terrain's frame, ``(F_Z, F_0)``, each of shape
        ``(2, N)``: row 0 the normal force ``F_n = F_Z[0] Z + F_0[0]``, row 1 the forward
        tangential force ``F_t = F_Z[1] Z + F_0[1]`` [N] (tangent ``(n_y, −n_x)``, along the
        ground in the walking direction; docs/theory.md §9)."""
        n = self.normal
        frame = np.array([n, [n[1], -n[0]]])  # rows: normal, forward tangent
        return frame @ self.force_z.T, frame @ self.force_0.T


def _sharp_dip(z: np.ndarray, resolved: float = 50.0) -> np.ndarray:
    """Rows of ``z`` whose minimum may be narrower than ``resolved`` cells: a cheap
    superset of :func:`resolve_dip`'s own test (``Z_m`` against its neighbours' rise)."""
    j = np.argmin(z, axis=-1)
    rows = np.arange(z.shape[0])
    rise = np.maximum(np.abs(z[rows, np.maximum(j - 1, 0)] - z[rows, j]),
                      np.abs(z[rows, np.minimum(j + 1, z.shape[-1] - 1)] - z[rows, j]))
    return z[rows, j] < resolved**2 * rise


def zero_dynamics(model: CompassGait, constraint: Constraint, *, num: int = 1001,
                  normal: npt.ArrayLike = (0.0, 1.0), theta_start: float | None = None,
                  theta_end: float | None = None) -> ZeroDynamics:
    """Tabulate a constraint's zero dynamics on ``num`` uniform phase samples.

    Args:
        model: the walker.
        constraint: a :class:`~gaitcore.vhc.constraints.LinearConstraint` or
            :class:`~gaitcore.vhc.constraints.BezierConstraint`.
        num: grid points, ≥ 7 (6th-order quadrature: 1000 points give ~1e-13).
        normal: unit upward terrain normal under the stance foot (world), for ``F_n, F_t``.
        theta_start, theta_end: analyse a sub-interval (default the step ``[θ0, θf]``).
    Raises:
        SingularConstraintError: ``α`` vanishes or changes sign on the interval.
    """
    if isinstance(num, bool) or not isinstance(num, (int, np.integer)) or num < 7:
        raise ValueError(f"num must be an integer ≥ 7, got {num!r}")
    a = constraint.theta0 if theta_start is None else float(theta_start)
    b = constraint.thetaf if theta_end is None else float(theta_end)
    if not (math.isfinite(a) and math.isfinite(b) and a < b):
        raise ValueError(f"theta_start must be < theta_end, got {a} and {b}")
    n = np.asarray(normal, dtype=float)
    if n.shape != (2,) or not np.all(np.isfinite(n)) or abs(np.hypot(*n) - 1.0) > 1e-9:
        raise ValueError(f"normal must be a unit 2-vector, got {normal!r}")
    theta = np.linspace(a, b, int(num))
    alpha, beta, gamma = alpha_beta_gamma(model, constraint, theta)
    check_alpha(theta, alpha)
    big_gamma, psi = gamma_psi(alpha, beta, gamma, theta[1] - theta[0])
    q, dq, ddq = _phi_arrays(constraint, theta)
    m = model.mass_matrix(q)
    kinetic = 0.5 * np.einsum("...i,...ij,...j->...", dq, m, dq)
    torque_z, torque_0 = _torque_coefficients(model, q, dq, ddq, alpha, beta, gamma)
    force_z, force_0 = _force_coefficients(model, q, dq, ddq, alpha, beta, gamma)
    return ZeroDynamics(model=model, constraint=constraint, theta=theta, alpha=alpha,
                        beta=beta, gamma=gamma, Gamma=big_gamma, Psi=psi, kinetic=kinetic,
                        potential=model.potential_energy(q), torque_z=torque_z,
                        torque_0=torque_0, force_z=force_z, force_0=force_0, normal=n)


def _torque_coefficients(model, q, dq, ddq, alpha, beta, gamma):
    """Row 2 of ``M q̈ + C q̇ + G = B u`` with ``q̈ = Φ'' Z + Φ' θ̈``, ``θ̈ = −(β Z + γ)/α``:
    ``u = (b₂ − a₂ β/α) Z + (G₂ − a₂ γ/α)``, ``a₂ = (M Φ')₂``, ``b₂ = (M Φ'' + C Φ')₂``."""
    m = model.mass_matrix(q)
    a2 = np.einsum("...j,...j->...", m[..., 1, :], dq)
    b2 = (np.einsum("...j,...j->...", m[..., 1, :], ddq)
          + np.einsum("...j,...j->...", model.coriolis(q, dq)[..., 1, :], dq))
    return b2 - a2 * beta / alpha, model.gravity_vector(q)[..., 1] - a2 * gamma / alpha


def _force_coefficients(model, q, dq, ddq, alpha, beta, gamma):
    """Stance-foot reaction ``F = m_tot (a_com + g ŷ)`` (world), affine in ``Z``.

    The COM is ``r_c = (K1 e(q1) + K2 e(q1 + q2)) / m_tot`` (seed frame) with
    ``K1 = m a + m_H l + m l``, ``K2 = m b``. Along the constraint
    ``a_com = r_c'' Z + r_c' θ̈`` with ``θ̈ = −(β Z + γ)/α``.
    """
    m, l, a, b = model.leg_mass, model.leg_length, model.leg_com_from_foot, model.leg_com_from_hip
    k1, k2 = m * a + model.hip_mass * l + m * l, m * b
    th, sw = q[..., 0], q[..., 0] + q[..., 1]
    rate = dq[..., 0] + dq[..., 1]  # d(q1 + q2)/dθ
    e1, e12 = np.stack([np.cos(th), np.sin(th)], -1), np.stack([np.cos(sw), np.sin(sw)], -1)
    p1, p12 = np.stack([-np.sin(th), np.cos(th)], -1), np.stack([-np.sin(sw), np.cos(sw)], -1)
    d1 = k1 * p1 + k2 * p12 * rate[..., None]  # m_tot r_c'
    d2 = -k1 * e1 + k2 * (-e12 * rate[..., None] ** 2 + p12 * ddq[..., 1:2])  # m_tot r_c''
    d1, d2 = seed_to_world(d1), seed_to_world(d2)
    weight = np.array([0.0, model.total_mass * model.gravity])
    force_z = d2 - d1 * (beta / alpha)[..., None]
    force_0 = weight - d1 * (gamma / alpha)[..., None]
    return force_z, force_0


# -- the admissible entry speeds (docs/theory.md §9) ------------------------------------
class Limit(enum.StrEnum):
    """Which limit bounds the admissible entry speeds."""

    NONE = "none"
    POSITIVE_SPEED = "positive_speed"  # Z > 0 on the whole step
    TORQUE = "torque"  # |u| ≤ u_max
    NORMAL_FORCE = "normal_force"  # F_n ≥ min_normal_force
    FRICTION = "friction"  # |F_t| ≤ μ F_n


@dataclass(frozen=True)
class AdmissibleInterval:
    """The entry speeds ``Z0 = θ̇0²`` from which a constraint's step respects its limits.

    Attributes:
        z_lo, z_hi: the interval [rad²/s²]; ``z_hi`` is ``inf`` when nothing bounds it.
        lower_limit, upper_limit: which :class:`Limit` binds at each end.
        theta_lo, theta_hi: the phase [rad] where that limit is active (``nan`` if none).
        feasible: ``z_lo < z_hi``.
        message: a sentence for the user.
    """

    z_lo: float
    z_hi: float
    lower_limit: Limit
    upper_limit: Limit
    theta_lo: float
    theta_hi: float
    feasible: bool
    message: str

    def contains(self, z0: float) -> bool:
        return self.feasible and self.z_lo < z0 < self.z_hi


def admissible_interval(zd: ZeroDynamics, *, positive_speed: bool = True,
                        u_max: float | None = None, min_normal_force: float | None = None,
                        mu: float | None = None) -> AdmissibleInterval:
    """The interval ``[Z_lo, Z_hi]`` of entry speeds satisfying the chosen limits.

    Each quantity ``Q(θ, Z) = Q_Z Z + Q_0`` with ``Z = Γ Z0 + Ψ`` (3.3) is affine in ``Z0``
    at each θ, so ``Q ≤ 0`` for all θ is an intersection of half-lines: one interval.

    Args:
        zd: the constraint's zero dynamics.
        positive_speed: require ``Z > 0`` on the whole step (the walker gets over).
        u_max: hip-torque limit ``|u| ≤ u_max`` [N·m], > 0, or None.
        min_normal_force: require ``F_n ≥ min_normal_force`` [N] (0: the foot stays down).
        mu: friction coefficient, ``|F_t| ≤ μ F_n`` [–], ≥ 0, or None.
    """
    gam, psi = zd.Gamma, zd.Psi
    rows = [(limit, q_0 + q_z * psi, q_z * gam)  # a + b Z0 ≤ 0 for each θ
            for limit, q_z, q_0 in limit_rows(zd, positive_speed=positive_speed, u_max=u_max,
                                              min_normal_force=min_normal_force, mu=mu)]
    return _intersect(zd.theta, rows)


def limit_rows(zd: ZeroDynamics, *, positive_speed: bool = True, u_max: float | None = None,
               min_normal_force: float | None = None, mu: float | None = None
               ) -> list[tuple[Limit, np.ndarray, np.ndarray]]:
    """Every chosen limit as ``Q_Z Z + Q_0 ≤ 0`` at each θ of the grid: ``(limit, Q_Z, Q_0)``
    (docs/theory.md §9.1); the arguments as in :func:`admissible_interval`."""
    fz, f0 = zd.resolved_forces()
    ones = np.ones_like(zd.theta)
    rows: list[tuple[Limit, np.ndarray, np.ndarray]] = []
    if positive_speed:
        rows.append((Limit.POSITIVE_SPEED, -ones, 0.0 * ones))
    if u_max is not None:
        u_max = _positive("u_max", u_max)
        rows.append((Limit.TORQUE, zd.torque_z, zd.torque_0 - u_max))
        rows.append((Limit.TORQUE, -zd.torque_z, -zd.torque_0 - u_max))
    if min_normal_force is not None:
        fmin = float(min_normal_force)
        if not math.isfinite(fmin):
            raise ValueError(f"min_normal_force must be finite, got {min_normal_force!r}")
        rows.append((Limit.NORMAL_FORCE, -fz[0], fmin - f0[0]))
    if mu is not None:
        mu = float(mu)
        if not (math.isfinite(mu) and mu >= 0.0):
            raise ValueError(f"mu must be a finite number ≥ 0, got {mu!r}")
        rows.append((Limit.FRICTION, fz[1] - mu * fz[0], f0[1] - mu * f0[0]))
        rows.append((Limit.FRICTION, -fz[1] - mu * fz[0], -f0[1] - mu * f0[0]))
    return rows


def feasible_band(zd: ZeroDynamics, *, positive_speed: bool = True,
                  u_max: float | None = None, min_normal_force: float | None = None,
                  mu: float | None = None) -> tuple[np.ndarray, np.ndarray]:
    """The speeds ``Z = θ̇²`` allowed at each θ of the grid: ``z_lo(θ) ≤ Z ≤ z_hi(θ)``
    [rad²/s²], shape ``(N,)`` each — the pointwise band of the phase portrait, where every
    chosen limit holds (docs/theory.md §9.1). ``z_hi`` is ``inf`` where nothing bounds Z
    from above; ``z_lo > z_hi`` where no speed is allowed. The arguments as in
    :func:`admissible_interval`, whose entry speeds are those whose curve
    ``Z = Γ Z0 + Ψ`` stays in this band.
    """
    return band_of_rows(zd.theta, limit_rows(zd, positive_speed=positive_speed, u_max=u_max,
                                             min_normal_force=min_normal_force, mu=mu))


def band_of_rows(theta: np.ndarray, rows) -> tuple[np.ndarray, np.ndarray]:
    """``(z_lo, z_hi)`` at each θ of ``theta`` of the limits ``rows`` (``(name, q_Z, q_0)``,
    each ``q_Z Z + q_0 ≤ 0`` pointwise): ``Q_Z > 0`` bounds ``Z`` from above, ``Q_Z < 0``
    from below, and a row with ``q_Z = 0`` and ``q_0 > 0`` allows no speed
    (``z_hi = −inf``). The compass gait's and any walker's band (docs/theory.md §9.3)."""
    lo = np.full_like(theta, -math.inf)
    hi = np.full_like(theta, math.inf)
    for _, q_z, q_0 in rows:
        with np.errstate(divide="ignore", invalid="ignore"):
            bound = -q_0 / q_z
        hi = np.where(q_z > 0.0, np.minimum(hi, bound), hi)
        lo = np.where(q_z < 0.0, np.maximum(lo, bound), lo)
        hi = np.where((q_z == 0.0) & (q_0 > 0.0), -math.inf, hi)
    return lo, hi


def _positive(name: str, value: float) -> float:
    value = float(value)
    if not (math.isfinite(value) and value > 0.0):
        raise ValueError(f"{name} must be a finite number > 0, got {value!r}")
    return value


def _intersect(theta: np.ndarray, rows) -> AdmissibleInterval:
    """Intersect the half-lines ``a_k + b_k Z0 ≤ 0`` of every row and grid point."""
    lo, hi = -math.inf, math.inf
    lo_lim = hi_lim = Limit.NONE
    th_lo = th_hi = math.nan
    for limit, a, b in rows:
        scale = np.maximum(np.abs(a), 1.0) * 1e-14
        flat = np.abs(b) <= scale
        if np.any(flat & (a > 0.0)):  # violated whatever Z0 is
            i = int(np.argmax(flat & (a > 0.0)))
            return AdmissibleInterval(math.nan, math.nan, limit, limit, float(theta[i]),
                                      float(theta[i]), False,
                                      f"the {limit.value} limit fails at θ = {theta[i]:.4f} "
                                      "rad for every entry speed")
        with np.errstate(divide="ignore", invalid="ignore"):
            bound = -a / b
        # The bounds are extrema over θ: refined between grid points, so that each edge
        # errs on the safe side of the grid's value (docs/theory.md §9.2).
        neg_up, t_up = refine_max(theta, np.where(~flat & (b > 0.0), -bound, -math.inf))
        down, t_down = refine_max(theta, np.where(~flat & (b < 0.0), bound, -math.inf))
        if -neg_up < hi:
            hi, hi_lim, th_hi = -neg_up, limit, t_up
        if down > lo:
            lo, lo_lim, th_lo = down, limit, t_down
    feasible = lo < hi
    if feasible:
        message = (f"admissible entry speeds Z0 ∈ ({lo:.6g}, {hi:.6g}) rad²/s², bounded "
                   f"below by {lo_lim.value} and above by {hi_lim.value}")
    else:
        message = (f"no admissible entry speed: {lo_lim.value} needs Z0 > {lo:.6g} but "
                   f"{hi_lim.value} needs Z0 < {hi:.6g} rad²/s²")
    return AdmissibleInterval(lo, hi, lo_lim, hi_lim, th_lo, th_hi, feasible, message)


__all__ = ["AdmissibleInterval", "Limit", "SingularConstraintError", "ZeroDynamics",
           "admissible_interval", "alpha_beta_gamma", "band_of_rows", "check_alpha",
           "cumulative_integral", "feasible_band", "gamma_psi", "limit_rows", "zero_dynamics"]
