"""The impact factor δ and the one-dimensional restricted return map (docs/theory.md §10).

On constraint ``i`` the pre-impact velocity is ``q̇⁻ = Φ_i'(θf) θ̇⁻`` and the impact is
linear in velocity, ``q̇⁺ = Δ(q⁻) q̇⁻`` (:func:`gaitcore.hybrid.impact.impact_matrix`). The hip
torque cannot change the angular momentum about the new stance foot, ``σ = B⊥ M q̇``,
so once the controller has brought the state onto the next constraint ``j``

    θ̇⁺ = δ_ij θ̇⁻,   δ_ij = B⊥ M(q⁺) Δ(q⁻) Φ_i'(θf) / α_j(θ0_j)           [WGC07 §5.4]

and in ``Z = θ̇²`` a step is ``Z_{k+1}⁺ = δ² (Γ_k Z_k⁺ + Ψ_k)``: affine and increasing.
The pair is *impact-invariant* when ``q̇⁺`` is tangent to ``Φ_j'(θ0_j)``; then the state
lands exactly on the next constraint and the controller has no transient.
"""

from __future__ import annotations

import enum
import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from gaitcore.hybrid.impact import impact_matrix, relabel
from gaitcore.model.compass import CompassGait
from gaitcore.vhc.constraints import BezierConstraint, Constraint
from gaitcore.vhc.hzd import HybridZeroDynamics
from gaitcore.vhc.zero_dynamics import ZeroDynamics


@dataclass(frozen=True)
class ImpactFactor:
    """The velocity transfer from the end of constraint ``i`` to the start of ``j``.

    Attributes:
        delta: ``δ_ij`` [–], ``θ̇⁺ = δ θ̇⁻``.
        post_velocity: ``q̇⁺`` per unit ``θ̇⁻``, ``Δ(q⁻) Φ_i'(θf)`` (seed coordinates).
        defect: ``q̇⁺ − δ Φ_j'(θ0_j)`` per unit ``θ̇⁻``: zero for an impact-invariant pair.
        slope_required: the start slope ``φ_j'(θ0_j)`` that would make the pair
            invariant, ``q̇2⁺ / q̇1⁺``.
        configuration_gap: ``|relabel(Φ_i(θf)) − Φ_j(θ0_j)|`` [rad]; ``j`` may follow
            ``i`` only if it is (nearly) zero.
    """

    delta: float
    post_velocity: np.ndarray
    defect: np.ndarray
    slope_required: float
    configuration_gap: float

    @property
    def invariance_defect(self) -> float:
        """``|q̇⁺ − δ Φ_j'|`` per unit ``θ̇⁻`` [–]."""
        return float(np.linalg.norm(self.defect))


def impact_factor(model: CompassGait, before: Constraint, after: Constraint) -> ImpactFactor:
    """``δ`` between the end of ``before`` and the start of ``after`` (docs/theory.md §10.1).

    ``δ = B⊥ M(q⁺) Δ(q⁻) Φ_i'(θf) / α_j(θ0_j)``, ``α_j = B⊥ M(Φ_j) Φ_j'``.
    """
    q_minus = before.configuration(before.thetaf)
    q_plus, _ = relabel(q_minus, np.zeros(2))
    post = impact_matrix(model, q_minus) @ before.tangent(before.thetaf)
    start = after.configuration(after.theta0)
    tangent = after.tangent(after.theta0)
    m_plus = model.mass_matrix(start)
    alpha_j = float(m_plus[0] @ tangent)
    if abs(alpha_j) <= 1e-12 * float(np.max(np.abs(m_plus))):
        raise ValueError("the next constraint is singular at its start: α_j(θ0) = 0")
    delta = float(m_plus[0] @ post) / alpha_j
    with np.errstate(divide="ignore", invalid="ignore"):
        slope = float(post[1] / post[0]) if post[0] != 0.0 else math.nan
    return ImpactFactor(delta=delta, post_velocity=post, defect=post - delta * tangent,
                        slope_required=slope,
                        configuration_gap=float(np.linalg.norm(
                            _wrap_pair(q_plus - start))))


def _wrap_pair(dq: np.ndarray) -> np.ndarray:
    return (dq + math.pi) % (2.0 * math.pi) - math.pi


def make_impact_invariant(model: CompassGait, before: Constraint, after: BezierConstraint
                          ) -> BezierConstraint:
    """``after`` with its start-slope coefficient ``ϑ_1`` chosen so that the pair
    ``(before, after)`` is impact-invariant.

    ``φ_j'(θ0) = n (ϑ_1 − ϑ_0)/(θf − θ0)`` must equal ``q̇2⁺/q̇1⁺``. For a periodic gait
    pass the same curve twice: with degree ``n ≥ 3`` the end of the curve does not
    depend on ``ϑ_1``, so the returned curve is invariant with itself.
    """
    if not isinstance(after, BezierConstraint):
        raise ValueError("after must be a BezierConstraint (its ϑ_1 is adjusted)")
    if before is after and after.degree < 3:
        raise ValueError("a periodic invariant Bézier needs degree ≥ 3: for degree 2, ϑ_1 "
                         "also sets the end slope")
    factor = impact_factor(model, before, after)
    if not math.isfinite(factor.slope_required):
        raise ValueError("the impact leaves the new stance leg at rest (q̇1⁺ = 0): no start "
                         "slope is tangent to it")
    span = after.thetaf - after.theta0
    theta1 = after.coefficients[0] + factor.slope_required * span / after.degree
    return after.with_coefficient(1, theta1)


# -- the restricted Poincaré map ------------------------------------------------------------
class GaitStatus(enum.StrEnum):
    STABLE = "stable"
    UNSTABLE = "unstable"
    NO_GAIT = "no_gait"  # no positive fixed point
    STALLS = "stalls"  # Z* is below the minimum entry speed: the walker stops mid-step
    BACKWARDS = "backwards"  # δ ≤ 0: the impact reverses the phase velocity


@dataclass(frozen=True)
class RestrictedFixedPoint:
    """The periodic orbit of one constraint repeated, from the closed form (docs/theory.md §10.3).

    Attributes:
        status, message: see :class:`GaitStatus`.
        z_star: post-impact ``Z* = δ²Ψ / (1 − δ²Γ)`` [rad²/s²] (``nan`` if none).
        theta_dot_plus, theta_dot_minus: ``sqrt(Z*)`` and ``sqrt(Z*)/δ`` [rad/s].
        multiplier: ``δ²Γ``, the derivative of the restricted map (stable iff < 1).
        delta, Gamma, Psi: the ingredients.
        period: step time ``T(Z*)`` [s] (``nan`` if none).
    """

    status: GaitStatus
    message: str
    z_star: float
    theta_dot_plus: float
    theta_dot_minus: float
    multiplier: float
    delta: float
    Gamma: float
    Psi: float
    period: float

    @property
    def stable(self) -> bool:
        return self.status is GaitStatus.STABLE


def restricted_map(z_plus: float | np.ndarray, delta: float, big_gamma: float, psi: float
                   ) -> np.ndarray:
    """One step of the restricted return map ``Z⁺ ↦ δ² (Γ Z⁺ + Ψ)`` (docs/theory.md §10.3)."""
    return delta * delta * (big_gamma * np.asarray(z_plus, dtype=float) + psi)


def fixed_point(zd: ZeroDynamics | HybridZeroDynamics, factor: ImpactFactor | float
                ) -> RestrictedFixedPoint:
    """``Z* = δ²Ψ / (1 − δ²Γ)`` of a periodic constraint and its stability ``δ²Γ < 1``.

    Args:
        zd: the constraint's zero dynamics.
        factor: δ from the constraint's end to its own start (:func:`impact_factor`).
    """
    delta = float(factor.delta if isinstance(factor, ImpactFactor) else factor)
    big_gamma, psi = zd.Gamma_f, zd.Psi_f
    rho = delta * delta * big_gamma
    nan = math.nan

    def result(status: GaitStatus, message: str, z: float = nan) -> RestrictedFixedPoint:
        ok = math.isfinite(z)
        return RestrictedFixedPoint(
            status=status, message=message, z_star=z,
            theta_dot_plus=math.sqrt(z) if ok else nan,
            theta_dot_minus=math.sqrt(z) / delta if ok else nan, multiplier=rho,
            delta=delta, Gamma=big_gamma, Psi=psi,
            period=float(zd.step_time(z)) if ok else nan)

    if delta <= 0.0:
        return result(GaitStatus.BACKWARDS, f"δ = {delta:.4g} ≤ 0: the impact reverses θ̇")
    if abs(1.0 - rho) < 1e-14:
        return result(GaitStatus.NO_GAIT, "δ²Γ = 1: the restricted map has no isolated "
                      "fixed point")
    z = delta * delta * psi / (1.0 - rho)
    if z <= 0.0:
        return result(GaitStatus.NO_GAIT, f"Z* = δ²Ψ/(1 − δ²Γ) = {z:.4g} ≤ 0: no walking "
                      "speed repeats itself")
    if z <= zd.min_entry_speed:
        return result(GaitStatus.STALLS, f"Z* = {z:.4g} is below the minimum entry speed "
                      f"{zd.min_entry_speed:.4g} rad²/s²: the walker stops mid-step", z)
    if rho < 1.0:
        return result(GaitStatus.STABLE, f"stable gait: Z* = {z:.6g} rad²/s², δ²Γ = "
                      f"{rho:.4g}", z)
    return result(GaitStatus.UNSTABLE, f"unstable gait: δ²Γ = {rho:.4g} ≥ 1", z)


@dataclass(frozen=True)
class StepPrediction:
    """Closed-form prediction of a sequence of steps (no ODE integrated).

    Attributes:
        z_plus: ``Z`` at the start of each step (``z_plus[0]`` is the given entry).
        z_minus: ``Z`` just before each impact.
        completed: how many steps were completed before the walker stalled.
        message: empty, or why the sequence stopped.
    """

    z_plus: np.ndarray
    z_minus: np.ndarray
    completed: int
    message: str

    @property
    def theta_dot_minus(self) -> np.ndarray:
        return np.sqrt(self.z_minus)


def predict_steps(steps: Sequence[tuple[ZeroDynamics, float]], z0: float) -> StepPrediction:
    """Iterate ``Z⁻_k = Γ_k Z⁺_k + Ψ_k``, ``Z⁺_{k+1} = δ_k² Z⁻_k`` from ``Z⁺_0 = z0``.

    Args:
        steps: ``(zero dynamics of step k, δ from step k to step k+1)`` pairs.
        z0: entry ``θ̇²`` of the first step [rad²/s²], > 0.
    """
    z0 = float(z0)
    if not (math.isfinite(z0) and z0 > 0.0):
        raise ValueError(f"z0 must be a finite number > 0, got {z0!r}")
    z_plus: list[float] = [z0]
    z_minus: list[float] = []
    for k, (zd, delta) in enumerate(steps):
        if z_plus[-1] <= zd.min_entry_speed:
            return StepPrediction(np.array(z_plus), np.array(z_minus), k,
                                  f"step {k}: entry Z = {z_plus[-1]:.4g} is below the "
                                  f"minimum {zd.min_entry_speed:.4g}; the walker stalls")
        z_minus.append(zd.Gamma_f * z_plus[-1] + zd.Psi_f)
        z_plus.append(delta * delta * z_minus[-1])
    return StepPrediction(np.array(z_plus), np.array(z_minus), len(z_minus), "")


__all__ = ["GaitStatus", "ImpactFactor", "RestrictedFixedPoint", "StepPrediction",
           "fixed_point", "impact_factor", "make_impact_invariant", "predict_steps",
           "restricted_map"]
