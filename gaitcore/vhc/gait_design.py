"""A periodic HZD gait from a few numbers: the parametrisation the optimiser searches.

Design vector ``x = [q⁻ (n), α_{M−1} (m), α_2 … α_{M−2} (m (M − 3))]``: the pre-impact
configuration, the pre-impact velocity direction and the inner shape. The outputs are the
actuated joints (``H₀ = Bᵀ``), the phase the stance-foot → hip angle; ``α_M = H₀ q⁻``,
``θ⁻ = c q⁻``, and ``θ⁺, α₀, α₁`` follow from the impact
(:func:`~gaitcore.vhc.invariance.make_invariant`), so every design is impact-invariant.
"""

from __future__ import annotations

import math

import numpy as np
from scipy.optimize import least_squares

from gaitcore.model.walker import Walker
from gaitcore.vhc.invariance import make_invariant, strike
from gaitcore.vhc.outputs import VirtualConstraint, hip_phase, joint_outputs


def design_size(walker: Walker, degree: int) -> int:
    m = len(walker.actuated)
    return walker.n + m + m * (degree - 3)


def constraint_from_design(walker: Walker, x: np.ndarray, c: np.ndarray, degree: int
                           ) -> VirtualConstraint:
    """The impact-invariant constraint of design vector ``x`` (module docstring)."""
    n, m = walker.n, len(walker.actuated)
    x = np.asarray(x, dtype=float)
    if x.shape != (design_size(walker, degree),) or not np.all(np.isfinite(x)):
        raise ValueError(f"x must be {design_size(walker, degree)} finite numbers")
    q_minus, pre, inner = x[:n], x[n:n + m], x[n + m:].reshape(degree - 3, m).T
    h0 = joint_outputs(walker)
    end = h0 @ q_minus
    a = np.column_stack([end, end, inner, pre, end])  # α₀, α₁ set by the impact below
    theta_minus = float(c @ q_minus)
    q_plus, _ = walker.relabel(q_minus, np.zeros(n))
    theta_plus = float(c @ q_plus)
    if not theta_plus < theta_minus:
        raise ValueError(f"the impact puts the phase at θ⁺ = {theta_plus:.4g} ≥ θ⁻ = "
                         f"{theta_minus:.4g}")
    return make_invariant(walker, VirtualConstraint(h0, c, theta_plus, theta_minus, a))


def standing_configuration(walker: Walker) -> np.ndarray:
    """Both feet together under an upright stance-foot → hip line, the configuration the
    foot-strike relabelling leaves unchanged, centre of mass as high as it goes."""
    n = walker.n

    def residual(q):
        q_new, _ = walker.relabel(q, np.zeros(n))
        foot = walker.points_world(q, ("swing_foot", "hip"))
        height = walker.com(q)[1]  # upright: the torso above the hip, knees straight
        return np.concatenate([q_new - q, foot[0], [foot[1, 0]], [0.1 * (height - 10.0)]])

    # Several starts: hanging the torso down is a stationary point of the height too.
    starts = np.random.default_rng(0).uniform(-math.pi, math.pi, (8, n))
    starts[:, 0] = math.pi / 2
    best = [least_squares(residual, q0, xtol=1e-14, ftol=1e-14, gtol=1e-14) for q0 in starts]
    return min(best, key=lambda r: r.cost).x


def feet_apart(walker: Walker, step_length: float, q_stand: np.ndarray) -> np.ndarray:
    """A pre-impact configuration with the swing foot ``step_length`` ahead on the ground,
    close to standing (least change from ``q_stand``)."""
    def residual(q):
        foot = walker.points_world(q, ("swing_foot", "hip"))
        return np.concatenate([10.0 * (foot[0] - [step_length, 0.0]), [foot[1, 0] - 0.5 *
                                                                       step_length],
                               0.1 * (q - q_stand)])

    return least_squares(residual, q_stand, xtol=1e-12, ftol=1e-12).x


def initial_design(walker: Walker, step_length: float, degree: int) -> tuple[np.ndarray,
                                                                             np.ndarray]:
    """A generic starting design: feet apart, straight-line outputs; and the phase row."""
    q_stand = standing_configuration(walker)
    q_minus = feet_apart(walker, step_length, q_stand)
    c = hip_phase(walker, q_minus)
    h0 = joint_outputs(walker)
    q_plus, _ = walker.relabel(q_minus, np.zeros(walker.n))
    line = np.linspace(h0 @ q_plus, h0 @ q_minus, degree + 1, axis=1)
    x = np.concatenate([q_minus, line[:, -2], line[:, 2:degree - 1].T.ravel()])
    return x, c


def design_of(walker: Walker, constraint: VirtualConstraint) -> np.ndarray:
    """The design vector of an impact-invariant Bézier constraint (the inverse of
    :func:`constraint_from_design`): to warm-start the optimiser from a found gait."""
    a = np.asarray(constraint.coefficients)
    big_m = constraint.degree
    return np.concatenate([constraint.end, a[:, big_m - 1], a[:, 2:big_m - 1].T.ravel()])


def transition_constraint(walker: Walker, h0: np.ndarray, c: np.ndarray, q_from: np.ndarray,
                          v_from: np.ndarray, q_to: np.ndarray, v_to: np.ndarray,
                          inner: np.ndarray) -> VirtualConstraint:
    """Bézier outputs of a step that follows a step which ended at ``q_from`` with
    ``q̇⁻ ∝ v_from``, and ends at ``q_to`` with ``q̇⁻ ∝ v_to`` (``c v = 1``: per unit θ̇).

    The first two columns follow from the impact after the previous step
    [WGC07 §6.3] (its ``q⁺`` and ``q̇⁺`` lie on this step's manifold), the last two give
    ``Φ(θ⁻) = q_to`` and ``Φ'(θ⁻) = v_to``; ``inner`` is ``α_2 … α_{M−2}``, ``(m, M − 3)``.
    Every step that ends at ``(q_to, v_to)`` is so followed invariantly by every step
    built from it: the motion primitives of a library (docs/theory.md §11.6).
    """
    inner = np.asarray(inner, dtype=float)
    big_m = inner.shape[1] + 3
    q_plus, _ = walker.relabel(np.asarray(q_from, dtype=float), np.zeros(walker.n))
    dq_plus = strike(walker, q_from, v_from)[1]
    th_plus, th_minus = float(c @ q_plus), float(c @ q_to)
    if not th_plus < th_minus:
        raise ValueError(f"the step would start at θ⁺ = {th_plus:.4g} ≥ θ⁻ = {th_minus:.4g}")
    rate = float(c @ dq_plus)
    if not (math.isfinite(rate) and rate > 0.0):
        raise ValueError("the impact into this configuration reverses the walker")
    span = th_minus - th_plus
    a0 = h0 @ q_plus
    a1 = a0 + span / (big_m * rate) * (h0 @ dq_plus)
    a_end = h0 @ np.asarray(q_to, dtype=float)
    a_pre = a_end - span / big_m * (h0 @ np.asarray(v_to, dtype=float))
    coefficients = np.column_stack([a0, a1, inner, a_pre, a_end])
    return VirtualConstraint(h0, c, th_plus, th_minus, coefficients)


__all__ = ["constraint_from_design", "design_of", "design_size", "feet_apart",
           "initial_design", "standing_configuration", "transition_constraint"]
