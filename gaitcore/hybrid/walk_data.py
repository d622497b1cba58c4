"""What :func:`~gaitcore.hybrid.simulate.simulate` checks and logs, for any walker: the
initial state, the torque law as a function of the state, and the per-sample torques,
ground reactions and constraint outputs of a :class:`~gaitcore.hybrid.simulate.Simulation`.

A :class:`~gaitcore.model.compass.CompassGait` keeps its own closed forms and messages;
a :class:`~gaitcore.model.walker.Walker` is read through the model kernels
(:mod:`gaitcore.model.kernels`).
"""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np

from gaitcore.hybrid import compass_kernel
from gaitcore.hybrid.controllers import JointPD
from gaitcore.model import rigid_body as rb
from gaitcore.model.compass import CompassGait
from gaitcore.model.kernels import stance_forces
from gaitcore.model.walker import Walker, as_walker

_COMPASS_WALKERS: dict[CompassGait, Walker] = {}


def general(model: CompassGait | Walker) -> Walker:
    """The :class:`Walker` of a model (a compass gait's, built once per model)."""
    if isinstance(model, Walker):
        return model
    walker = _COMPASS_WALKERS.get(model)
    if walker is None:
        if len(_COMPASS_WALKERS) > 64:
            _COMPASS_WALKERS.clear()
        walker = _COMPASS_WALKERS[model] = as_walker(model)
    return walker


def check_state(model: CompassGait | Walker, q0: np.ndarray, dq0: np.ndarray
                ) -> tuple[np.ndarray, np.ndarray]:
    """``(q0, dq0)`` as float arrays, or ValueError naming what is wrong."""
    if not isinstance(model, (CompassGait, Walker)):
        raise ValueError(f"model must be a CompassGait or a Walker, got {type(model).__name__}")
    n = 2 if isinstance(model, CompassGait) else model.n
    try:
        q0, dq0 = np.asarray(q0, dtype=float), np.asarray(dq0, dtype=float)
    except (TypeError, ValueError) as exc:
        raise ValueError("q0 and dq0 must be arrays of numbers") from exc
    if q0.shape != (n,) or dq0.shape != (n,):
        raise ValueError(f"q0 and dq0 must have shape ({n},), got {q0.shape} and {dq0.shape}")
    if not (np.isfinite(q0).all() and np.isfinite(dq0).all()):
        raise ValueError("q0 and dq0 must be finite")
    if isinstance(model, Walker):
        if model.mirror is None:
            raise ValueError(f"model: walker {model.name!r} has no mirror data, so it "
                             "cannot change stance foot at a foot strike")
        link, px, py = model.points["hip"]
        with np.errstate(all="ignore"):
            hip_y = float(rb.points(model._parent, model._geom, q0, np.array([link]),
                                    np.array([[px, py]]))[0, 1])
        if not hip_y > 0.0:
            raise ValueError(f"q0 must put the hip above the stance foot, got a hip height "
                             f"of {hip_y:.4g} m")
        return q0, dq0
    if not 0.0 < q0[0] < math.pi:
        raise ValueError(f"q0[0] (stance-leg angle from the ground) must lie in (0, π) so the "
                         f"hip is above the stance foot, got {q0[0]}")
    if not -2.0 * math.pi < q0[1] < 0.0:
        raise ValueError(f"q0[1] (swing leg relative to stance) must lie in (−2π, 0), got {q0[1]}")
    return q0, dq0


def law(model: CompassGait | Walker, controller: object
        ) -> Callable[[float, np.ndarray, np.ndarray], float | np.ndarray] | None:
    """The torque law the scipy engine calls: ``None`` (passive), the compass's own
    callable (a number), or, for a :class:`Walker`, a function returning its ``m``
    torques (a :class:`JointPD` on the walker's actuated joints)."""
    if controller is None:
        return None
    if not callable(controller):
        raise ValueError(f"controller must be callable as u(t, q, dq) or None, got "
                         f"{type(controller).__name__}")
    if isinstance(model, CompassGait):
        return controller
    m, joints = len(model.actuated), model.actuated
    if type(controller) is JointPD:
        controller.check_size(m)
        return lambda t, q, dq: controller.torques(q, dq, joints)

    def u_of(t: float, q: np.ndarray, dq: np.ndarray) -> np.ndarray:
        u = np.asarray(controller(t, q, dq), dtype=float)
        if u.size not in (1, m):
            raise ValueError(f"controller must return {m} torques (one per motor), got "
                             f"shape {u.shape}")
        return np.broadcast_to(u.reshape(-1), (m,))
    return u_of


def n_motors(model: CompassGait | Walker) -> int:
    return 1 if isinstance(model, CompassGait) else len(model.actuated)


def torques_at(model: CompassGait | Walker, u_of, t: np.ndarray, qs: np.ndarray,
               dqs: np.ndarray) -> np.ndarray:
    """``(N, m)`` torques of the law at samples ``(t, q, q̇)``."""
    m = n_motors(model)
    if u_of is None:
        return np.zeros((t.size, m))
    return np.array([np.asarray(u_of(ti, qi, dqi), dtype=float).reshape(-1)
                     for ti, qi, dqi in zip(t, qs, dqs, strict=True)]).reshape(t.size, m)


def ground_reactions(model: CompassGait | Walker, qs: np.ndarray, dqs: np.ndarray,
                     u: np.ndarray) -> np.ndarray:
    """``(N, 2)`` world-frame force of the ground on the stance foot [N] under torques
    ``u`` (the model kernel's ``stance_force``, [WGC07 §3.5]; a compass gait's from its
    closed form, :func:`~gaitcore.hybrid.compass_kernel.ground_reactions`)."""
    if isinstance(model, CompassGait):
        return compass_kernel.ground_reactions(
            compass_kernel.compass_params(model), model.gravity,
            np.ascontiguousarray(qs, dtype=float), np.ascontiguousarray(dqs, dtype=float),
            np.ascontiguousarray(u, dtype=float).reshape(len(qs), 1))
    w = general(model)
    d = w.kernel_data() if w.mirror is not None else None
    parent, geom = (d.parent, d.geom) if d is not None else (w.parent, w.geom)
    with np.errstate(all="ignore"):
        f = stance_forces(parent, geom, w.gravity, w.B, np.ascontiguousarray(qs),
                          np.ascontiguousarray(dqs), np.ascontiguousarray(u, dtype=float))
    f[:, 0] *= -1.0  # the model frame mirrored (seed_to_world)
    return f


def outputs_of(controller: object, qs: np.ndarray, dqs: np.ndarray, step: np.ndarray
               ) -> np.ndarray | None:
    """``(N, m)`` tracking errors ``y`` of a constraint controller, each sample under the
    constraint of its own step (a post-impact sample: the next step's, so ``y⁺ = 0`` on
    an impact-invariant gait); ``None`` for a controller without outputs."""
    if controller is None:
        return None
    from gaitcore.vhc.controller import ConstraintController
    from gaitcore.vhc.hzd_controller import HZDController

    if isinstance(controller, HZDController):
        cs = controller.constraints
        out = np.zeros((step.size, cs[0].m))
        for k in np.unique(step):
            sel = step == k
            out[sel] = cs[min(int(k), len(cs) - 1)].output(qs[sel], dqs[sel])[0]
        return out
    if isinstance(controller, ConstraintController):
        out = np.zeros((step.size, 1))
        for i, (k, q) in enumerate(zip(step, qs, strict=True)):
            out[i, 0] = q[1] - controller.constraint_for(int(k)).evaluate(float(q[0]))[0]
        return out
    return None
