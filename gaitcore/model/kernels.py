"""Compiled rigid-body kernels of the planar walker: plain loops over link arrays.

A walker is a tree of ``n`` rigid links rooted at the stance foot (a passive pivot), one
revolute joint per link (the root's joint is the pivot), described by two arrays:

``parent: int64[n]``
    index of each link's parent, ``-1`` for the root; parents come before children
    (``parent[i] < i``).
``geom: float64[n, K]`` with ``K = 8`` columns (constants below):
    ``JX, JY``  joint position in the parent's frame [m] (ignored for the root, whose frame
    origin is the stance foot); ``JPHI`` joint offset angle [rad]; ``CX, CY`` centre of
    mass in the link's own frame [m]; ``MASS`` [kg]; ``INERTIA`` about the centre of mass
    [kg·m²]; ``ARMATURE`` reflected rotor inertia on the link's joint [kg·m²].

Coordinates (docs/theory.md §4.1): the link angles are absolute, counter-clockwise in
the *model frame* (x, y) with the stance foot at the origin,

    θ_root = JPHI_root + q_root,     θ_i = θ_parent(i) + JPHI_i + q_i,
    o_i = o_parent(i) + R(θ_parent(i)) (JX_i, JY_i),   c_i = o_i + R(θ_i) (CX_i, CY_i),

so ``q_root`` is the absolute angle of the root link and the other ``q_i`` are relative
joint angles. The model frame is the frame in which angles turn counter-clockwise; a walker
advances towards −x in it, and the world frame (x forward, y up) is its mirror image
(:func:`gaitcore.model.compass.seed_to_world`). Every kernel works in the model frame.

Signatures (stable; the simulator builds on them)::

    mass_matrix(parent, geom, q) -> float64[n, n]
    bias(parent, geom, gravity, q, dq) -> float64[n]              # h = C(q, q̇) q̇ + G(q)
    gravity_vector(parent, geom, gravity, q) -> float64[n]
    accelerations(parent, geom, gravity, B, q, dq, u) -> float64[n]   # M q̈ = B u − h
    point_state(parent, geom, q, dq, link, px, py) -> (x, y, vx, vy)
    stance_force(parent, geom, gravity, B, q, dq, u) -> (fx, fy)
    impact(parent, geom, swing_link, swing_px, swing_py, mirror, mirror_offset, q, dq)
        -> (q_plus float64[n], dq_plus float64[n], impulse float64[2],
            trailing_velocity float64[2])

Helpers with stable signatures too: ``frames(parent, geom, q) -> (θ[n], o[n, 2])``,
``energy(parent, geom, gravity, q, dq) -> (kinetic, potential)`` (stance foot at height 0),
``extended_mass_matrix(parent, geom, q) -> float64[n+2, n+2]`` (``[q; p]``, ``p`` the stance
foot in the model frame), ``relabel(parent, geom, mirror, mirror_offset, q, dq) -> (q⁺,
q̇⁺)``, ``cholesky_solve(a, b)`` and ``gauss_solve(a, b)``.

All kernels use numpy's floating-point error model: NaN, infinite or singular input gives
NaN or inf in the result, never an exception or a crash; callers check ``isfinite``.

``gravity`` is ``g`` [m/s²] (pointing along −y); ``B`` is ``float64[n, m]`` and ``u``
``float64[m]``. ``point_state`` gives the position and velocity of the point ``(px, py)``
of ``link``'s frame; ``stance_force`` the ground reaction on the stance foot,
``F = m_tot (c̈ + g ŷ)`` from the centre-of-mass acceleration under ``u``. ``impact`` is the
rigid, perfectly plastic strike of the swing foot (docs/theory.md §4.4, [WGC07 §3.4.2]):
post-impact *relabelled* ``q⁺, q̇⁺``, the impulse on the landing foot and the velocity of
the old stance foot just after impact (both model frame). ``mirror`` (``int64[n]``) and
``mirror_offset`` (``float64[n]``) relabel stance and swing: the body that was link ``i``
becomes link ``mirror[i]`` after the strike, ``θ⁺[mirror[i]] = θ⁻[i] + mirror_offset[i]``.

Each kernel has a pure-numpy twin in :mod:`gaitcore.model.rigid_body` (a different derivation:
Jacobians and Christoffel symbols there, recursions here) it is tested against.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

JX, JY, JPHI, CX, CY, MASS, INERTIA, ARMATURE = range(8)
#: Number of columns of ``geom``.
K = 8


@njit(cache=True, error_model="numpy")
def frames(parent, geom, q):
    """Absolute angles ``θ[n]`` and joint origins ``o[n, 2]`` (model frame)."""
    n = parent.shape[0]
    theta = np.empty(n)
    origin = np.zeros((n, 2))
    for i in range(n):
        p = parent[i]
        if p < 0:
            theta[i] = geom[i, JPHI] + q[i]
        else:
            c, s = math.cos(theta[p]), math.sin(theta[p])
            origin[i, 0] = origin[p, 0] + c * geom[i, JX] - s * geom[i, JY]
            origin[i, 1] = origin[p, 1] + s * geom[i, JX] + c * geom[i, JY]
            theta[i] = theta[p] + geom[i, JPHI] + q[i]
    return theta, origin


@njit(cache=True, error_model="numpy")
def _local_to_model(theta, origin, i, px, py):
    c, s = math.cos(theta[i]), math.sin(theta[i])
    return origin[i, 0] + c * px - s * py, origin[i, 1] + s * px + c * py


@njit(cache=True, error_model="numpy")
def _coms(parent, geom, theta, origin):
    n = parent.shape[0]
    com = np.empty((n, 2))
    for i in range(n):
        com[i, 0], com[i, 1] = _local_to_model(theta, origin, i, geom[i, CX], geom[i, CY])
    return com


@njit(cache=True, error_model="numpy")
def mass_matrix(parent, geom, q):
    """``M(q) = Σ_i m_i J_iᵀ J_i + I_i j_i j_iᵀ + diag(armature)``, float64[n, n].

    Column ``k`` of link ``i``'s COM Jacobian is ``ẑ × (c_i − o_k)`` for every joint ``k``
    on the path from the root to ``i`` (and zero elsewhere), so ``J_k · J_l`` is the dot
    product ``(c_i − o_k) · (c_i − o_l)``.
    """
    theta, origin = frames(parent, geom, q)
    return _mass_matrix(parent, geom, origin, _coms(parent, geom, theta, origin))


@njit(cache=True, error_model="numpy")
def _mass_matrix(parent, geom, origin, com):
    n = parent.shape[0]
    out = np.zeros((n, n))
    for i in range(n):
        m, inertia = geom[i, MASS], geom[i, INERTIA]
        k = i
        while k >= 0:
            dkx, dky = com[i, 0] - origin[k, 0], com[i, 1] - origin[k, 1]
            l = k
            while l >= 0:
                value = m * (dkx * (com[i, 0] - origin[l, 0]) + dky * (com[i, 1] - origin[l, 1]))
                out[k, l] += value + inertia
                if l != k:
                    out[l, k] += value + inertia
                l = parent[l]
            k = parent[k]
    for i in range(n):
        out[i, i] += geom[i, ARMATURE]
    return out


@njit(cache=True, error_model="numpy")
def gravity_vector(parent, geom, gravity, q):
    """``G(q) = ∂V/∂q``: ``G_k = g Σ_{i below k} m_i (c_i − o_k)_x``, float64[n]."""
    n = parent.shape[0]
    theta, origin = frames(parent, geom, q)
    com = _coms(parent, geom, theta, origin)
    out = np.zeros(n)
    for i in range(n):
        k = i
        while k >= 0:
            out[k] += gravity * geom[i, MASS] * (com[i, 0] - origin[k, 0])
            k = parent[k]
    return out


@njit(cache=True, error_model="numpy")
def _bias_accelerations(parent, dq, origin, com):
    """COM accelerations at ``q̈ = 0`` (the velocity-product terms ``J̇ q̇``), float64[n, 2]."""
    n = parent.shape[0]
    omega = np.empty(n)
    acc_o = np.zeros((n, 2))
    acc_c = np.empty((n, 2))
    for i in range(n):
        p = parent[i]
        if p < 0:
            omega[i] = dq[i]
        else:
            omega[i] = omega[p] + dq[i]
            w2 = omega[p] * omega[p]
            acc_o[i, 0] = acc_o[p, 0] - w2 * (origin[i, 0] - origin[p, 0])
            acc_o[i, 1] = acc_o[p, 1] - w2 * (origin[i, 1] - origin[p, 1])
        w2 = omega[i] * omega[i]
        acc_c[i, 0] = acc_o[i, 0] - w2 * (com[i, 0] - origin[i, 0])
        acc_c[i, 1] = acc_o[i, 1] - w2 * (com[i, 1] - origin[i, 1])
    return acc_c


@njit(cache=True, error_model="numpy")
def bias(parent, geom, gravity, q, dq):
    """``h(q, q̇) = C(q, q̇) q̇ + G(q) = Σ_i m_i J_iᵀ (J̇_i q̇) + G``, float64[n].

    Planar rigid bodies have no gyroscopic term, so only the COM accelerations at
    ``q̈ = 0`` (centripetal, by recursion from the root) and gravity enter.
    """
    theta, origin = frames(parent, geom, q)
    return _bias(parent, geom, gravity, dq, origin, _coms(parent, geom, theta, origin))


@njit(cache=True, error_model="numpy")
def _bias(parent, geom, gravity, dq, origin, com):
    n = parent.shape[0]
    acc = _bias_accelerations(parent, dq, origin, com)
    out = np.zeros(n)
    for i in range(n):
        m = geom[i, MASS]
        ax, ay = acc[i, 0], acc[i, 1] + gravity
        k = i
        while k >= 0:
            # J_k = ẑ × (c_i − o_k) = (−dy, dx)
            out[k] += m * (-(com[i, 1] - origin[k, 1]) * ax + (com[i, 0] - origin[k, 0]) * ay)
            k = parent[k]
    return out


@njit(cache=True, error_model="numpy")
def cholesky_solve(a, b):
    """Solve ``a x = b`` for symmetric positive definite ``a`` (n×n), ``b`` (n,)."""
    n = a.shape[0]
    low = np.zeros((n, n))
    for j in range(n):
        s = a[j, j]
        for k in range(j):
            s -= low[j, k] * low[j, k]
        if not s > 0.0:
            s = np.nan  # not positive definite: a NaN result the caller detects
        low[j, j] = math.sqrt(s)
        for i in range(j + 1, n):
            t = a[i, j]
            for k in range(j):
                t -= low[i, k] * low[j, k]
            low[i, j] = t / low[j, j]
    y = np.empty(n)
    for i in range(n):
        t = b[i]
        for k in range(i):
            t -= low[i, k] * y[k]
        y[i] = t / low[i, i]
    x = np.empty(n)
    for i in range(n - 1, -1, -1):
        t = y[i]
        for k in range(i + 1, n):
            t -= low[k, i] * x[k]
        x[i] = t / low[i, i]
    return x


@njit(cache=True, error_model="numpy")
def accelerations(parent, geom, gravity, B, q, dq, u):
    """``q̈ = M⁻¹ (B u − h)`` by Cholesky, float64[n]."""
    theta, origin = frames(parent, geom, q)
    com = _coms(parent, geom, theta, origin)
    return _accelerations(parent, geom, gravity, B, dq, u, origin, com)


@njit(cache=True, error_model="numpy")
def _accelerations(parent, geom, gravity, B, dq, u, origin, com):
    n = parent.shape[0]
    rhs = -_bias(parent, geom, gravity, dq, origin, com)
    for i in range(n):
        for j in range(B.shape[1]):
            rhs[i] += B[i, j] * u[j]
    return cholesky_solve(_mass_matrix(parent, geom, origin, com), rhs)


@njit(cache=True, error_model="numpy")
def energy(parent, geom, gravity, q, dq):
    """Kinetic ``½ q̇ᵀ M q̇`` and potential ``g Σ m_i y_i`` energy [J], stance foot at y = 0."""
    n = parent.shape[0]
    theta, origin = frames(parent, geom, q)
    com = _coms(parent, geom, theta, origin)
    m = _mass_matrix(parent, geom, origin, com)
    kinetic, potential = 0.0, 0.0
    for i in range(n):
        potential += gravity * geom[i, MASS] * com[i, 1]
        for j in range(n):
            kinetic += 0.5 * dq[i] * m[i, j] * dq[j]
    return kinetic, potential


@njit(cache=True, error_model="numpy")
def point_state(parent, geom, q, dq, link, px, py):
    """Position and velocity ``(x, y, vx, vy)`` of the point ``(px, py)`` of ``link``'s frame.

    ``v = Σ_{k on the path to link} q̇_k ẑ × (r − o_k)`` (model frame, stance foot fixed).
    """
    theta, origin = frames(parent, geom, q)
    x, y = _local_to_model(theta, origin, link, px, py)
    vx, vy = 0.0, 0.0
    k = link
    while k >= 0:
        vx -= dq[k] * (y - origin[k, 1])
        vy += dq[k] * (x - origin[k, 0])
        k = parent[k]
    return x, y, vx, vy


@njit(cache=True, error_model="numpy")
def stance_force(parent, geom, gravity, B, q, dq, u):
    """Ground reaction ``(fx, fy)`` on the stance foot: ``F = Σ m_i c̈_i + m_tot g ŷ`` [N]."""
    n = parent.shape[0]
    theta, origin = frames(parent, geom, q)
    com = _coms(parent, geom, theta, origin)
    ddq = _accelerations(parent, geom, gravity, B, dq, u, origin, com)
    acc = _bias_accelerations(parent, dq, origin, com)
    fx, fy = 0.0, 0.0
    for i in range(n):
        m = geom[i, MASS]
        ax, ay = acc[i, 0], acc[i, 1]
        k = i
        while k >= 0:
            ax -= ddq[k] * (com[i, 1] - origin[k, 1])
            ay += ddq[k] * (com[i, 0] - origin[k, 0])
            k = parent[k]
        fx += m * ax
        fy += m * (ay + gravity)
    return fx, fy


@njit(cache=True, error_model="numpy")
def gauss_solve(a, b):
    """Solve ``a x = b`` (any non-singular square ``a``) by partial pivoting; copies inputs."""
    a = a.copy()
    x = b.copy()
    n = a.shape[0]
    for j in range(n):
        piv = j
        for i in range(j + 1, n):
            if abs(a[i, j]) > abs(a[piv, j]):
                piv = i
        if piv != j:
            for k in range(n):
                a[j, k], a[piv, k] = a[piv, k], a[j, k]
            x[j], x[piv] = x[piv], x[j]
        for i in range(j + 1, n):
            f = a[i, j] / a[j, j]
            for k in range(j, n):
                a[i, k] -= f * a[j, k]
            x[i] -= f * x[j]
    for i in range(n - 1, -1, -1):
        t = x[i]
        for k in range(i + 1, n):
            t -= a[i, k] * x[k]
        x[i] = t / a[i, i]
    return x


@njit(cache=True, error_model="numpy")
def extended_mass_matrix(parent, geom, q):
    """``M_e`` for ``q_e = [q; p]``, ``p`` the stance foot (model frame), float64[n+2, n+2].

    ``M_e = [[M, Aᵀ], [A, m_tot I₂]]`` with ``A = Σ_i m_i J_i`` [WGC07 §3.4.2].
    """
    n = parent.shape[0]
    theta, origin = frames(parent, geom, q)
    com = _coms(parent, geom, theta, origin)
    out = np.zeros((n + 2, n + 2))
    out[:n, :n] = _mass_matrix(parent, geom, origin, com)
    for i in range(n):
        m = geom[i, MASS]
        out[n, n] += m
        out[n + 1, n + 1] += m
        k = i
        while k >= 0:
            out[n, k] -= m * (com[i, 1] - origin[k, 1])
            out[n + 1, k] += m * (com[i, 0] - origin[k, 0])
            k = parent[k]
    for k in range(n):
        out[k, n] = out[n, k]
        out[k, n + 1] = out[n + 1, k]
    return out


@njit(cache=True, error_model="numpy")
def relabel(parent, geom, mirror, mirror_offset, q, dq):
    """Swap stance and swing: ``θ⁺[mirror[i]] = θ⁻[i] + mirror_offset[i]``, ω alike.

    Returns ``(q⁺, q̇⁺)``; the new root's frame origin is the old swing foot.
    """
    n = parent.shape[0]
    theta, _ = frames(parent, geom, q)
    omega = np.empty(n)
    for i in range(n):
        omega[i] = dq[i] if parent[i] < 0 else omega[parent[i]] + dq[i]
    theta_new = np.empty(n)
    omega_new = np.empty(n)
    for i in range(n):
        theta_new[mirror[i]] = theta[i] + mirror_offset[i]
        omega_new[mirror[i]] = omega[i]
    q_new = np.empty(n)
    dq_new = np.empty(n)
    for i in range(n):
        p = parent[i]
        if p < 0:
            q_new[i] = theta_new[i] - geom[i, JPHI]
            dq_new[i] = omega_new[i]
        else:
            q_new[i] = theta_new[i] - theta_new[p] - geom[i, JPHI]
            dq_new[i] = omega_new[i] - omega_new[p]
    return q_new, dq_new


@njit(cache=True, error_model="numpy")
def impact(parent, geom, swing_link, swing_px, swing_py, mirror, mirror_offset, q, dq):
    """Plastic swing-foot strike in extended coordinates, then relabelling.

    Solves ``[[M_e, −J_eᵀ], [J_e, 0]] [q̇_e⁺; F] = [M_e q̇_e⁻; 0]`` with ``q̇_e⁻ = [q̇⁻; 0]``
    and ``J_e = [J_swing, I₂]`` (the landing foot stops dead) [WGC07 §3.4.2].
    """
    n = parent.shape[0]
    me = extended_mass_matrix(parent, geom, q)
    theta, origin = frames(parent, geom, q)
    x, y = _local_to_model(theta, origin, swing_link, swing_px, swing_py)
    size = n + 4
    kkt = np.zeros((size, size))
    kkt[: n + 2, : n + 2] = me
    k = swing_link
    while k >= 0:
        kkt[n + 2, k] = -(y - origin[k, 1])
        kkt[n + 3, k] = x - origin[k, 0]
        k = parent[k]
    kkt[n + 2, n] = 1.0
    kkt[n + 3, n + 1] = 1.0
    for r in range(2):
        for c in range(n + 2):
            kkt[c, n + 2 + r] = -kkt[n + 2 + r, c]
    rhs = np.zeros(size)
    for r in range(n + 2):
        for c in range(n):
            rhs[r] += me[r, c] * dq[c]
    sol = gauss_solve(kkt, rhs)
    q_new, dq_new = relabel(parent, geom, mirror, mirror_offset, q, sol[:n])
    impulse = sol[n + 2:].copy()
    trailing = sol[n: n + 2].copy()
    return q_new, dq_new, impulse, trailing


@njit(cache=True, error_model="numpy")
def stance_forces(parent, geom, gravity, B, q, dq, u):
    """:func:`stance_force` at each of ``N`` states: ``q, dq`` ``(N, n)``, ``u`` ``(N, m)``;
    returns ``float64[N, 2]`` (model frame)."""
    out = np.empty((q.shape[0], 2))
    for k in range(q.shape[0]):
        out[k, 0], out[k, 1] = stance_force(parent, geom, gravity, B, q[k], dq[k], u[k])
    return out
