"""The admissible entry speeds of a walker's virtual constraint (docs/theory.md §13.4).

Each limit is a quantity ``Q(θ, Z) = Q_Z Z + Q_0`` with ``Z = Γ Z⁺ + Ψ`` at each θ of the
grid, so ``Q ≤ 0`` over the step is an intersection of half-lines in ``Z⁺``: one interval.
The rows: ``Z > 0`` (the walker gets over), ``|u_j| ≤ u_max,j`` for every actuator,
``F_n ≥ F_min`` (the stance foot stays down) and ``|F_t| ≤ μ F_n`` (it does not slip).
The swing foot's clearance depends on the configuration only, so it is reported as a
property of the curve (:func:`swing_clearance`), not of ``Z⁺``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from gaitcore.vhc.hzd import HybridZeroDynamics
from gaitcore.vhc.zero_dynamics import band_of_rows


@dataclass(frozen=True)
class HZDInterval:
    """The interval ``(z_lo, z_hi)`` of entry speeds ``Z⁺ = θ̇⁺²`` [rad²/s²].

    Attributes:
        z_lo, z_hi: the bounds (``z_hi = inf`` when nothing bounds it above).
        lower_limit, upper_limit: the binding limit at each end: ``"positive_speed"``,
            ``"torque:<joint>"``, ``"normal_force"``, ``"friction"`` or ``"none"``.
        theta_lo, theta_hi: the phase where it binds [rad] (``nan`` if none).
        feasible: ``z_lo < z_hi``.
        message: a sentence for the user.
    """

    z_lo: float
    z_hi: float
    lower_limit: str
    upper_limit: str
    theta_lo: float
    theta_hi: float
    feasible: bool
    message: str

    def contains(self, z0: float) -> bool:
        return self.feasible and self.z_lo < z0 < self.z_hi


def limit_rows(zd: HybridZeroDynamics, *, torque_limits: np.ndarray | None = None,
               min_normal_force: float | None = 0.0, mu: float | None = None
               ) -> list[tuple[str, np.ndarray, np.ndarray]]:
    """Each limit as ``(name, q_z, q_0)`` with ``q_z Z + q_0 ≤ 0`` required on the grid."""
    rows = [("positive_speed", -np.ones_like(zd.theta), np.zeros_like(zd.theta))]
    limits = zd.walker.torque_limits if torque_limits is None else np.asarray(
        torque_limits, dtype=float)
    names = [zd.walker.links[i].joint_name or zd.walker.links[i].name
             for i in zd.walker.actuated]
    if limits.shape != (len(names),) or np.any(~(limits > 0.0)):
        raise ValueError(f"torque_limits must be {len(names)} numbers > 0 (inf for none), "
                         f"got {torque_limits!r}")
    for j, name in enumerate(names):
        if math.isfinite(limits[j]):
            tz, t0 = zd.torque_z[:, j], zd.torque_0[:, j]
            rows += [(f"torque:{name}", tz, t0 - limits[j]),
                     (f"torque:{name}", -tz, -t0 - limits[j])]
    fz, f0 = zd.normal_tangent()
    if min_normal_force is not None:
        fmin = float(min_normal_force)
        if not math.isfinite(fmin):
            raise ValueError(f"min_normal_force must be finite, got {min_normal_force!r}")
        rows.append(("normal_force", -fz[0], fmin - f0[0]))
    if mu is not None:
        mu = float(mu)
        if not (math.isfinite(mu) and mu >= 0.0):
            raise ValueError(f"mu must be a finite number ≥ 0, got {mu!r}")
        rows += [("friction", fz[1] - mu * fz[0], f0[1] - mu * f0[0]),
                 ("friction", -fz[1] - mu * fz[0], -f0[1] - mu * f0[0])]
    return rows


def hzd_admissible_interval(zd: HybridZeroDynamics, *, torque_limits: np.ndarray | None = None,
                            min_normal_force: float | None = 0.0, mu: float | None = None
                            ) -> HZDInterval:
    """The entry speeds from which the step respects every limit.

    Args:
        zd: the zero dynamics.
        torque_limits: ``|u_j| ≤`` these [N·m], one per actuator (``inf``: none); default
            the walker's own joint limits.
        min_normal_force: ``F_n ≥`` this [N] (``None``: not checked).
        mu: friction coefficient ``|F_t| ≤ μ F_n`` (``None``: not checked).
    """
    rows = limit_rows(zd, torque_limits=torque_limits, min_normal_force=min_normal_force,
                      mu=mu)
    lo, hi, lo_name, hi_name = -math.inf, math.inf, "none", "none"
    th_lo = th_hi = math.nan
    theta = zd.theta
    for name, q_z, q_0 in rows:
        a, b = q_0 + q_z * zd.Psi, q_z * zd.Gamma  # a + b Z⁺ ≤ 0
        flat = np.abs(b) <= np.maximum(np.abs(a), 1.0) * 1e-14
        if np.any(flat & (a > 0.0)):
            i = int(np.argmax(flat & (a > 0.0)))
            return HZDInterval(math.nan, math.nan, name, name, float(theta[i]),
                               float(theta[i]), False, f"the {name} limit fails at θ = "
                               f"{theta[i]:.4f} rad for every entry speed")
        with np.errstate(divide="ignore", invalid="ignore"):
            bound = -a / b
        up = np.where(~flat & (b > 0.0), bound, math.inf)
        down = np.where(~flat & (b < 0.0), bound, -math.inf)
        i, j = int(np.argmin(up)), int(np.argmax(down))
        if up[i] < hi:
            hi, hi_name, th_hi = float(up[i]), name, float(theta[i])
        if down[j] > lo:
            lo, lo_name, th_lo = float(down[j]), name, float(theta[j])
    if lo < hi:
        message = (f"admissible entry speeds Z⁺ ∈ ({lo:.6g}, {hi:.6g}) rad²/s², bounded "
                   f"below by {lo_name} and above by {hi_name}")
    else:
        message = (f"no admissible entry speed: {lo_name} needs Z⁺ > {lo:.6g} but "
                   f"{hi_name} needs Z⁺ < {hi:.6g} rad²/s²")
    return HZDInterval(lo, hi, lo_name, hi_name, th_lo, th_hi, lo < hi, message)


def hzd_feasible_band(zd: HybridZeroDynamics, *, torque_limits: np.ndarray | None = None,
                      min_normal_force: float | None = 0.0, mu: float | None = None
                      ) -> tuple[np.ndarray, np.ndarray]:
    """The speeds ``Z = θ̇²`` allowed at each θ of the grid, ``z_lo(θ) ≤ Z ≤ z_hi(θ)``
    [rad²/s²], shape ``(N,)`` each: the pointwise band of the phase portrait, where every
    limit of :func:`hzd_admissible_interval` holds (docs/theory.md §9.3, §13.4).

    Each row ``q_Z Z + q_0 ≤ 0`` bounds ``Z`` at each θ alone (the torques and the reaction
    are affine in ``Z`` there), so the band is exact on the grid. ``z_hi`` is ``inf`` where
    nothing bounds ``Z`` from above; ``z_lo > z_hi`` where no speed is allowed (a row with
    ``q_Z = 0`` and ``q_0 > 0`` sets ``z_hi = −inf``). The arguments as in
    :func:`hzd_admissible_interval`, whose entry speeds are those whose curve
    ``Z = Γ Z⁺ + Ψ`` stays in this band.
    """
    return band_of_rows(zd.theta, limit_rows(zd, torque_limits=torque_limits,
                                             min_normal_force=min_normal_force, mu=mu))


def swing_clearance(zd: HybridZeroDynamics) -> np.ndarray:
    """Height of the swing foot above the stance foot's ground along the step [m], ``(N,)``."""
    return zd.swing_foot[:, 1]


__all__ = ["HZDInterval", "hzd_admissible_interval", "hzd_feasible_band", "limit_rows",
           "swing_clearance"]
