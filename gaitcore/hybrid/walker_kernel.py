"""The simulator's walker, compiled: one flat array for the compass gait or any walker.

The compiled simulator reads its walker ``mp`` as one flat float array of one of two
kinds: the compass gait's constants (:func:`~gaitcore.hybrid.compass_kernel.compass_params`,
slot :data:`KIND` = :data:`COMPASS`), read by its closed forms, or a general
:class:`~gaitcore.model.walker.Walker` (:func:`walker_params`, slot :data:`KIND` =
:data:`GENERAL`, a read-only array): its link tree, the actuated joints, the swing-foot
and hip points and the mirror relabelling, read by the model kernels of
:mod:`gaitcore.model.kernels` (``accelerations``, ``point_state``, ``impact``).

The two kinds have distinct numba types (a writable array, a read-only one), so every
kernel taking a walker is compiled once per kind, and the functions here choose their
kind's code when numba compiles the caller (:func:`is_compass`, numba's ``overload``):
a compass walk's compiled code holds no general walker's branch or call, and runs the
closed forms exactly as before. Called from Python they dispatch at run time.

Slot ``LEG`` holds the walker's stretched leg (:func:`~gaitcore.hybrid.swing.leg_length`),
the length the guard's tolerances scale with.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit, types
from numba.extending import overload

from gaitcore.hybrid import compass_kernel as ck
from gaitcore.hybrid.compass_kernel import KIND, LEG
from gaitcore.model import kernels as mk
from gaitcore.model.walker import Walker

COMPASS, GENERAL = 0.0, 1.0
#: Slots of a general walker's array after the compass's: n, m, g, the swing foot's and
#: the hip's (link, x, y); then parent (n), geom (n × K), actuated (m), mirror (n),
#: mirror_offset (n).
N, M, GRAVITY, SW_LINK, SW_X, SW_Y, HIP_LINK, HIP_X, HIP_Y = range(KIND + 1, KIND + 10)
_HEAD = KIND + 10


def walker_params(walker: Walker) -> np.ndarray:
    """A walker as the compiled simulator's flat array, read-only (the general walker's
    numba type, see :func:`is_compass`)."""
    from gaitcore.hybrid.swing import leg_length

    d = walker.kernel_data()
    n, m = walker.n, len(d.actuated)
    head = np.zeros(_HEAD)
    head[KIND], head[LEG] = GENERAL, leg_length(walker)
    head[N], head[M], head[GRAVITY] = n, m, d.gravity
    head[SW_LINK], head[SW_X], head[SW_Y] = d.swing_link, d.swing_px, d.swing_py
    head[HIP_LINK], head[HIP_X], head[HIP_Y] = d.hip_link, d.hip_px, d.hip_py
    out = np.concatenate([head, d.parent.astype(float), d.geom.ravel(),
                          d.actuated.astype(float), d.mirror.astype(float), d.mirror_offset])
    out.flags.writeable = False
    return out


def is_compass(mp_type: object) -> bool:
    """Whether a walker argument's numba type is the compass gait's (a writable array;
    :func:`walker_params` hands out read-only ones)."""
    return isinstance(mp_type, types.Array) and mp_type.mutable


def check_kind(mp: np.ndarray) -> np.ndarray:
    """``mp`` itself, after checking that its numba type (writable or not) says the same
    kind as its :data:`KIND` slot: the compiled code chooses the closed forms or the link
    tree by the type alone (:func:`is_compass`), so a writable copy of a general walker's
    array would run the compass gait's code on it."""
    if (mp[KIND] == COMPASS) != mp.flags.writeable:
        raise ValueError("a compiled walker's array must be writable exactly when it is the "
                         "compass gait's (compass_params); use walker_params for a Walker")
    return mp


def motors(mp) -> int:
    """Number of motors."""
    return 1 if mp[KIND] == COMPASS else int(mp[M])


@overload(motors, inline="always")
def _motors(mp):
    if is_compass(mp):
        return lambda mp: 1
    return lambda mp: int(mp[M])


@njit(cache=True, error_model="numpy")
def links(mp):
    """``(parent int64[n], geom float64[n, K], actuated int64[m], B float64[n, m])``."""
    n, m = int(mp[N]), int(mp[M])
    o = _HEAD
    parent = mp[o:o + n].astype(np.int64)
    o += n
    geom = mp[o:o + n * mk.K].reshape((n, mk.K))
    o += n * mk.K
    act = mp[o:o + m].astype(np.int64)
    bmat = np.zeros((n, m))
    for j in range(m):
        bmat[act[j], j] = 1.0
    return parent, geom, act, bmat


@njit(cache=True, error_model="numpy")
def _mirror(mp):
    n, m = int(mp[N]), int(mp[M])
    o = _HEAD + n + n * mk.K + m
    return mp[o:o + n].astype(np.int64), mp[o + n:o + 2 * n]


@njit(cache=True, error_model="numpy")
def _point(mp, fx0: float, fy0: float, x, link: int, px: float, py: float):
    n = int(mp[N])
    parent, geom, _act, _b = links(mp)
    mx, my, vx, vy = mk.point_state(parent, geom, x[:n], x[n:], link, px, py)
    return fx0 - mx, fy0 + my, -vx, vy  # the model frame mirrored (seed_to_world)


@njit(cache=True, inline="always", error_model="numpy")
def _general_swing_foot(mp, fx0: float, fy0: float, x) -> tuple[float, float, float, float]:
    return _point(mp, fx0, fy0, x, int(mp[SW_LINK]), mp[SW_X], mp[SW_Y])


def swing_foot(mp, fx0: float, fy0: float, x) -> tuple[float, float, float, float]:
    """World position and velocity ``(x, y, vx, vy)`` of the swing foot."""
    if mp[KIND] == COMPASS:
        return ck.swing_foot(mp, fx0, fy0, x)
    return _general_swing_foot(mp, fx0, fy0, x)


@overload(swing_foot, inline="always")
def _swing_foot(mp, fx0, fy0, x):
    if is_compass(mp):
        return lambda mp, fx0, fy0, x: ck.swing_foot(mp, fx0, fy0, x)
    return lambda mp, fx0, fy0, x: _general_swing_foot(mp, fx0, fy0, x)


@njit(cache=True, inline="always", error_model="numpy")
def _general_hip(mp, fx0: float, fy0: float, x) -> tuple[float, float]:
    hx, hy, _vx, _vy = _point(mp, fx0, fy0, x, int(mp[HIP_LINK]), mp[HIP_X], mp[HIP_Y])
    return hx, hy


def hip(mp, fx0: float, fy0: float, x) -> tuple[float, float]:
    """World position of the hip."""
    if mp[KIND] == COMPASS:
        return ck.hip(mp, fx0, fy0, x)
    return _general_hip(mp, fx0, fy0, x)


@overload(hip, inline="always")
def _hip(mp, fx0, fy0, x):
    if is_compass(mp):
        return lambda mp, fx0, fy0, x: ck.hip(mp, fx0, fy0, x)
    return lambda mp, fx0, fy0, x: _general_hip(mp, fx0, fy0, x)


@njit(cache=True, error_model="numpy")
def accelerations(mp, x, u):
    """``q̈ = M⁻¹ (B u − h)`` of a general walker at state ``x`` under torques ``u``."""
    n = int(mp[N])
    parent, geom, _act, bmat = links(mp)
    return mk.accelerations(parent, geom, mp[GRAVITY], bmat, x[:n], x[n:], u)


@njit(cache=True, error_model="numpy")
def _general_impact(mp, x, nx: float, ny: float, tx: float, ty: float, out) -> bool:
    n = int(mp[N])
    parent, geom, _act, _b = links(mp)
    mirror, offset = _mirror(mp)
    q_new, dq_new, imp, trail = mk.impact(parent, geom, int(mp[SW_LINK]), mp[SW_X],
                                          mp[SW_Y], mirror, offset, x[:n], x[n:])
    out[:n], out[n:2 * n] = q_new, dq_new
    ix, iy, vx, vy = -imp[0], imp[1], -trail[0], trail[1]  # world frame
    out[2 * n], out[2 * n + 1], out[2 * n + 2], out[2 * n + 3] = ix, iy, vx, vy
    scale = max(1e-12, math.hypot(ix, iy))
    pushes = ix * nx + iy * ny > 1e-12 * scale
    lifts = vx * tx + vy * ty >= -1e-12 * max(1.0, math.hypot(vx, vy))
    finite = math.isfinite(scale)
    for i in range(2 * n):
        finite = finite and math.isfinite(out[i])
    return pushes and lifts and finite


@njit(cache=True, error_model="numpy")
def _compass_impact(mp, x, nx: float, ny: float, tx: float, ty: float, out) -> bool:
    return ck.impact(mp, x[:2], x[2:], nx, ny, tx, ty, out)


def impact(mp, x, nx: float, ny: float, tx: float, ty: float, out) -> bool:
    """The foot strike at pre-impact state ``x``: ``out = [q⁺ (n), q̇⁺ (n), impulse (2),
    trailing-foot velocity (2)]`` (world frame), and whether it is valid (the ground
    pushes the landing foot along ``(nx, ny)``, the trailing foot leaves the ground of
    normal ``(tx, ty)``), as :func:`gaitcore.hybrid.impact.impact_map` decides."""
    if mp[KIND] == COMPASS:
        return _compass_impact(mp, x, nx, ny, tx, ty, out)
    return _general_impact(mp, x, nx, ny, tx, ty, out)


@overload(impact)
def _impact(mp, x, nx, ny, tx, ty, out):
    if is_compass(mp):
        return lambda mp, x, nx, ny, tx, ty, out: _compass_impact(mp, x, nx, ny, tx, ty, out)
    return lambda mp, x, nx, ny, tx, ty, out: _general_impact(mp, x, nx, ny, tx, ty, out)
