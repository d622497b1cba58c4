"""Batched hybrid simulation: N walkers, each walked by the compiled simulator.

:func:`simulate_batch` runs :func:`gaitcore.hybrid.kernel.walk` — the very kernel behind
:func:`~gaitcore.hybrid.simulate.simulate` — once per initial state, in a numba
``prange`` loop over the machine's cores (or a plain loop with ``threads=1``, the one
used inside worker processes). So every trajectory is integrated by the same
adaptive DOP853 with the same events and tolerances as a single run, and a batch equals
``simulate`` case by case (statuses identical, states to rounding; a test checks it);
there is no second copy of the dynamics and no fixed step to choose.

Walkers: the compass gait (its closed forms) or any
:class:`~gaitcore.model.walker.Walker` with mirror data (its link tree, as
``simulate``). Terrain: every class of :mod:`gaitcore.terrain.profiles`; controllers:
passive, a :class:`~gaitcore.hybrid.controllers.JointPD`, and on the compass gait a
:class:`~gaitcore.vhc.controller.ConstraintController`, on a walker an
:class:`~gaitcore.vhc.hzd_controller.HZDController` built for it (each trajectory
starts at the law's first constraint; the controller is read, not changed).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numba
import numpy as np
from numba import njit, prange

from gaitcore.hybrid import kernel
from gaitcore.hybrid.compiled import _STATUS_ORDER, can_compile, problem
from gaitcore.hybrid.controllers import JointPD
from gaitcore.hybrid.simulate import MAX_STEPS, MAX_TIME, GuardRule, WalkStatus, _check_number
from gaitcore.hybrid.walk_data import check_state, n_motors
from gaitcore.model.compass import CompassGait
from gaitcore.model.walker import Walker
from gaitcore.terrain.profiles import Flat, Terrain
from gaitcore.vhc.controller import ConstraintController
from gaitcore.vhc.hzd_controller import HZDController

#: Upper bound on ``N × steps`` recorded post-impact states (memory, ~2.4 GB at most).
MAX_RECORDS = 50_000_000


@dataclass(frozen=True, eq=False)
class BatchSimulation:
    """The result of :func:`simulate_batch` for N trajectories and up to K steps.

    Attributes:
        status: (N,) :class:`~gaitcore.hybrid.simulate.WalkStatus` values (``str``), how each ended.
        steps_taken: (N,) completed foot strikes.
        q_post, dq_post: (N, K, n) relabelled post-impact states after each step, NaN
            beyond ``steps_taken`` (``n`` = 2 for the compass gait, the walker's ``n``).
        t_impact: (N, K) impact times [s]; step_length: (N, K) distance between the feet
            at impact [m].
        q_final, dq_final, t_final: where each run stopped (post-impact after a completed
            step, the event state otherwise).
        rtol, atol: the integrator's tolerances.
    """

    status: np.ndarray
    steps_taken: np.ndarray
    q_post: np.ndarray
    dq_post: np.ndarray
    t_impact: np.ndarray
    step_length: np.ndarray
    q_final: np.ndarray
    dq_final: np.ndarray
    t_final: np.ndarray
    rtol: float
    atol: float

    @property
    def walking(self) -> np.ndarray:
        """(N,) the trajectories that completed every step."""
        return self.status == WalkStatus.STEPS_DONE.value

    @property
    def step_time(self) -> np.ndarray:
        """(N, K) duration of each step [s]."""
        start = np.concatenate([np.zeros((self.t_impact.shape[0], 1)),
                                self.t_impact[:, :-1]], axis=1)
        return self.t_impact - start


@njit(cache=True, error_model="numpy")
def _walk_one(P, x0, fx0: float, fy0: float, steps: int, t_max: float, rtol: float,
              atol: float, i: int, status, x_final, t_final, rec) -> None:
    code, t, x, _foot, r, _samples = kernel.walk(P, x0[i], fx0, fy0, steps, t_max, rtol,
                                                 atol, -1.0)
    status[i], t_final[i] = code, t
    x_final[i] = x
    rec[i] = r


@njit(cache=True, error_model="numpy")
def _walk_serial(P, x0, fx0: float, fy0: float, steps: int, t_max: float, rtol: float,
                 atol: float, status, x_final, t_final, rec) -> None:
    """:func:`kernel.walk` for every row of ``x0``, one after the other (no threads: safe
    in forked worker processes, where a threading layer may not be)."""
    for i in range(x0.shape[0]):
        _walk_one(P, x0, fx0, fy0, steps, t_max, rtol, atol, i, status, x_final, t_final, rec)


@njit(cache=True, parallel=True, error_model="numpy")
def _walk_parallel(P, x0, fx0: float, fy0: float, steps: int, t_max: float, rtol: float,
                   atol: float, status, x_final, t_final, rec) -> None:
    """:func:`kernel.walk` for every row of ``x0``, in parallel."""
    for i in prange(x0.shape[0]):
        _walk_one(P, x0, fx0, fy0, steps, t_max, rtol, atol, i, status, x_final, t_final, rec)


def _check_constraint_law(model: CompassGait | Walker, controller: object) -> None:
    if isinstance(model, Walker):
        if type(controller) is not HZDController or controller.walker is not model:
            name = type(controller).__name__
            raise ValueError("simulate_batch takes controller=None (passive), a JointPD or, "
                             "on a Walker, an HZDController built for that walker, got "
                             f"{name}; walk other controllers with simulate")
        return
    if not isinstance(controller, ConstraintController):
        raise ValueError("simulate_batch takes controller=None (passive), a gaitcore "
                         f"ConstraintController or a JointPD, got {type(controller).__name__}; "
                         "walk other controllers with simulate")
    for name in ("__call__", "on_step", "constraint_for"):
        if getattr(type(controller), name) is not getattr(ConstraintController, name):
            raise ValueError(f"simulate_batch evaluates ConstraintController's own law, but "
                             f"{type(controller).__name__} overrides {name}; walk it with "
                             "simulate")
    if type(controller) is not ConstraintController:
        raise ValueError(f"simulate_batch evaluates ConstraintController's own law; walk the "
                         f"subclass {type(controller).__name__} with simulate")
    if controller.model != model:
        raise ValueError("controller.model must be the simulated model (simulate_batch "
                         "derives the control law from the same dynamics)")


def _check_controller(model: CompassGait | Walker, controller: object) -> None:
    if controller is None:
        return
    if type(controller) is JointPD:
        controller.check_size(n_motors(model))
        return
    _check_constraint_law(model, controller)


def _check_states(model: CompassGait | Walker, q0, dq0) -> tuple[np.ndarray, np.ndarray]:
    """``(q0, dq0)`` as ``(N, n)`` float arrays, each row checked as ``simulate`` checks its
    start (vectorised for the compass gait's seed coordinates)."""
    if not isinstance(model, (CompassGait, Walker)):
        raise ValueError(f"model must be a CompassGait or a Walker, got {type(model).__name__}")
    if isinstance(model, Walker) and model.mirror is None:
        raise ValueError(f"model: walker {model.name!r} has no mirror data, so it cannot "
                         "change stance foot at a foot strike")
    n = 2 if isinstance(model, CompassGait) else model.n
    try:
        q0, dq0 = np.asarray(q0, dtype=float), np.asarray(dq0, dtype=float)
    except (TypeError, ValueError) as exc:
        raise ValueError("q0 and dq0 must be arrays of numbers") from exc
    q0, dq0 = np.atleast_2d(q0), np.atleast_2d(dq0)
    if q0.ndim != 2 or q0.shape[1] != n or q0.shape != dq0.shape:
        raise ValueError(f"q0 and dq0 must both have shape (N, {n}), got {q0.shape} and "
                         f"{dq0.shape}")
    if not (np.all(np.isfinite(q0)) and np.all(np.isfinite(dq0))):
        raise ValueError("q0 and dq0 must be finite")
    if isinstance(model, Walker):
        for i in range(q0.shape[0]):
            try:
                check_state(model, q0[i], dq0[i])
            except ValueError as exc:
                raise ValueError(f"row {i}: {exc}") from None
        return q0, dq0
    if np.any((q0[:, 0] <= 0) | (q0[:, 0] >= math.pi)):
        raise ValueError("q0[:, 0] (stance-leg angle from the ground) must lie in (0, π)")
    if np.any((q0[:, 1] <= -2 * math.pi) | (q0[:, 1] >= 0)):
        raise ValueError("q0[:, 1] (swing leg relative to stance) must lie in (−2π, 0)")
    return q0, dq0


def _check(model, q0, dq0, terrain, controller, steps, t_max, stance_foot_x, rule) -> tuple:
    q0, dq0 = _check_states(model, q0, dq0)
    if not isinstance(terrain, Terrain):
        raise ValueError(f"terrain must be a gaitcore Terrain, got {type(terrain).__name__}")
    _check_controller(model, controller)
    if not isinstance(rule, GuardRule):
        raise ValueError(f"rule must be a GuardRule, got {type(rule).__name__}")
    if not can_compile(model, terrain, controller, rule):
        raise ValueError("simulate_batch runs only walks the compiled simulator takes (a "
                         "ConstraintController with check_lift_off, or this terrain, is "
                         "not one); walk it with simulate")
    if isinstance(steps, bool) or not isinstance(steps, (int, np.integer)) or not (
            1 <= steps <= MAX_STEPS):
        raise ValueError(f"steps must be an integer in [1, {MAX_STEPS}], got {steps!r}")
    if q0.shape[0] * steps > MAX_RECORDS:
        raise ValueError(f"N × steps must be ≤ {MAX_RECORDS}, got {q0.shape[0]} × {steps}")
    _check_number("t_max", t_max, 0.0, MAX_TIME, open_low=True)
    _check_number("stance_foot_x", stance_foot_x, -1e6, 1e6)
    if not bool(terrain.landable(stance_foot_x)):
        raise ValueError(f"stance_foot_x = {stance_foot_x} is over a gap: the stance foot "
                         "must stand on landable ground")
    return q0, dq0


def _first_constraint(controller: object) -> object:
    """A constraint controller at its first constraint, as every trajectory starts (a
    copy: the caller's controller is not stepped)."""
    if type(controller) is ConstraintController:
        return ConstraintController(controller.model, controller.constraints,
                                    kp=controller.kp, kd=controller.kd,
                                    u_max=controller.u_max, cycle=controller.cycle)
    return controller  # an HZD or PD law: the kernel starts every walk at step 0


def simulate_batch(model: CompassGait | Walker, q0: np.ndarray, dq0: np.ndarray, *,
                   terrain: Terrain | None = None, steps: int = 10, t_max: float | None = None,
                   rule: GuardRule = GuardRule(),
                   controller: ConstraintController | HZDController | JointPD | None = None,
                   rtol: float = 1e-10, atol: float = 1e-12, stance_foot_x: float = 0.0,
                   threads: int | None = None) -> BatchSimulation:
    """Walk N walkers from ``(q0[i], dq0[i])`` (seed coordinates) for ``steps``.

    Args:
        model: the walker: a :class:`CompassGait` or a :class:`Walker` with mirror data.
        q0, dq0: initial states, shape (N, n) each (or (n,) for one): seed coordinates
            (n = 2) for the compass gait, the walker's ``n`` coordinates otherwise.
        terrain: any gaitcore terrain (default flat).
        steps: foot strikes per trajectory, 1 … 10 000.
        t_max: simulated-time limit per trajectory [s]; default ``simulate``'s.
        rule: the guard and fall thresholds, as in ``simulate``.
        controller: ``None`` (passive), a :class:`JointPD` (fitting the walker's motors),
            on the compass gait a :class:`ConstraintController` of the same model, on a
            walker an :class:`HZDController` built for it (every trajectory starts at the
            law's first constraint; it is read, not changed). Other controllers raise
            ``ValueError`` (use ``simulate``).
        rtol, atol: integrator tolerances, as in ``simulate``.
        stance_foot_x: world x of every initial stance foot.
        threads: cores to use (default all of numba's). With more than one, do not call
            it from several threads at once: numba's default threading layer (workqueue)
            is not thread-safe; ``threads=1`` is, and is what worker processes use.
    """
    terrain = Flat() if terrain is None else terrain
    t_max = min(MAX_TIME, 10.0 * steps) if t_max is None else t_max
    q0, dq0 = _check(model, q0, dq0, terrain, controller, steps, t_max, stance_foot_x, rule)
    _check_number("rtol", rtol, 1e-14, 1e-2)
    _check_number("atol", atol, 1e-16, 1.0)
    if threads is not None and (isinstance(threads, bool) or not isinstance(threads, int)
                                or not 1 <= threads <= numba.config.NUMBA_NUM_THREADS):
        raise ValueError(f"threads must be an integer in [1, {numba.config.NUMBA_NUM_THREADS}]"
                         f", got {threads!r}")
    P = problem(model, terrain, _first_constraint(controller), rule)
    x0 = np.ascontiguousarray(np.hstack([q0, dq0]))
    foot_y = float(terrain.height(stance_foot_x))
    n = x0.shape[0]
    nq = q0.shape[1]
    code = np.zeros(n, dtype=np.int64)
    x_final, t_final = np.empty((n, 2 * nq)), np.empty(n)
    rec = np.empty((n, int(steps), kernel.n_record(nq)))
    args = (P, x0, float(stance_foot_x), foot_y, int(steps), float(t_max), float(rtol),
            float(atol), code, x_final, t_final, rec)
    if threads == 1 or n == 1 or numba.config.NUMBA_NUM_THREADS == 1:
        _walk_serial(*args)
    else:
        before = numba.get_num_threads()
        numba.set_num_threads(before if threads is None else threads)
        try:
            _walk_parallel(*args)
        finally:
            numba.set_num_threads(before)
    status = np.array([_STATUS_ORDER[c] for c in code], dtype="<U20")
    done = ~np.isnan(rec[:, :, 0])
    post = 5 + 2 * nq  # record columns: t, feet (4), pre-impact x (2 nq), post-impact x
    return BatchSimulation(
        status=status, steps_taken=done.sum(axis=1), q_post=rec[:, :, post:post + nq],
        dq_post=rec[:, :, post + nq:post + 2 * nq], t_impact=rec[:, :, 0],
        step_length=np.hypot(rec[:, :, 3] - rec[:, :, 1], rec[:, :, 4] - rec[:, :, 2]),
        q_final=x_final[:, :nq], dq_final=x_final[:, nq:], t_final=t_final, rtol=float(rtol),
        atol=float(atol))


__all__ = ["BatchSimulation", "simulate_batch"]
