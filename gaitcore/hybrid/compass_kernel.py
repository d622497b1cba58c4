"""The compass gait's swing dynamics, kinematics and foot strike, compiled.

The same closed forms as :class:`~gaitcore.model.compass.CompassGait` (the equations of
motion (1.9) of ``docs/theory.md``, in the operation order of its ``vector_field`` so
the compiled and the interpreted simulator integrate the same numbers) and as
:mod:`gaitcore.hybrid.impact` (the extended-coordinate impact of [WGC07 §3.4.2]). The
walker is a flat array of constants (:func:`compass_params`).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from gaitcore.model.compass import CompassGait

#: Slots of :func:`compass_params`; ``KIND`` is 0 for the compass gait (the kind of walker
#: array, :mod:`gaitcore.hybrid.walker_kernel`).
K11, K12, MLB, G1, G2, LEG, MASS, COM_A, COM_B, HIP_MASS, TOTAL, KIND = range(12)


def compass_params(model: CompassGait) -> np.ndarray:
    """The constants the compiled kernels read, computed as ``vector_field`` does."""
    m, l, b = model.leg_mass, model.leg_length, model.leg_com_from_hip
    a, g, mh = model.leg_com_from_foot, model.gravity, model.hip_mass
    i1, i2 = model.leg_inertia + m * a * a, model.leg_inertia
    out = np.zeros(12)
    out[K11] = i1 + i2 + mh * l * l + m * (l * l + b * b)
    out[K12] = i2 + m * b * b
    out[MLB] = m * l * b
    out[G1] = g * (m * a + mh * l + m * l)
    out[G2] = m * g * b
    out[LEG], out[MASS], out[COM_A], out[COM_B] = l, m, a, b
    out[HIP_MASS], out[TOTAL] = mh, model.total_mass
    return out


@njit(cache=True, inline="always", error_model="numpy")
def accelerations(p, q1: float, q2: float, dq1: float, dq2: float, u: float
                  ) -> tuple[float, float]:
    """``q̈ = M⁻¹ (B u − C q̇ − G)`` of (1.9), hip torque ``u``."""
    c2, s2 = math.cos(q2), math.sin(q2)
    c12 = math.cos(q1 + q2)
    k12, mlb, g2 = p[K12], p[MLB], p[G2]
    m11 = p[K11] + 2.0 * mlb * c2
    m12 = k12 + mlb * c2
    h = mlb * s2
    r1 = h * (2.0 * dq2 * dq1 + dq2 * dq2) - p[G1] * math.cos(q1) - g2 * c12
    r2 = u - h * dq1 * dq1 - g2 * c12
    det = m11 * k12 - m12 * m12
    return (k12 * r1 - m12 * r2) / det, (m11 * r2 - m12 * r1) / det


@njit(cache=True, inline="always", error_model="numpy")
def swing_foot(p, fx0: float, fy0: float, x) -> tuple[float, float, float, float]:
    """World position and velocity ``(x, y, vx, vy)`` of the swing foot, the stance foot
    at ``(fx0, fy0)`` (the seed frame mirrored, as ``seed_to_world``)."""
    l = p[LEG]
    q1, q12 = x[0], x[0] + x[1]
    w1, w12 = x[2], x[2] + x[3]
    c1, s1, c12, s12 = math.cos(q1), math.sin(q1), math.cos(q12), math.sin(q12)
    return (fx0 - l * (c1 + c12), fy0 + l * (s1 + s12),
            l * (s1 * w1 + s12 * w12), l * (c1 * w1 + c12 * w12))


@njit(cache=True, inline="always", error_model="numpy")
def hip(p, fx0: float, fy0: float, x) -> tuple[float, float]:
    """World position of the hip."""
    return fx0 - p[LEG] * math.cos(x[0]), fy0 + p[LEG] * math.sin(x[0])


@njit(cache=True, error_model="numpy")
def solve_small(a, b):
    """``a⁻¹ b`` by Gaussian elimination with partial pivoting (``a`` is overwritten);
    NaN when ``a`` is singular."""
    n = b.size
    x = b.copy()
    for col in range(n):
        piv = col
        for r in range(col + 1, n):
            if abs(a[r, col]) > abs(a[piv, col]):
                piv = r
        if a[piv, col] == 0.0:
            x[:] = np.nan
            return x
        if piv != col:
            for c in range(n):
                a[col, c], a[piv, c] = a[piv, c], a[col, c]
            x[col], x[piv] = x[piv], x[col]
        for r in range(col + 1, n):
            f = a[r, col] / a[col, col]
            if f != 0.0:
                for c in range(col, n):
                    a[r, c] -= f * a[col, c]
                x[r] -= f * x[col]
    for r in range(n - 1, -1, -1):
        s = x[r]
        for c in range(r + 1, n):
            s -= a[r, c] * x[c]
        x[r] = s / a[r, r]
    return x


@njit(cache=True, error_model="numpy")
def impact(p, q, dq, nx: float, ny: float, tx: float, ty: float, out) -> bool:
    """The foot strike at pre-impact ``(q, q̇)``: writes ``[q⁺ (2), q̇⁺ (2), impulse (2),
    trailing-foot velocity (2)]`` into ``out`` and returns whether it is valid (the
    ground pushes the landing foot along the normal ``(nx, ny)``; the trailing foot
    leaves the ground of normal ``(tx, ty)``), with :func:`impact_map`'s thresholds."""
    l, m, a, b, mh = p[LEG], p[MASS], p[COM_A], p[COM_B], p[HIP_MASS]
    q1, q2 = q[0], q[1]
    s1, c1 = math.sin(q1), math.cos(q1)
    s12, c12 = math.sin(q1 + q2), math.cos(q1 + q2)
    # World-frame Jacobian columns (x, y) of the points (seed frame mirrored).
    d1x, d1y, d12x, d12y = s1, c1, s12, c12
    kkt = np.zeros((6, 6))
    c2 = math.cos(q2)
    kkt[0, 0] = p[K11] + 2.0 * p[MLB] * c2
    kkt[0, 1] = kkt[1, 0] = p[K12] + p[MLB] * c2
    kkt[1, 1] = p[K12]
    # coupling = Σ m_i ∂r_i/∂q, rows (x, y), columns (q1, q2).
    cx1 = m * (a * d1x + l * d1x + b * d12x) + mh * l * d1x
    cy1 = m * (a * d1y + l * d1y + b * d12y) + mh * l * d1y
    cx2, cy2 = m * b * d12x, m * b * d12y
    kkt[0, 2], kkt[1, 2], kkt[0, 3], kkt[1, 3] = cx1, cx2, cy1, cy2
    kkt[2, 0], kkt[2, 1], kkt[3, 0], kkt[3, 1] = cx1, cx2, cy1, cy2
    kkt[2, 2] = kkt[3, 3] = p[TOTAL]
    jac = np.zeros((2, 4))
    jac[0, 0], jac[0, 1] = l * (d1x + d12x), l * d12x
    jac[1, 0], jac[1, 1] = l * (d1y + d12y), l * d12y
    jac[0, 2] = jac[1, 3] = 1.0
    for i in range(2):
        for j in range(4):
            kkt[j, 4 + i] = -jac[i, j]
            kkt[4 + i, j] = jac[i, j]
    rhs = np.zeros(6)
    for i in range(4):
        rhs[i] = kkt[i, 0] * dq[0] + kkt[i, 1] * dq[1]
    sol = solve_small(kkt, rhs)
    out[0] = q1 + q2 + math.pi
    out[1] = -2.0 * math.pi - q2
    out[2] = sol[0] + sol[1]
    out[3] = -sol[1]
    out[4], out[5] = sol[4], sol[5]
    out[6], out[7] = sol[2], sol[3]
    scale = max(1e-12, math.hypot(sol[4], sol[5]))
    pushes = sol[4] * nx + sol[5] * ny > 1e-12 * scale
    v_trail = sol[2] * tx + sol[3] * ty
    lifts = v_trail >= -1e-12 * max(1.0, math.hypot(sol[2], sol[3]))
    return pushes and lifts and math.isfinite(scale)


# -- ground reaction ----------------------------------------------------------------------
@njit(cache=True, error_model="numpy")
def ground_reactions(p, gravity: float, q, dq, u):
    """``(N, 2)`` world-frame force of the ground on the stance foot [N], ``F = Σ mᵢ c̈ᵢ +
    m_tot g ŷ`` [WGC07 §3.5] at each of ``N`` states ``q, q̇`` ``(N, 2)`` under hip torques
    ``u`` ``(N, 1)``, with :func:`accelerations`.

    In the seed frame the masses' first moment is ``Σ mᵢ cᵢ = k₁ (cos q₁, sin q₁) + k₂
    (cos q₁₂, sin q₁₂)``, ``k₁ = m (a + l) + m_H l``, ``k₂ = m b``, so ``Σ mᵢ c̈ᵢ`` is its
    second derivative; the x component is then mirrored as ``seed_to_world`` does.
    ``gravity`` is the model's ``g`` (not a slot of :func:`compass_params`).
    """
    l, m, a, b, mh = p[LEG], p[MASS], p[COM_A], p[COM_B], p[HIP_MASS]
    k1, k2, weight = m * (a + l) + mh * l, m * b, p[TOTAL] * gravity
    out = np.empty((q.shape[0], 2))
    for i in range(q.shape[0]):
        q1, q12, w1, w2 = q[i, 0], q[i, 0] + q[i, 1], dq[i, 0], dq[i, 1]
        a1, a2 = accelerations(p, q[i, 0], q[i, 1], w1, w2, u[i, 0])
        w12, a12 = w1 + w2, a1 + a2
        c1, s1, c12, s12 = math.cos(q1), math.sin(q1), math.cos(q12), math.sin(q12)
        fx = -k1 * (s1 * a1 + c1 * w1 * w1) - k2 * (s12 * a12 + c12 * w12 * w12)
        fy = k1 * (c1 * a1 - s1 * w1 * w1) + k2 * (c12 * a12 - s12 * w12 * w12) + weight
        out[i, 0], out[i, 1] = -fx, fy
    return out
