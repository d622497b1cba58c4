"""Compiled feedback linearisation of the outputs ``y = H₀ q − h_d(c q)`` (docs/theory.md §13.5).

With ``q̈ = M⁻¹ (B u − h)`` and ``J = H₀ − h_d'(θ) c`` the outputs obey

    ÿ = J M⁻¹ (B u − h) − h_d''(θ) (c q̇)²,

so ``u = (J M⁻¹ B)⁻¹ (v + J M⁻¹ h + h_d'' (c q̇)²)`` with ``v = −k_p y − k_d ẏ`` gives
``ÿ + k_d ẏ + k_p y = 0`` [WGC07 §5.1]; each torque is then clipped to its limit. The
numpy twin is :meth:`gaitcore.vhc.hzd_controller.HZDController.reference_torque`.

:func:`tabulate` evaluates the zero dynamics' coefficients on a phase grid, point by
point, from the model kernels; its numpy twin is
:func:`gaitcore.vhc.hzd.tabulate_numpy`.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from gaitcore.model.kernels import (
    bias,
    energy,
    gauss_solve,
    gravity_vector,
    mass_matrix,
    point_state,
    stance_force,
)


@njit(cache=True, error_model="numpy")
def _casteljau(row, t: float) -> float:
    """``Σ_k C(M, k) (1 − t)^(M−k) t^k row[k]``, summed without a work array."""
    big_m = row.size - 1
    s = 1.0 - t
    total, coef, tk = 0.0, 1.0, 1.0
    for k in range(big_m + 1):
        total += coef * tk * s ** (big_m - k) * row[k]
        coef = coef * (big_m - k) / (k + 1)
        tk *= t
    return total


@njit(cache=True, error_model="numpy")
def desired(a, d1, d2, linear: bool, theta_plus: float, theta_minus: float, theta: float):
    """``(h_d, h_d', h_d'')`` at one phase, each ``float64[m]`` (flat outside the step)."""
    m = a.shape[0]
    h, dh, ddh = np.empty(m), np.zeros(m), np.zeros(m)
    if linear:
        for i in range(m):
            h[i] = a[i, 0] * theta + a[i, 1]
            dh[i] = a[i, 0]
        return h, dh, ddh
    s = (theta - theta_plus) / (theta_minus - theta_plus)
    t = min(1.0, max(0.0, s))
    for i in range(m):
        h[i] = _casteljau(a[i], t)
        if 0.0 <= s <= 1.0:
            dh[i] = _casteljau(d1[i], t)
            ddh[i] = _casteljau(d2[i], t)
    return h, dh, ddh


@njit(cache=True, error_model="numpy")
def _cholesky_solve_columns(a, b) -> None:
    """``b ← a⁻¹ b`` for symmetric positive definite ``a`` (n×n) and every column of ``b``;
    NaN where ``a`` is not positive definite (one factorisation for all columns)."""
    n = a.shape[0]
    low = np.zeros((n, n))
    for j in range(n):
        s = a[j, j]
        for k in range(j):
            s -= low[j, k] * low[j, k]
        low[j, j] = math.sqrt(s) if s > 0.0 else np.nan
        for i in range(j + 1, n):
            t = a[i, j]
            for k in range(j):
                t -= low[i, k] * low[j, k]
            low[i, j] = t / low[j, j]
    for col in range(b.shape[1]):
        for i in range(n):
            t = b[i, col]
            for k in range(i):
                t -= low[i, k] * b[k, col]
            b[i, col] = t / low[i, i]
        for i in range(n - 1, -1, -1):
            t = b[i, col]
            for k in range(i + 1, n):
                t -= low[k, i] * b[k, col]
            b[i, col] = t / low[i, i]


@njit(cache=True, error_model="numpy")
def decoupled(mass, hb, act, h0, c, a, d1, d2, linear: bool, theta_plus: float,
              theta_minus: float, kp: float, kd: float, u_max, q, dq):
    """The saturated torques ``u`` (``float64[m]``) from ``M`` and ``h`` at ``(q, q̇)``,
    and ``[M⁻¹h, M⁻¹B]`` (``float64[n, m + 1]``), so that ``q̈ = M⁻¹B u − M⁻¹h`` costs the
    caller no second solve. Plain loops and Cholesky (``M`` is positive definite): the
    law runs in the integrator's inner loop, where LAPACK's call overhead dominates."""
    n, m = q.size, act.size
    theta = 0.0
    rate = 0.0
    for k in range(n):
        theta += c[k] * q[k]
        rate += c[k] * dq[k]
    h, dh, ddh = desired(a, d1, d2, linear, theta_plus, theta_minus, theta)
    sol = np.zeros((n, m + 1))
    sol[:, 0] = hb
    for j in range(m):
        sol[act[j], j + 1] = 1.0
    _cholesky_solve_columns(mass, sol)
    gain = np.empty((m, m))
    v = np.empty(m)
    for i in range(m):
        js0, y, dy = 0.0, -h[i], 0.0
        for k in range(n):
            jik = h0[i, k] - dh[i] * c[k]
            js0 += jik * sol[k, 0]
            y += h0[i, k] * q[k]
            dy += jik * dq[k]
        for j in range(m):
            acc = 0.0
            for k in range(n):
                acc += (h0[i, k] - dh[i] * c[k]) * sol[k, j + 1]
            gain[i, j] = acc
        v[i] = -kp * y - kd * dy + js0 + ddh[i] * rate * rate
    u = gauss_solve(gain, v)
    ok = True
    for j in range(m):
        ok = ok and math.isfinite(u[j])
    for j in range(m):
        u[j] = min(u_max[j], max(-u_max[j], u[j] if ok else 0.0))
    return u, sol


@njit(cache=True, error_model="numpy")
def hzd_torque(parent, geom, gravity: float, act, h0, c, a, d1, d2, linear: bool,
               theta_plus: float, theta_minus: float, kp: float, kd: float, u_max, q, dq):
    """Saturated feedback-linearising torques ``float64[m]`` at state ``(q, q̇)``.

    ``act[j]`` is the coordinate motor ``j`` drives; ``u_max[j]`` its limit (``inf``: none).
    A singular decoupling matrix gives zero torque (no torque can steer ``y`` there).
    """
    mass = mass_matrix(parent, geom, q)
    hb = bias(parent, geom, gravity, q, dq)
    return decoupled(mass, hb, act, h0, c, a, d1, d2, linear, theta_plus, theta_minus, kp,
                     kd, u_max, q, dq)[0]


@njit(cache=True, error_model="numpy")
def tabulate(parent, geom, gravity: float, act, b_perp, q, dq, ddq, swing_link: int,
             swing_px: float, swing_py: float):
    """Along ``q = Φ(θ_k)``, ``Φ'``, ``Φ''`` (each ``(N, n)``): ``α, β, γ`` and the pieces
    affine in ``Z`` that :func:`gaitcore.vhc.hzd.hybrid_zero_dynamics` assembles.

    Returns ``(abc (N, 3), rest (N, n), mdq (N, n), grav (N, n), kinetic (N,),
    potential (N,), foot (N, 2))``: ``rest = M Φ'' + C(Φ, Φ') Φ'``, ``mdq = M Φ'``,
    ``grav = G``, and the swing foot in the model frame.
    """
    big_n, n = q.shape
    abc = np.empty((big_n, 3))
    rest, mdq, grav = np.empty((big_n, n)), np.empty((big_n, n)), np.empty((big_n, n))
    kinetic, potential, foot = np.empty(big_n), np.empty(big_n), np.empty((big_n, 2))
    for k in range(big_n):
        mass = mass_matrix(parent, geom, q[k])
        g = gravity_vector(parent, geom, gravity, q[k])
        hb = bias(parent, geom, gravity, q[k], dq[k])
        mdq[k] = mass @ dq[k]
        rest[k] = mass @ ddq[k] + hb - g
        grav[k] = g
        abc[k, 0] = b_perp @ mdq[k]
        abc[k, 1] = b_perp @ rest[k]
        abc[k, 2] = b_perp @ g
        kinetic[k], potential[k] = energy(parent, geom, gravity, q[k], dq[k])
        x, y, _, _ = point_state(parent, geom, q[k], dq[k], swing_link, swing_px, swing_py)
        foot[k, 0], foot[k, 1] = x, y
    return abc, rest, mdq, grav, kinetic, potential, foot


@njit(cache=True, error_model="numpy")
def reactions(parent, geom, gravity: float, bmat, q, dq, torque_z, torque_0):
    """World-frame-free ground reactions at ``Z = 0`` and ``Z = 1`` (model frame), each
    ``(N, 2)``: the reaction is affine in ``Z``."""
    big_n, n = q.shape
    f0, f1 = np.empty((big_n, 2)), np.empty((big_n, 2))
    zero = np.zeros(n)
    for k in range(big_n):
        f0[k, 0], f0[k, 1] = stance_force(parent, geom, gravity, bmat, q[k], zero,
                                          torque_0[k])
        f1[k, 0], f1[k, 1] = stance_force(parent, geom, gravity, bmat, q[k], dq[k],
                                          torque_z[k] + torque_0[k])
    return f0, f1
