"""A compiled DOP853 integrator with dense output, and Brent's root finder on it.

Dormand & Prince's explicit Runge–Kutta pair of order 8(5,3) [HNW93 §II.10], with the
step-size control, initial step and 7th-order dense output of scipy's ``DOP853`` (its
Butcher tableau is read from scipy). Why DOP853: it is the method the interpreted engine
has always used at the simulator's tight tolerances (rtol 1e-10 … 1e-12), and with the
same tableau and step control both engines take the same steps, so the compiled engine
reproduces every published figure the interpreted one was tested against (a test holds
them together to 1e-8; they agree to ~1e-14 on ordinary walks).

The right-hand side is the swing field of :func:`field`: ``ẋ = (q̇, q̈(q, q̇, u))`` with
the torque ``u`` of the compiled controller; ``mp`` and ``cf`` are the walker's and the
controller's arrays (:mod:`gaitcore.hybrid.walker_kernel`), ``row`` the controller's
constraint for this step.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit
from numba.extending import overload
from scipy.integrate._ivp import dop853_coefficients as _dop

from gaitcore.hybrid import walker_kernel as wk
from gaitcore.hybrid.compass_kernel import accelerations
from gaitcore.hybrid.controllers import _HEAD as _CF_HEAD
from gaitcore.hybrid.controllers import HZD, general_torques, hzd_row, is_passive, torque
from gaitcore.vhc.hzd_kernel import decoupled

N_STAGES = _dop.N_STAGES  # 12
N_EXTENDED = _dop.N_STAGES_EXTENDED  # 16
N_POWER = _dop.INTERPOLATOR_POWER  # 7
_A = np.ascontiguousarray(_dop.A)
_B = np.ascontiguousarray(_dop.B)
_C = np.ascontiguousarray(_dop.C)
_E3 = np.ascontiguousarray(_dop.E3)
_E5 = np.ascontiguousarray(_dop.E5)
_D = np.ascontiguousarray(_dop.D)
SAFETY, MIN_FACTOR, MAX_FACTOR = 0.9, 0.2, 10.0
_EXPONENT = -1.0 / 8.0
EPS = float(np.finfo(float).eps)


@njit(cache=True, error_model="numpy")
def _hzd_field(mp, cf, row: int, x, out) -> None:
    """The swing field under the HZD law: ``M`` and ``h`` once, and the law's own
    ``[M⁻¹h, M⁻¹B]`` for ``q̈ = M⁻¹B u − M⁻¹h``."""
    n, m = int(mp[wk.N]), int(mp[wk.M])
    parent, geom, act, _b = wk.links(mp)
    q, dq = x[:n], x[n:]
    _theta, origin = wk.mk.frames(parent, geom, q)
    com = wk.mk._coms(parent, geom, _theta, origin)
    mass = wk.mk._mass_matrix(parent, geom, origin, com)
    hb = wk.mk._bias(parent, geom, mp[wk.GRAVITY], dq, origin, com)
    h0, c, a, d1, d2, linear, tp, tm = hzd_row(mp, cf, row)
    u, sol = decoupled(mass, hb, act, h0, c, a, d1, d2, linear, tp, tm, cf[4], cf[5],
                       cf[_CF_HEAD:_CF_HEAD + m], q, dq)
    for i in range(n):
        acc = -sol[i, 0]
        for j in range(m):
            acc += sol[i, j + 1] * u[j]
        out[i], out[n + i] = x[n + i], acc


@njit(cache=True, error_model="numpy")
def _general_field(mp, cf, row: int, x, out) -> None:
    if cf[0] == HZD:
        _hzd_field(mp, cf, row, x, out)
        return
    n = int(mp[wk.N])
    parent, geom, act, bmat = wk.links(mp)
    u = np.empty(act.size)
    general_torques(mp, cf, row, x, parent, geom, act, u)
    acc = wk.mk.accelerations(parent, geom, mp[wk.GRAVITY], bmat, x[:n], x[n:], u)
    for i in range(n):
        out[i], out[n + i] = x[n + i], acc[i]


@njit(cache=True, inline="always", error_model="numpy")
def _compass_field(mp, cf, row: int, t: float, x, out) -> None:
    u = torque(mp, cf, row, x)
    a1, a2 = accelerations(mp, x[0], x[1], x[2], x[3], u)
    out[0], out[1], out[2], out[3] = x[2], x[3], a1, a2


@njit(cache=True, inline="always", error_model="numpy")
def _passive_field(mp, x, out) -> None:
    """The compass gait's field under no torque: straight-line code (see
    :func:`~gaitcore.hybrid.controllers.is_passive`), the numbers of ``_compass_field``
    with ``u = 0``."""
    a1, a2 = accelerations(mp, x[0], x[1], x[2], x[3], 0.0)
    out[0], out[1], out[2], out[3] = x[2], x[3], a1, a2


def field(mp, cf, row: int, t: float, x, out) -> None:
    """``ẋ`` of the swing phase into ``out``; ``row`` selects the constraint. The compass
    gait by its closed form, any other walker by the model kernels (chosen by the
    walker's kind when numba compiles the caller, :mod:`gaitcore.hybrid.walker_kernel`)."""
    if mp[wk.KIND] == wk.COMPASS:
        _compass_field(mp, cf, row, t, x, out)
    else:
        _general_field(mp, cf, row, x, out)


@overload(field, inline="always")
def _field(mp, cf, row, t, x, out):
    if wk.is_compass(mp) and is_passive(cf):
        return lambda mp, cf, row, t, x, out: _passive_field(mp, x, out)
    if wk.is_compass(mp):
        return lambda mp, cf, row, t, x, out: _compass_field(mp, cf, row, t, x, out)
    return lambda mp, cf, row, t, x, out: _general_field(mp, cf, row, x, out)


@njit(cache=True, error_model="numpy")
def _rms(v) -> float:
    s = 0.0
    for i in range(v.size):
        s += v[i] * v[i]
    return math.sqrt(s / v.size)


@njit(cache=True, error_model="numpy")
def initial_step(mp, cf, row: int, t0: float, y0, f0, t_bound: float, rtol: float,
                 atol: float) -> float:
    """The initial step of [HNW93 §II.4] (scipy's ``select_initial_step``, order 7)."""
    interval = abs(t_bound - t0)
    if interval == 0.0:
        return 0.0
    scale = atol + np.abs(y0) * rtol
    d0, d1 = _rms(y0 / scale), _rms(f0 / scale)
    h0 = 1e-6 if (d0 < 1e-5 or d1 < 1e-5) else 0.01 * d0 / d1
    h0 = min(h0, interval)
    f1 = np.empty_like(y0)
    field(mp, cf, row, t0 + h0, y0 + h0 * f0, f1)
    d2 = _rms((f1 - f0) / scale) / h0
    if d1 <= 1e-15 and d2 <= 1e-15:
        h1 = max(1e-6, h0 * 1e-3)
    else:
        h1 = (0.01 / max(d1, d2)) ** (1.0 / 8.0)
    return min(100.0 * h0, h1, interval)


@njit(cache=True, error_model="numpy")
def _stages(mp, cf, row: int, t: float, y, h: float, K, first: int, last: int, ys) -> None:
    """Stages ``first … last−1`` into the rows of ``K`` (``ys``: workspace of ``y``'s size)."""
    n = y.size
    for s in range(first, last):
        for i in range(n):
            acc = 0.0
            for j in range(s):
                acc += K[j, i] * _A[s, j]
            ys[i] = y[i] + acc * h
        field(mp, cf, row, t + _C[s] * h, ys, K[s])


@njit(cache=True, error_model="numpy")
def _error_norm(K, h: float, scale) -> float:
    n = scale.size
    e5 = e3 = 0.0
    for i in range(n):
        a5 = a3 = 0.0
        for j in range(N_STAGES + 1):
            a5 += K[j, i] * _E5[j]
            a3 += K[j, i] * _E3[j]
        a5, a3 = a5 / scale[i], a3 / scale[i]
        e5 += a5 * a5
        e3 += a3 * a3
    if e5 == 0.0 and e3 == 0.0:
        return 0.0
    return abs(h) * e5 / math.sqrt((e5 + 0.01 * e3) * n)


@njit(cache=True, error_model="numpy")
def step(mp, cf, row: int, t: float, y, f, h_abs: float, t_bound: float, rtol: float,
         atol: float, K, y_new, work):
    """One accepted step from ``(t, y)`` with ``f = ẏ``; ``y_new`` and ``K`` are filled
    (``K[N_STAGES]`` is ``ẏ`` at the new point). Returns ``(ok, t_new, h_next)``;
    ``ok`` is False when the step would fall below ten times the spacing of floats at
    ``t`` (scipy's "required step size is less than spacing between numbers").
    ``work``: a ``2 × n`` workspace (the step allocates nothing)."""
    n = y.size
    min_step = 10.0 * abs(np.nextafter(t, np.inf) - t)
    if h_abs < min_step:
        h_abs = min_step
    rejected = False
    scale, ys = work[0], work[1]
    while True:
        if not h_abs >= min_step:  # also catches NaN
            return False, t, h_abs
        t_new = min(t + h_abs, t_bound)
        h = t_new - t
        h_abs = abs(h)
        for i in range(n):
            K[0, i] = f[i]
        _stages(mp, cf, row, t, y, h, K, 1, N_STAGES, ys)
        for i in range(n):
            acc = 0.0
            for j in range(N_STAGES):
                acc += K[j, i] * _B[j]
            y_new[i] = y[i] + h * acc
        field(mp, cf, row, t + h, y_new, K[N_STAGES])
        for i in range(n):
            scale[i] = atol + max(abs(y[i]), abs(y_new[i])) * rtol
        err = _error_norm(K, h, scale)
        if err < 1.0:
            factor = MAX_FACTOR if err == 0.0 else min(MAX_FACTOR, SAFETY * err ** _EXPONENT)
            if rejected:
                factor = min(1.0, factor)
            return True, t_new, h_abs * factor
        shrink = SAFETY * err ** _EXPONENT
        h_abs *= shrink if shrink > MIN_FACTOR else MIN_FACTOR  # NaN → MIN_FACTOR
        rejected = True


@njit(cache=True, error_model="numpy")
def dense(mp, cf, row: int, t_old: float, y_old, y_new, h: float, K, F, work) -> None:
    """The 7th-order interpolant of the last step into ``F`` (``N_POWER × n``)."""
    _stages(mp, cf, row, t_old, y_old, h, K, N_STAGES + 1, N_EXTENDED, work[1])
    n = y_old.size
    for i in range(n):
        delta = y_new[i] - y_old[i]
        f_old, f_new = K[0, i], K[N_STAGES, i]
        F[0, i] = delta
        F[1, i] = h * f_old - delta
        F[2, i] = 2.0 * delta - h * (f_new + f_old)
        for r in range(N_POWER - 3):
            acc = 0.0
            for j in range(N_EXTENDED):
                acc += _D[r, j] * K[j, i]
            F[3 + r, i] = h * acc


@njit(cache=True, error_model="numpy")
def evaluate(F, y_old, t_old: float, h: float, t: float, out) -> None:
    """The interpolant at ``t`` into ``out``."""
    s = (t - t_old) / h
    n = y_old.size
    for i in range(n):
        v = 0.0
        for k in range(N_POWER):
            v += F[N_POWER - 1 - k, i]
            v *= s if k % 2 == 0 else 1.0 - s
        out[i] = v + y_old[i]
