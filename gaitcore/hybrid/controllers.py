"""Controllers as data, for the compiled simulator: passive, VHC, HZD, joint PD.

A Python callable ``u(t, q, dq)`` runs only in the interpreted simulator. The compiled
one evaluates these laws from arrays (:func:`controller_arrays`):

- passive: ``u = 0``;
- :class:`~gaitcore.vhc.controller.ConstraintController` (compass gait): feedback
  linearisation of ``y = q2 − φ(q1)`` [WGC07 §5.1] with its gains, torque saturation and
  one constraint per step (linear or Bézier, in Horner form), formula for formula as its
  ``__call__``;
- :class:`~gaitcore.vhc.hzd_controller.HZDController` (any walker): feedback
  linearisation of ``y = H₀ q − h_d(c q)`` (docs/theory.md §13.5) by
  :func:`~gaitcore.vhc.hzd_kernel.hzd_torque`, the controller's own kernel, with its
  saturation and one constraint per step;
- :class:`JointPD`: ``u = k_p (q_ref − q_j) − k_d q̇_j`` on the actuated joints, saturated.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numba import njit, types
from numba.extending import overload

from gaitcore.hybrid import walker_kernel as wk
from gaitcore.hybrid.compass_kernel import accelerations
from gaitcore.model.walker import Walker
from gaitcore.vhc.constraints import BezierConstraint, LinearConstraint
from gaitcore.vhc.controller import ConstraintController
from gaitcore.vhc.hzd_controller import HZDController
from gaitcore.vhc.hzd_kernel import hzd_torque

#: Laws: the compass's three, then a general walker's PD (one gain set per motor) and HZD.
PASSIVE, VHC, PD, PD_N, HZD = range(5)
#: Head of an HZD constraint row: linear, θ⁺, θ⁻, then the column counts of the Bézier
#: coefficients and of their first and second differences.
_HZD_ROW = 6
#: Length of the array's head, and where a constraint row's power coefficients start.
_HEAD, _ROW = 9, 7


def _numbers(value: object) -> tuple[float, ...] | None:
    """A number or a non-empty sequence of numbers as a tuple; None if anything is not
    a finite number."""
    items = value if isinstance(value, (list, tuple, np.ndarray)) else (value,)
    if len(items) == 0 or not all(
            not isinstance(v, bool) and isinstance(v, (int, float, np.floating, np.integer))
            and math.isfinite(v) for v in items):
        return None
    return tuple(float(v) for v in items)


@dataclass(frozen=True)
class JointPD:
    """A PD law on the actuated joints: ``u_j = k_p,j (target_j − q_j) − k_d,j q̇_j``, each
    saturated at ``u_max,j``.

    For the compass gait (numbers) it acts on the hip joint ``q2`` and returns one torque,
    as it always has. For a :class:`~gaitcore.model.walker.Walker` with ``m`` motors the
    simulator applies it to the walker's actuated joints, motor ``j`` on joint
    ``actuated[j]``; each attribute is then a number (the same for every motor) or ``m``
    numbers. Called directly with vector attributes it acts on ``q[1] … q[m]`` (the
    actuated joints of every shipped walker).

    Attributes:
        target: joint angle(s) to hold [rad] (``−π`` holds the compass's legs together).
        kp: [N·m/rad], ≥ 0; kd: [N·m·s/rad], ≥ 0.
        u_max: torque limit(s) [N·m], > 0, or None.
    """

    target: float | tuple[float, ...]
    kp: float | tuple[float, ...] = 50.0
    kd: float | tuple[float, ...] = 5.0
    u_max: float | tuple[float, ...] | None = None

    def __post_init__(self) -> None:
        values = {}
        for name in ("target", "kp", "kd"):
            values[name] = _numbers(getattr(self, name))
            if values[name] is None:
                raise ValueError(f"{name} must be a finite number (or a sequence of them), "
                                 f"got {getattr(self, name)!r}")
        if min(values["kp"] or ()) < 0.0 or min(values["kd"] or ()) < 0.0:
            raise ValueError(f"kp and kd must be ≥ 0, got {self.kp}, {self.kd}")
        if self.u_max is not None:
            values["u_max"] = _numbers(self.u_max)
            if values["u_max"] is None or min(values["u_max"]) <= 0.0:
                raise ValueError(f"u_max must be a finite number > 0 (or a sequence of them) "
                                 f"or None, got {self.u_max!r}")
        sizes = {len(v) for v in values.values() if v is not None}
        if len(sizes - {1}) > 1:
            raise ValueError(f"target, kp, kd and u_max must be numbers or sequences of one "
                             f"length, got lengths {sorted(sizes)}")
        for name in ("target", "kp", "kd", "u_max"):  # hashable, read-only
            v = getattr(self, name)
            if isinstance(v, (list, np.ndarray)):
                object.__setattr__(self, name, tuple(float(x) for x in v))

    @property
    def size(self) -> int:
        """Number of motors the attributes name (1 when all are numbers)."""
        return max(len(_numbers(getattr(self, n)) or ()) for n in
                   ("target", "kp", "kd", "u_max"))

    @property
    def scalar(self) -> bool:
        return not any(isinstance(getattr(self, n), tuple)
                       for n in ("target", "kp", "kd", "u_max"))

    def check_size(self, m: int) -> None:
        """ValueError unless the law fits ``m`` motors."""
        if self.size not in (1, m):
            raise ValueError(f"JointPD has {self.size} targets/gains, the walker {m} motors")

    def arrays(self, m: int) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """``(target, kp, kd, u_max)``, each ``float64[m]`` (``inf``: no limit)."""
        self.check_size(m)
        u = math.inf if self.u_max is None else self.u_max
        # mypy types a tuple of a generator as tuple[ndarray, ...], not as the four-tuple
        return tuple(np.broadcast_to(np.asarray(v, dtype=float), (m,)).copy()
                     for v in (self.target, self.kp, self.kd, u))  # type: ignore[return-value]

    def torques(self, q: np.ndarray, dq: np.ndarray, joints: tuple[int, ...]) -> np.ndarray:
        """The motors' torques [N·m], motor ``j`` on joint ``joints[j]``."""
        target, kp, kd, u_max = self.arrays(len(joints))
        idx = np.asarray(joints, dtype=int)
        u = kp * (target - np.asarray(q, dtype=float)[idx]) - kd * np.asarray(dq, float)[idx]
        return np.minimum(u_max, np.maximum(-u_max, u))

    def __call__(self, t: float, q: np.ndarray, dq: np.ndarray) -> float | np.ndarray:
        if not self.scalar:
            return self.torques(q, dq, tuple(range(1, self.size + 1)))
        u = self.kp * (self.target - float(q[1])) - self.kd * float(dq[1])  # type: ignore[operator]  # scalar gains here (self.scalar)
        if self.u_max is not None:
            u = min(self.u_max, max(-self.u_max, u))  # type: ignore[operator]  # scalar here
        return u


def _constraint_row(c: LinearConstraint | BezierConstraint, width: int) -> np.ndarray:
    row = np.zeros(width)
    row[1], row[2] = c.theta0, c.thetaf
    if isinstance(c, LinearConstraint):
        row[5], row[6] = c.slope, c.offset
        return row
    power = np.asarray(c._power)
    row[0], row[3], row[4] = 1.0, c.coefficients[-1], power.size
    row[_ROW:_ROW + power.size] = power
    return row


def is_compiled_controller(controller: object) -> bool:
    """True for the laws the compiled simulator evaluates itself."""
    return controller is None or type(controller) in (JointPD, ConstraintController,
                                                      HZDController)


def _hzd_row(arrays: tuple, width: int) -> np.ndarray:
    h0, c, a, d1, d2, linear, theta_plus, theta_minus = arrays
    parts = [h0.ravel(), c, a.ravel(), d1.ravel(), d2.ravel()]
    head = [float(linear), theta_plus, theta_minus, a.shape[1], d1.shape[1], d2.shape[1]]
    row = np.zeros(width)
    body = np.concatenate([np.array(head), *parts])
    row[:body.size] = body
    return row


def general_controller_arrays(walker: Walker, controller: object) -> np.ndarray:
    """A passive, PD or HZD law of a general walker as one flat array: the head of
    :func:`controller_arrays` (kind PASSIVE, PD_N or HZD), then for PD_N ``target, kp,
    kd, u_max`` (``m`` each), for HZD ``u_max`` (``m``) and one row per constraint
    (:data:`_HZD_ROW` numbers, ``H₀``, ``c``, the Bézier coefficients and their scaled
    first and second differences, as the controller hands them to ``hzd_torque``)."""
    m = len(walker.actuated)
    head = np.zeros(_HEAD)
    if controller is None:
        return head
    if type(controller) is JointPD:
        head[0] = PD_N
        return np.concatenate([head, *controller.arrays(m)])
    if type(controller) is HZDController:
        rows = controller._arrays
        width = max(_HZD_ROW + sum(np.size(p) for p in r[:5]) for r in rows)
        head[:4] = (HZD, len(rows), 0.0, controller.index)
        head[4], head[5], head[8] = controller.kp, controller.kd, width
        return np.concatenate([head, controller.u_max, *[_hzd_row(r, width) for r in rows]])
    raise ValueError(f"no compiled law for {type(controller).__name__} on a general walker")


def controller_arrays(controller: object) -> np.ndarray:
    """A passive, VHC or PD law as one flat array.

    ``[kind, constraints, cycle, current index, kp, kd, u_max, target, row width,
    rows…]``, one row per constraint: kind (0 linear, 1 Bézier), θ0, θf, last Bézier
    coefficient, number of power coefficients, slope, offset, the power coefficients.
    One flat array: the law runs in the integrator's inner loop (see ``terrain_arrays``).
    """
    head = np.zeros(_HEAD)
    rows = np.zeros(0)
    if controller is None:
        head[0] = PASSIVE
    elif type(controller) is JointPD:
        head[0], head[4], head[5] = PD, controller.kp, controller.kd
        head[6] = math.inf if controller.u_max is None else controller.u_max
        head[7] = controller.target
    elif type(controller) is ConstraintController:
        width = _ROW + max(2, *(len(getattr(c, "_power", ())) for c in controller.constraints))
        rows = np.concatenate([_constraint_row(c, width) for c in controller.constraints])
        head[:4] = (VHC, len(controller.constraints), int(controller.cycle), controller.index)
        head[4], head[5] = controller.kp, controller.kd
        head[6] = math.inf if controller.u_max is None else controller.u_max
        head[8] = width
    else:
        raise ValueError(f"no compiled law for {type(controller).__name__}")
    out = np.concatenate([head, rows])
    if controller is None:
        out.flags.writeable = False  # the passive law's own numba type (is_passive)
    return out


def is_passive(cf_type: object) -> bool:
    """Whether a compass controller argument's numba type is the passive law's (a
    read-only array: :func:`controller_arrays` hands out only that one read-only).

    The compass gait's field runs in the integrator's innermost loop; compiled for the
    passive law apart, it is the closed form alone, with no branch on the law and no call
    to the constraint law, which numba would otherwise surround with reference counts
    of every array it touches (atomic operations it cannot prune across a call that may
    fail), twice the cost of the closed form itself."""
    return isinstance(cf_type, types.Array) and not cf_type.mutable


@njit(cache=True, inline="always", error_model="numpy")
def _evaluate(cf, off: int, theta: float) -> tuple[float, float, float]:
    """``(φ, φ', φ'')`` of the constraint row at ``cf[off:]`` (the constraints' own
    ``evaluate``)."""
    if cf[off] == 0.0:
        return cf[off + 5] * theta + cf[off + 6], cf[off + 5], 0.0
    span = cf[off + 2] - cf[off + 1]
    t = (theta - cf[off + 1]) / span
    if t < 0.0:
        return cf[off + _ROW], 0.0, 0.0
    if t > 1.0:
        return cf[off + 3], 0.0, 0.0
    v = d1 = d2 = 0.0
    for k in range(int(cf[off + 4]) - 1, -1, -1):
        d2 = d2 * t + 2.0 * d1
        d1 = d1 * t + v
        v = v * t + cf[off + _ROW + k]
    return v, d1 / span, d2 / (span * span)


@njit(cache=True, inline="always", error_model="numpy")
def constraint_index(cf, step: int) -> int:
    """Row of the constraint of step ``step`` (the sequence's last, or cycled)."""
    n = int(cf[1])
    if n == 0:
        return 0
    if cf[2] != 0.0:
        return step % n
    return min(step, n - 1)


@njit(cache=True, inline="always", error_model="numpy")
def _saturate(u: float, u_max: float) -> float:
    return min(u_max, max(-u_max, u))


@njit(cache=True, error_model="numpy")
def _vhc(mp, cf, row: int, x) -> float:
    q1, q2, dq1, dq2 = x[0], x[1], x[2], x[3]
    phi, dphi, ddphi = _evaluate(cf, _HEAD + row * int(cf[8]), q1)
    y, dy = q2 - phi, dq2 - dphi * dq1
    a1, a2 = accelerations(mp, q1, q2, dq1, dq2, 0.0)
    b1, b2 = accelerations(mp, q1, q2, dq1, dq2, 1.0)
    b1, b2 = b1 - a1, b2 - a2  # q̈ is affine in u: b = M⁻¹ B
    gain = b2 - dphi * b1
    if gain == 0.0:
        u = 0.0  # singular constraint: no torque can steer y
    else:
        v = -cf[4] * y - cf[5] * dy
        u = (v + ddphi * dq1 * dq1 - (a2 - dphi * a1)) / gain
    return _saturate(u, cf[6])


@njit(cache=True, inline="always", error_model="numpy")
def _law_torque(mp, cf, row: int, x) -> float:
    kind = cf[0]
    if kind == PASSIVE:
        return 0.0
    if kind == PD:
        return _saturate(cf[4] * (cf[7] - x[1]) - cf[5] * x[3], cf[6])
    return _vhc(mp, cf, row, x)


def torque(mp, cf, row: int, x) -> float:
    """Hip torque [N·m] of the law ``cf`` at state ``x``; ``row`` is the VHC constraint
    (the passive law's constant 0 when numba compiles the caller for it, :func:`is_passive`)."""
    return _law_torque(mp, cf, row, x)


@overload(torque, inline="always")
def _torque(mp, cf, row, x):
    if is_passive(cf):
        return lambda mp, cf, row, x: 0.0
    return lambda mp, cf, row, x: _law_torque(mp, cf, row, x)


@njit(cache=True, error_model="numpy")
def hzd_row(mp, cf, row: int):
    """``(H₀, c, a, d1, d2, linear, θ⁺, θ⁻)`` of constraint ``row`` (views into ``cf``)."""
    n, m = int(mp[wk.N]), int(mp[wk.M])
    o = _HEAD + m + row * int(cf[8])
    na, n1, n2 = int(cf[o + 3]), int(cf[o + 4]), int(cf[o + 5])
    o += _HZD_ROW
    h0 = cf[o:o + m * n].reshape((m, n))
    o += m * n
    c = cf[o:o + n]
    o += n
    a = cf[o:o + m * na].reshape((m, na))
    o += m * na
    d1 = cf[o:o + m * n1].reshape((m, n1))
    o += m * n1
    d2 = cf[o:o + m * n2].reshape((m, n2))
    r = _HEAD + m + row * int(cf[8])
    return h0, c, a, d1, d2, cf[r] != 0.0, cf[r + 1], cf[r + 2]


@njit(cache=True, error_model="numpy")
def _hzd(mp, cf, row: int, x, parent, geom, act, out) -> None:
    n, m = int(mp[wk.N]), int(mp[wk.M])
    h0, c, a, d1, d2, linear, tp, tm = hzd_row(mp, cf, row)
    u = hzd_torque(parent, geom, mp[wk.GRAVITY], act, h0, c, a, d1, d2, linear, tp, tm,
                   cf[4], cf[5], cf[_HEAD:_HEAD + m], x[:n], x[n:])
    out[:m] = u


@njit(cache=True, error_model="numpy")
def general_torques(mp, cf, row: int, x, parent, geom, act, out) -> None:
    """The ``m`` torques [N·m] of a general walker's law ``cf`` at ``x`` into ``out``."""
    m, n = act.size, int(mp[wk.N])
    kind = cf[0]
    if kind == PASSIVE:
        out[:m] = 0.0
    elif kind == PD_N:
        for j in range(m):
            k = act[j]
            u = cf[_HEAD + m + j] * (cf[_HEAD + j] - x[k]) - cf[_HEAD + 2 * m + j] * x[n + k]
            out[j] = _saturate(u, cf[_HEAD + 3 * m + j])
    else:
        _hzd(mp, cf, row, x, parent, geom, act, out)


@njit(cache=True, error_model="numpy")
def _compass_torques(mp, cf, row: int, x, out) -> None:
    out[0] = torque(mp, cf, row, x)


@njit(cache=True, error_model="numpy")
def _general_torques(mp, cf, row: int, x, out) -> None:
    parent, geom, act, _b = wk.links(mp)
    general_torques(mp, cf, row, x, parent, geom, act, out)


def torques(mp, cf, row: int, x, out) -> None:
    """Every motor's torque [N·m] at state ``x`` into ``out`` (the compass's one hip
    torque by :func:`torque`)."""
    if mp[wk.KIND] == wk.COMPASS:
        _compass_torques(mp, cf, row, x, out)
    else:
        _general_torques(mp, cf, row, x, out)


@overload(torques)
def _torques(mp, cf, row, x, out):
    if wk.is_compass(mp):
        return lambda mp, cf, row, x, out: _compass_torques(mp, cf, row, x, out)
    return lambda mp, cf, row, x, out: _general_torques(mp, cf, row, x, out)
