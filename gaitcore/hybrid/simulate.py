"""Hybrid simulation: continuous swing phases joined by foot strikes.

The walker is a :class:`~gaitcore.model.compass.CompassGait` (its closed forms) or any
:class:`~gaitcore.model.walker.Walker` (the model kernels; docs/theory.md §16). A
controller is any callable ``u(t, q, dq)`` returning the motor torques [N·m] (a number
for the compass's hip, ``m`` numbers for ``m`` motors); ``None`` is the passive walker.
If the controller has a method ``on_step(index, t, q, dq)``, it is called at the start
of every step, so a controller can switch constraints per step.

Two engines integrate the same hybrid system with the same method (DOP853, the same step
control, events and display grid; a test holds them together to 1e-8):

- ``"compiled"``: one numba kernel walks every step (:mod:`gaitcore.hybrid.kernel`),
  about a hundred times faster. It runs the passive walker, the
  :class:`~gaitcore.vhc.controller.ConstraintController` (compass gait),
  :class:`~gaitcore.vhc.hzd_controller.HZDController` (any walker) and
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

import dataclasses
import enum
import functools
import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np

from gaitcore.hybrid.controllers import JointPD
from gaitcore.hybrid.impact import impact_map
from gaitcore.hybrid.swing import (
    BACKWARDS,
    FAILED,
    FALL,
    LIFT,
    SCUFF,
    TIME_LIMIT,
    GuardRule,
    SwingEvents,
    integrate_swing,
)
from gaitcore.hybrid.walk_data import (
    check_state,
    ground_reactions,
    law,
    n_motors,
    outputs_of,
    torques_at,
)
from gaitcore.model.compass import CompassGait
from gaitcore.model.kernels import accelerations
from gaitcore.model.walker import Walker
from gaitcore.terrain.profiles import Flat, Terrain

#: ``u(t, q, dq)``: a number (one motor) or ``m`` numbers (one per motor) [N·m].
Controller = Callable[[float, np.ndarray, np.ndarray], float | np.ndarray]

#: A state or rate beyond this is no walker's: the scipy engine's integration fails there.
_DIVERGED = 1e100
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


def step_records(*columns: Sequence) -> list[StepRecord]:
    """One :class:`StepRecord` per row of ``columns`` (one list per field, in field
    order), each the record ``StepRecord(*row)`` would build. A frozen dataclass's
    ``__init__`` sets every field through ``object.__setattr__`` (about 3 µs a record, a
    fifth of a compiled 100-step walk); here each record's ``__dict__`` is filled from
    one dict display (:func:`_step_fields`), the same objects, and the record stays
    frozen."""
    assert len(columns) == len(_STEP_FIELDS), "one column per StepRecord field"
    if len({len(c) for c in columns}) > 1:
        raise ValueError("step_records: the columns must have equal lengths")
    new, out = object.__new__, []
    for fields in map(_step_fields, *columns):
        rec = new(StepRecord)
        rec.__dict__.update(fields)
        out.append(rec)
    return out


def _step_fields(index, t_start, t_impact, stance_foot, foothold, q_start, dq_start,
                 q_pre, dq_pre, q_post, dq_post, impulse, energy_lost):
    """A record's ``__dict__`` in field order: a dict display is built in one go, about
    half the time of filling a dict key by key."""
    return {"index": index, "t_start": t_start, "t_impact": t_impact,
            "stance_foot": stance_foot, "foothold": foothold, "q_start": q_start,
            "dq_start": dq_start, "q_pre": q_pre, "dq_pre": dq_pre, "q_post": q_post,
            "dq_post": dq_post, "impulse": impulse, "energy_lost": energy_lost}


_STEP_FIELDS = tuple(f.name for f in dataclasses.fields(StepRecord))
assert tuple(_step_fields(*_STEP_FIELDS)) == _STEP_FIELDS, "_step_fields: StepRecord's fields"


class Deferred:
    """A value computed when first read: ``compute(*args)`` (see :class:`Simulation`)."""

    __slots__ = ("args", "compute")

    def __init__(self, compute: Callable[..., object], *args: object):
        self.compute, self.args = compute, args


class _OnFirstRead:
    """A dataclass field whose stored value may be a :class:`Deferred`: the first read
    computes it and keeps the value in its place, so every read after that, the
    dataclass's ``repr``, ``dataclasses.replace``, ``asdict`` and pickling see the value
    itself, as if the constructor had been given it."""

    def __init__(self, name: str, default: object = dataclasses.MISSING):
        self.name, self.default = name, default

    def __get__(self, obj: object, owner: type | None = None) -> object:
        if obj is None:  # the class's attribute: the field's default, as before
            if self.default is dataclasses.MISSING:
                raise AttributeError(self.name)
            return self.default
        value = obj.__dict__[self.name]
        if type(value) is Deferred:
            value = obj.__dict__[self.name] = value.compute(*value.args)
        return value

    def __set__(self, obj: object, value: object) -> None:
        obj.__dict__[self.name] = value  # the frozen class's __setattr__ refuses first


@dataclass(frozen=True, eq=False)
class Simulation:
    """The result of :func:`simulate`.

    ``t, q, dq, torque, torques, energy, step, stance_foot, ground_reaction`` and
    ``outputs`` are samples for display and analysis (every ``sample_dt`` seconds, plus
    both sides of every impact); ``q, dq`` are ``(N, n)``.
    ``q_final, dq_final`` is the state where the run stopped (post-impact after a
    completed step), ``stance_foot_final`` its stance foot.

    ``torques`` is ``(N, m)``, one column per motor [N·m]; ``torque`` ``(N,)`` is its
    first column: the hip torque of a single-motor walker (the compass gait), as it has
    always been. ``ground_reaction`` ``(N, 2)`` is the force of the ground on the stance
    foot [N], world frame (x forward, y up; ``F_y < 0`` would pull the foot down), from
    the model's ``stance_force``. ``outputs`` ``(N, m)`` is the tracking error
    ``y = H₀ q − h_d(θ)`` of a constraint controller (for the compass's
    ``ConstraintController``, ``q2 − φ(q1)``), ``None`` for other controllers.

    ``energy`` and ``ground_reaction`` may be given as a :class:`Deferred` (the
    simulator does: they cost more than the rest of the result and many callers never
    read them); they are computed on first read, from the simulator's own copy of the
    samples, so reading them late gives what reading them at once would have (only
    ``vars(sim)`` shows the :class:`Deferred` until then).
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
    torques: np.ndarray | None = None
    ground_reaction: np.ndarray | None = None
    outputs: np.ndarray | None = None

    def __post_init__(self) -> None:
        if self.torques is None:  # built by a caller that knows only the hip torque
            object.__setattr__(self, "torques", np.asarray(self.torque)[:, None])

    def __getstate__(self) -> dict[str, object]:
        """The fields' values, deferred ones computed (a pickle holds no recipe)."""
        return {name: getattr(self, name) for name in self.__dict__}

    @property
    def ok(self) -> bool:
        return self.status is WalkStatus.STEPS_DONE


# Set after the decorator: a class attribute there would be the field's default (energy
# has none), and the generated __init__ stores every field through these descriptors.
Simulation.energy = _OnFirstRead("energy")  # type: ignore[assignment]  # fields of the dataclass
Simulation.ground_reaction = _OnFirstRead("ground_reaction", None)  # type: ignore[assignment]
_SIMULATION_FIELDS = frozenset(f.name for f in dataclasses.fields(Simulation))


def simulation_of(**fields: object) -> Simulation:
    """``Simulation(**fields)`` for a caller that gives every field (``torques`` too):
    the same frozen instance, its fields set straight into its ``__dict__`` (as
    :func:`step_records` does), without the constructor's per-field ``__setattr__``."""
    assert fields.keys() == _SIMULATION_FIELDS and fields["torques"] is not None
    sim = object.__new__(Simulation)
    sim.__dict__.update(fields)
    return sim


def _check_number(name: str, value: object, low: float, high: float,
                  open_low: bool = False) -> None:
    ok = (isinstance(value, (int, float, np.floating)) and not isinstance(value, bool)
          and math.isfinite(value) and (low < value if open_low else low <= value)
          and value <= high)
    if not ok:
        left = "(" if open_low else "["
        raise ValueError(f"{name} must be a number in {left}{low:g}, {high:g}], got {value!r}")


def simulate(model: CompassGait | Walker, q0: np.ndarray, dq0: np.ndarray, *,
             terrain: Terrain | None = None, controller: Controller | None = None,
             steps: int = 10, t_max: float | None = None, stance_foot_x: float = 0.0,
             rule: GuardRule = GuardRule(), rtol: float = 1e-10, atol: float = 1e-12,
             sample_dt: float | None = 0.01, method: str = "DOP853",
             engine: str = "auto",
             on_step: Callable[[int, float, np.ndarray, np.ndarray], bool | None] | None = None,
             ) -> Simulation:
    """Walk from ``(q0, dq0)`` for up to ``steps`` foot strikes.

    Args:
        model: the walker: a :class:`CompassGait` (seed coordinates, its closed forms) or
            any :class:`Walker` with mirror data (``n`` coordinates, docs/theory.md §4.1;
            the guard and fall thresholds of ``rule`` are read against its stretched leg,
            :func:`~gaitcore.hybrid.swing.leg_length`).
        q0, dq0: initial state, shape ``(n,)``, usually just after an impact.
        terrain: ground profile (default flat at height 0).
        controller: motor torques ``u(t, q, dq)`` (a number for one motor, else ``m``);
            ``None`` is passive. :class:`JointPD`, ``ConstraintController`` and
            ``HZDController`` run compiled; any other callable runs on the scipy engine,
            through the interpreter (a hundred times slower).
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
    q0, dq0 = check_state(model, q0, dq0)
    if type(controller) is JointPD:
        controller.check_size(n_motors(model))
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
    if _use_compiled(engine, model, terrain, controller, method, rule):
        from gaitcore.hybrid.compiled import simulate_compiled
        return simulate_compiled(model, q0, dq0, terrain, controller, steps, t_max, foot,
                                 rule, rtol, atol, sample_dt, on_step)
    u_of = law(model, controller)
    rhs = _right_hand_side(model, u_of)
    log = _Log(model, controller, u_of)
    n = q0.size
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
        ends = SwingEvents(model, terrain, foot, rule, u_of)
        end = integrate_swing(rhs, t, t_max, np.concatenate([q, dq]), ends,
                              dict(method=method, rtol=rtol, atol=atol), sample_dt,
                              functools.partial(log.add, k=k, foot=foot))
        if end.which == FAILED:
            status, message = WalkStatus.INTEGRATION_FAILED, f"step {k}: {end.message}"
            break
        t, x = end.t, end.x
        q, dq = x[:n], x[n:]
        if end.which == TIME_LIMIT:
            status, message = WalkStatus.TIME_LIMIT, f"reached t_max = {t_max} s during step {k}"
            break
        which = end.which
        log.add(np.array([t]), x[:, None], k, foot)
        if which == FALL:
            status, message = WalkStatus.FELL, _fall_message(model, ends, x, k, rule)
            break
        if which == LIFT:
            status, message = WalkStatus.FELL, lift_message(k)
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


def _use_compiled(engine: str, model: CompassGait | Walker, terrain: Terrain,
                  controller: object, method: str, rule: GuardRule) -> bool:
    from gaitcore.hybrid.compiled import can_compile

    if engine not in ("auto", "compiled", "scipy"):
        raise ValueError(f"engine must be 'auto', 'compiled' or 'scipy', got {engine!r}")
    if engine == "scipy":
        return False
    ok = method == "DOP853" and can_compile(model, terrain, controller, rule)
    if engine == "compiled" and not ok:
        raise ValueError("engine='compiled' integrates with method='DOP853' the passive "
                         "walker, ConstraintController, HZDController or JointPD (on the "
                         "walker they were built for); got method="
                         f"{method!r}, controller {type(controller).__name__}")
    return ok


def lift_message(k: int) -> str:
    return (f"step {k}: fell — the stance foot lifted off the ground (the ground's normal "
            "force on it fell to zero)")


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


def _right_hand_side(model: CompassGait | Walker, u_of):
    if isinstance(model, Walker):
        d, n = model.kernel_data(), model.n

        def rhs_n(t: float, x: np.ndarray) -> np.ndarray:
            u = np.zeros(d.B.shape[1]) if u_of is None else u_of(t, x[:n], x[n:])
            acc = accelerations(d.parent, d.geom, d.gravity, d.B, x[:n], x[n:], u)
            out = np.concatenate([x[n:], acc])
            if not np.all(np.abs(out) < _DIVERGED):
                # A finite, huge rate: solve_ivp's step size goes to zero and it stops
                # (a NaN would make its step size NaN, and it would never stop).
                out[:] = 1e300
            return out
        return rhs_n
    f = model.vector_field()
    if u_of is None:
        def rhs(t: float, x: np.ndarray) -> list[float]:
            a1, a2 = f(x[0], x[1], x[2], x[3], 0.0)
            return [x[2], x[3], a1, a2]
    else:
        def rhs(t: float, x: np.ndarray) -> list[float]:
            u = float(u_of(t, x[:2], x[2:]))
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


def _fall_message(model: CompassGait | Walker, ends: SwingEvents, x: np.ndarray, k: int,
                  rule: GuardRule) -> str:
    if isinstance(model, Walker):
        if ends.hip(x)[1] - ends.foot[1] <= rule.min_hip_height + 1e-9:
            return (f"step {k}: fell — the hip came within {rule.min_hip_height} m of the "
                    "stance foot's height")
    elif math.sin(x[0]) * model.leg_length <= rule.min_hip_height + 1e-9:
        return (f"step {k}: fell — the stance leg reached q1 = {x[0]:.4f} rad, within "
                f"{rule.min_hip_height} m of lying flat")
    return f"step {k}: fell — the hip came within {rule.min_hip_height} m of the terrain"


class _Log:
    """Collects display samples across steps."""

    def __init__(self, model: CompassGait | Walker, controller: object, u_of):
        self.model, self.controller, self.u_of = model, controller, u_of
        self.t: list[np.ndarray] = []
        self.x: list[np.ndarray] = []
        self.step: list[np.ndarray] = []
        self.foot: list[np.ndarray] = []
        self.u: list[np.ndarray] = []

    def add(self, t: np.ndarray, x: np.ndarray, k: int, foot: np.ndarray) -> None:
        if t.size:
            n = x.shape[0] // 2
            self.t.append(t)
            self.x.append(x.T)
            # Now, under the constraint the controller holds while this step is walked.
            self.u.append(torques_at(self.model, self.u_of, t, x[:n].T, x[n:].T))
            self.step.append(np.full(t.size, k))
            self.foot.append(np.broadcast_to(foot, (t.size, 2)))

    def result(self, status: WalkStatus, message: str, records: tuple[StepRecord, ...],
               q: np.ndarray, dq: np.ndarray, foot: np.ndarray, t: float) -> Simulation:
        n = q.size
        ts = np.concatenate(self.t) if self.t else np.zeros(0)
        xs = np.concatenate(self.x) if self.x else np.zeros((0, 2 * n))
        feet = np.concatenate(self.foot) if self.foot else np.zeros((0, 2))
        step = np.concatenate(self.step) if self.step else np.zeros(0, int)
        qs, dqs = xs[:, :n], xs[:, n:]
        u = np.concatenate(self.u) if self.u else np.zeros((0, n_motors(self.model)))
        return Simulation(status=status, message=message, steps=records, t=ts, q=qs, dq=dqs,
                          torque=u[:, 0].copy(), energy=self.model.energy(qs, dqs, feet[:, 1]),
                          step=step, stance_foot=feet, q_final=np.asarray(q),
                          dq_final=np.asarray(dq), stance_foot_final=foot, t_final=t,
                          torques=u, ground_reaction=ground_reactions(self.model, qs, dqs, u),
                          outputs=outputs_of(self.controller, qs, dqs, step))


__all__ = ["Controller", "GuardRule", "Simulation", "StepRecord", "WalkStatus", "simulate"]
