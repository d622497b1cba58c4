"""Hybrid simulation: continuous swing phases joined by foot strikes.

A controller is any callable ``u(t, q, dq) -> float`` (hip torque [N·m]); ``None`` is the
passive walker. If the controller has a method ``on_step(index, t, q, dq)``, it is called
at the start of every step, so a controller can switch constraints per step.

Two engines integrate the same hybrid system with the same method (DOP853, the same step
control, events and display grid; a test holds them together to 1e-8):

- ``"compiled"``: one numba kernel walks every step (:mod:`gaitcore.hybrid.kernel`),
  about a hundred times faster. It runs the passive walker, the
  :class:`~gaitcore.vhc.controller.ConstraintController` and
  :class:`~gaitcore.hybrid.controllers.JointPD` laws on every terrain class of
  :mod:`gaitcore.terrain.profiles`.
- ``"scipy"``: ``solve_ivp`` with a Python right-hand side: any ``solve_ivp`` method and
  any Python controller (a subclass, a closure), at interpreter speed. It is the
  reference the compiled engine is tested against.

``engine="auto"`` (the default) takes the compiled engine whenever it can run the walk.

Every way a run can end is a :class:`WalkStatus` with a message, never an exception: bad
*input* raises ``ValueError``, a walker that falls is a result.
"""

from __future__ import annotations

import enum
import functools
import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from gaitcore.hybrid.impact import impact_map
from gaitcore.hybrid.swing import (
    BACKWARDS,
    FAILED,
    FALL,
    SCUFF,
    TIME_LIMIT,
    GuardRule,
    SwingEvents,
    integrate_swing,
)
from gaitcore.model.compass import CompassGait
from gaitcore.terrain.profiles import Flat, Terrain

Controller = Callable[[float, np.ndarray, np.ndarray], float]

#: Upper bounds that keep one call's work bounded.
MAX_STEPS = 10_000
MAX_TIME = 3_600.0


class WalkStatus(enum.StrEnum):
    """How a simulation ended."""

    STEPS_DONE = "steps_done"
    FELL = "fell"
    WALKED_BACKWARDS = "walked_backwards"
    TRIPPED = "tripped"
    FORBIDDEN_FOOTHOLD = "forbidden_foothold"
    INVALID_IMPACT = "invalid_impact"
    TIME_LIMIT = "time_limit"
    INTEGRATION_FAILED = "integration_failed"
    #: ``on_step`` returned ``False`` (e.g. the user cancelled): what was walked is kept.
    STOPPED = "stopped"


@dataclass(frozen=True, eq=False)
class StepRecord:
    """One swing phase and the impact that ended it (times [s], positions world [m])."""

    index: int
    t_start: float
    t_impact: float
    stance_foot: np.ndarray
    foothold: np.ndarray
    q_start: np.ndarray
    dq_start: np.ndarray
    q_pre: np.ndarray
    dq_pre: np.ndarray
    q_post: np.ndarray
    dq_post: np.ndarray
    impulse: np.ndarray
    energy_lost: float

    @property
    def duration(self) -> float:
        return self.t_impact - self.t_start

    @property
    def step_length(self) -> float:
        """Distance between the feet at impact [m] (Drake's step length on a slope)."""
        return float(np.hypot(*(self.foothold - self.stance_foot)))

    @property
    def step_dx(self) -> float:
        return float(self.foothold[0] - self.stance_foot[0])

    @property
    def step_dy(self) -> float:
        return float(self.foothold[1] - self.stance_foot[1])


@dataclass(frozen=True, eq=False)
class Simulation:
    """The result of :func:`simulate`.

    ``t, q, dq, torque, energy, step`` and ``stance_foot`` are samples for display and
    analysis (every ``sample_dt`` seconds, plus both sides of every impact).
    ``q_final, dq_final`` is the state where the run stopped (post-impact after a
    completed step), ``stance_foot_final`` its stance foot.
    """

    status: WalkStatus
    message: str
    steps: tuple[StepRecord, ...]
    t: np.ndarray
    q: np.ndarray
    dq: np.ndarray
    torque: np.ndarray
    energy: np.ndarray
    step: np.ndarray
    stance_foot: np.ndarray
    q_final: np.ndarray
    dq_final: np.ndarray
    stance_foot_final: np.ndarray
    t_final: float

    @property
    def ok(self) -> bool:
        return self.status is WalkStatus.STEPS_DONE


def _check_number(name: str, value: object, low: float, high: float,
                  open_low: bool = False) -> None:
    ok = (isinstance(value, (int, float, np.floating)) and not isinstance(value, bool)
          and math.isfinite(value) and (low < value if open_low else low <= value)
          and value <= high)
    if not ok:
        left = "(" if open_low else "["
        raise ValueError(f"{name} must be a number in {left}{low:g}, {high:g}], got {value!r}")


def _check_state(model: CompassGait, q0: np.ndarray, dq0: np.ndarray
                 ) -> tuple[np.ndarray, np.ndarray]:
    q0, dq0 = np.asarray(q0, dtype=float), np.asarray(dq0, dtype=float)
    if q0.shape != (2,) or dq0.shape != (2,):
        raise ValueError(f"q0 and dq0 must have shape (2,), got {q0.shape} and {dq0.shape}")
    if not (np.all(np.isfinite(q0)) and np.all(np.isfinite(dq0))):
        raise ValueError("q0 and dq0 must be finite")
    if not 0.0 < q0[0] < math.pi:
        raise ValueError(f"q0[0] (stance-leg angle from the ground) must lie in (0, π) so the "
                         f"hip is above the stance foot, got {q0[0]}")
    if not -2.0 * math.pi < q0[1] < 0.0:
        raise ValueError(f"q0[1] (swing leg relative to stance) must lie in (−2π, 0), got {q0[1]}")
    return q0, dq0


def simulate(model: CompassGait, q0: np.ndarray, dq0: np.ndarray, *,
             terrain: Terrain | None = None, controller: Controller | None = None,
             steps: int = 10, t_max: float | None = None, stance_foot_x: float = 0.0,
             rule: GuardRule = GuardRule(), rtol: float = 1e-10, atol: float = 1e-12,
             sample_dt: float | None = 0.01, method: str = "DOP853",
             engine: str = "auto",
             on_step: Callable[[int, float, np.ndarray, np.ndarray], bool | None] | None = None,
             ) -> Simulation:
    """Walk from ``(q0, dq0)`` (seed coordinates) for up to ``steps`` foot strikes.

    Args:
        model: the walker.
        q0, dq0: initial state, usually just after an impact.
        terrain: ground profile (default flat at height 0).
        controller: hip torque ``u(t, q, dq)``; ``None`` is passive.
        steps: number of foot strikes to simulate, 1 … 10 000.
        t_max: simulated-time limit [s], (0, 3600]; default 10 s a step, at most 3600 s.
        stance_foot_x: world x of the initial stance foot; it stands on the terrain.
        rule: the guard and fall thresholds.
        rtol, atol: integrator tolerances (scipy ``solve_ivp``).
        sample_dt: display sampling period [s]; ``None`` keeps only impact states.
        method: any explicit ``solve_ivp`` method; DOP853 is the fastest at tight tolerances.
        engine: ``"auto"``, ``"compiled"`` or ``"scipy"`` (module docstring). The compiled
            engine integrates with DOP853 only; ``"compiled"`` with a controller or
            method it cannot run raises ``ValueError``.
        on_step: ``on_step(index, t, q, dq)`` at the start of every step, after the
            controller's own (e.g. to report progress); the compiled engine then walks
            one step per kernel call, with the same results. Returning ``False`` ends
            the walk there with status ``stopped``, keeping everything walked so far.
    """
    q0, dq0 = _check_state(model, q0, dq0)
    terrain = Flat() if terrain is None else terrain
    if not isinstance(terrain, Terrain):
        raise ValueError(f"terrain must be a gaitcore Terrain, got {type(terrain).__name__}")
    if (isinstance(steps, bool) or not isinstance(steps, (int, np.integer))
            or not 1 <= steps <= MAX_STEPS):
        raise ValueError(f"steps must be an integer in [1, {MAX_STEPS}], got {steps!r}")
    t_max = min(MAX_TIME, 10.0 * steps) if t_max is None else t_max
    _check_number("t_max", t_max, 0.0, MAX_TIME, open_low=True)
    _check_number("rtol", rtol, 1e-14, 1e-2)
    _check_number("atol", atol, 1e-16, 1.0)
    if sample_dt is not None:
        _check_number("sample_dt", sample_dt, 1e-4, 10.0)
    _check_number("stance_foot_x", stance_foot_x, -1e6, 1e6)
    if not bool(terrain.landable(stance_foot_x)):
        raise ValueError(f"stance_foot_x = {stance_foot_x} is over a gap: the stance foot "
                         "must stand on landable ground")
    foot = np.array([stance_foot_x, float(terrain.height(stance_foot_x))])
    if _use_compiled(engine, model, terrain, controller, method):
        from gaitcore.hybrid.compiled import simulate_compiled
        return simulate_compiled(model, q0, dq0, terrain, controller, steps, t_max, foot,
                                 rule, rtol, atol, sample_dt, on_step)
    rhs = _right_hand_side(model, controller)
    log = _Log(model, controller)
    records: list[StepRecord] = []
    t, q, dq = 0.0, q0, dq0
    if sample_dt is None:
        log.add(np.array([t]), np.concatenate([q, dq])[:, None], 0, foot)
    status, message = WalkStatus.STEPS_DONE, f"completed {steps} steps"
    for k in range(steps):
        if controller is not None and hasattr(controller, "on_step"):
            controller.on_step(k, t, q, dq)
        if on_step is not None and on_step(k, t, q, dq) is False:
            status, message = WalkStatus.STOPPED, f"stopped at the start of step {k}"
            break
        ends = SwingEvents(model, terrain, foot, rule)
        end = integrate_swing(rhs, t, t_max, np.concatenate([q, dq]), ends,
                              dict(method=method, rtol=rtol, atol=atol), sample_dt,
                              functools.partial(log.add, k=k, foot=foot))
        if end.which == FAILED:
            status, message = WalkStatus.INTEGRATION_FAILED, f"step {k}: {end.message}"
            break
        t, x = end.t, end.x
        q, dq = x[:2], x[2:]
        if end.which == TIME_LIMIT:
            status, message = WalkStatus.TIME_LIMIT, f"reached t_max = {t_max} s during step {k}"
            break
        which = end.which
        log.add(np.array([t]), x[:, None], k, foot)
        if which == FALL:
            status, message = WalkStatus.FELL, _fall_message(model, ends, x, k, rule)
            break
        if which == SCUFF:
            status, message = WalkStatus.TRIPPED, _scuff_message(ends, x, k)
            break
        if which == BACKWARDS:
            status = WalkStatus.WALKED_BACKWARDS
            message = (f"step {k}: the stance leg stopped at q1 = {x[0]:.4f} rad and began "
                       "to rotate backwards; the walker had too little energy to vault over")
            break
        landing = _classify_landing(ends, x, k)
        if landing is not None:
            status, message = landing
            break
        fx, _fy = ends.swing_foot(x)
        hit = impact_map(model, q, dq, normal=terrain.normal(fx),
                         trailing_normal=terrain.normal(foot[0]))
        new_foot = np.array([fx, float(terrain.contact_height(fx))])
        records.append(StepRecord(
            index=k, t_start=records[-1].t_impact if records else 0.0, t_impact=t,
            stance_foot=foot, foothold=new_foot,
            q_start=records[-1].q_post if records else q0,
            dq_start=records[-1].dq_post if records else dq0,
            q_pre=q, dq_pre=dq, q_post=hit.q, dq_post=hit.dq, impulse=hit.impulse,
            energy_lost=hit.kinetic_energy_lost))
        if not hit.valid:
            status = WalkStatus.INVALID_IMPACT
            message = f"step {k} at x = {fx:.4f} m: {hit.message}"
            break
        q, dq, foot = hit.q, hit.dq, new_foot
        log.add(np.array([t]), np.concatenate([q, dq])[:, None], k + 1, foot)
    return log.result(status, message, tuple(records), q, dq, foot, t)


def _use_compiled(engine: str, model: CompassGait, terrain: Terrain, controller: object,
                  method: str) -> bool:
    from gaitcore.hybrid.compiled import can_compile

    if engine not in ("auto", "compiled", "scipy"):
        raise ValueError(f"engine must be 'auto', 'compiled' or 'scipy', got {engine!r}")
    if engine == "scipy":
        return False
    ok = method == "DOP853" and can_compile(model, terrain, controller)
    if engine == "compiled" and not ok:
        raise ValueError("engine='compiled' integrates with method='DOP853' the passive "
                         "walker, ConstraintController or JointPD; got method="
                         f"{method!r}, controller {type(controller).__name__}")
    return ok


def _scuff_message(ends: SwingEvents, x: np.ndarray, k: int) -> str:
    fx, fy = ends.swing_foot(x)
    side = "behind" if fx < ends.foot[0] else "ahead of"
    near = ends.terrain.risers()
    if near.size and np.min(np.abs(near - fx)) < 1e-6 * ends.l:
        below = np.nextafter(fx, -np.inf)
        top = max(float(ends.terrain.height(fx)), float(ends.terrain.height(below)))
        return (f"step {k}: the swing foot struck the riser of a step at x = {fx:.4f} m, "
                f"{side} the stance foot, {top - fy:.4f} m below its top")
    return (f"step {k}: the swing foot entered the terrain at x = {fx:.4f} m, {side} the "
            "stance foot, where the ground rises above the stance foot's")


def _right_hand_side(model: CompassGait, controller: Controller | None):
    f = model.vector_field()
    if controller is None:
        def rhs(t: float, x: np.ndarray) -> list[float]:
            a1, a2 = f(x[0], x[1], x[2], x[3], 0.0)
            return [x[2], x[3], a1, a2]
    else:
        def rhs(t: float, x: np.ndarray) -> list[float]:
            u = float(controller(t, x[:2], x[2:]))
            a1, a2 = f(x[0], x[1], x[2], x[3], u)
            return [x[2], x[3], a1, a2]
    return rhs


def _classify_landing(ends: SwingEvents, x: np.ndarray, k: int) -> tuple[WalkStatus, str] | None:
    """None for a foot strike on a landable surface, else why the step failed."""
    fx, _fy = ends.swing_foot(x)
    gap = ends.clearance(x)
    if abs(gap) > 1e-7 * ends.l:
        near = ends.terrain.risers()
        if near.size and np.min(np.abs(near - fx)) < 1e-6 * ends.l:
            return WalkStatus.TRIPPED, (f"step {k}: the swing foot struck the riser of a step at "
                                    f"x = {fx:.4f} m, {-gap:.4f} m below its top")
        return WalkStatus.TRIPPED, (f"step {k}: the swing foot was {-gap:.4f} m below the terrain "
                                "when it moved ahead of the stance foot (scuffed)")
    if not bool(ends.terrain.landable(fx)):
        return WalkStatus.FORBIDDEN_FOOTHOLD, (f"step {k}: the swing foot came down at "
                                           f"x = {fx:.4f} m, where no foot may land")
    return None


def _fall_message(model: CompassGait, ends: SwingEvents, x: np.ndarray, k: int,
                  rule: GuardRule) -> str:
    if math.sin(x[0]) * model.leg_length <= rule.min_hip_height + 1e-9:
        return (f"step {k}: fell — the stance leg reached q1 = {x[0]:.4f} rad, within "
                f"{rule.min_hip_height} m of lying flat")
    return f"step {k}: fell — the hip came within {rule.min_hip_height} m of the terrain"


class _Log:
    """Collects display samples across steps."""

    def __init__(self, model: CompassGait, controller: Controller | None):
        self.model, self.controller = model, controller
        self.t: list[np.ndarray] = []
        self.x: list[np.ndarray] = []
        self.step: list[np.ndarray] = []
        self.foot: list[np.ndarray] = []
        self.u: list[np.ndarray] = []

    def add(self, t: np.ndarray, x: np.ndarray, k: int, foot: np.ndarray) -> None:
        if t.size:
            self.t.append(t)
            self.x.append(x.T)
            if self.controller is None:
                self.u.append(np.zeros(t.size))
            else:
                self.u.append(np.array([float(self.controller(ti, xi[:2], xi[2:]))
                                        for ti, xi in zip(t, x.T, strict=True)]))
            self.step.append(np.full(t.size, k))
            self.foot.append(np.broadcast_to(foot, (t.size, 2)))

    def result(self, status: WalkStatus, message: str, records: tuple[StepRecord, ...],
               q: np.ndarray, dq: np.ndarray, foot: np.ndarray, t: float) -> Simulation:
        if not self.t:  # stopped before the first sample
            self.t, self.x, self.u = [np.zeros(0)], [np.zeros((0, 4))], [np.zeros(0)]
            self.step, self.foot = [np.zeros(0, int)], [np.zeros((0, 2))]
        ts = np.concatenate(self.t)
        xs = np.concatenate(self.x)
        feet = np.concatenate(self.foot)
        qs, dqs = xs[:, :2], xs[:, 2:]
        torque = np.concatenate(self.u)
        energy = self.model.energy(qs, dqs, feet[:, 1])
        return Simulation(status=status, message=message, steps=records, t=ts, q=qs, dq=dqs,
                          torque=torque, energy=energy, step=np.concatenate(self.step),
                          stance_foot=feet, q_final=np.asarray(q), dq_final=np.asarray(dq),
                          stance_foot_final=foot, t_final=t)


__all__ = ["Controller", "GuardRule", "Simulation", "StepRecord", "WalkStatus", "simulate"]
