"""The compiled path of :func:`~gaitcore.hybrid.simulate.simulate`: arrays in, one kernel
call (:func:`gaitcore.hybrid.kernel.walk`), a :class:`Simulation` out.

The result is built exactly as the interpreted path builds it (the same records,
samples, messages), so callers cannot tell the two apart except by speed.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from gaitcore.hybrid import kernel
from gaitcore.hybrid.compass_kernel import compass_params
from gaitcore.hybrid.controllers import (
    controller_arrays,
    general_controller_arrays,
    is_compiled_controller,
)
from gaitcore.hybrid.impact import impact_map
from gaitcore.hybrid.swing import GuardRule, SwingEvents
from gaitcore.hybrid.terrain_kernel import terrain_arrays
from gaitcore.hybrid.walk_data import general, ground_reactions, n_motors, outputs_of
from gaitcore.hybrid.walker_kernel import check_kind, walker_params
from gaitcore.model.compass import CompassGait
from gaitcore.model.walker import Walker
from gaitcore.terrain.profiles import Blocks, Flat, Polyline, Slope, SteppingStones, Terrain

if TYPE_CHECKING:  # at run time simulate.py is imported where used, as below
    pass

_STATUS_ORDER = ("steps_done", "fell", "walked_backwards", "tripped", "forbidden_foothold",
                 "invalid_impact", "time_limit", "integration_failed", "tripped", "stopped",
                 "fell")
#: ``on_step`` returned ``False``: set here, never by the kernel.
STOPPED = 9
_TERRAINS = (Flat, Slope, Blocks, SteppingStones, Polyline)


def can_compile(model: object, terrain: Terrain, controller: object,
                rule: GuardRule = GuardRule()) -> bool:
    """Whether the compiled path runs this walk (else the interpreted one does). A
    constraint controller built on another model than the simulated one computes its law
    from that model's dynamics, which only the interpreted path evaluates; a general
    walker runs passive, :class:`JointPD` (fitting its motors) and ``HZDController``."""
    if type(terrain) not in _TERRAINS or not is_compiled_controller(controller):
        return False
    if type(model) is CompassGait:
        if type(controller).__name__ == "HZDController":
            return False
        if type(controller).__name__ == "ConstraintController":
            # its law is the compass's closed form, which the lift-off check's general
            # walker does not carry
            return controller.model == model and not rule.lift_off(model)  # type: ignore[attr-defined]  # checked by name above
        return True
    if not isinstance(model, Walker) or model.mirror is None:
        return False
    if type(controller).__name__ == "HZDController":
        return getattr(controller, "walker", None) is model
    if type(controller).__name__ == "JointPD":
        return getattr(controller, "size", 0) in (1, len(model.actuated))
    return controller is None


def problem(model: CompassGait | Walker, terrain: Terrain, controller: object,
            rule: GuardRule) -> tuple:
    """The kernel's problem tuple ``(walker, controller, terrain, rule)``.

    The arrays of a model, terrain and rule (frozen: an object's arrays never change)
    are kept for the last few such objects, by identity, and handed out as copies; a
    controller's are built every time (a constraint controller's index moves)."""
    key = (id(model), id(terrain), id(rule))
    kept = _PROBLEMS.get(key)
    if kept is None or kept[0] is not model or kept[1] is not terrain or kept[2] is not rule:
        if len(_PROBLEMS) >= 8:
            _PROBLEMS.clear()
        kept = _PROBLEMS[key] = (model, terrain, rule, _arrays(model, terrain, rule))
    mp, tr, rule_arr, walker = kept[3]
    if walker is None:  # the compass gait's closed forms (the passive law's array read-only)
        return mp.copy(), controller_arrays(controller), tr.copy(), rule_arr.copy()
    cf = general_controller_arrays(walker, controller)  # a fresh head when passive
    return mp, cf, tr.copy(), rule_arr.copy()  # a walker's array is read-only


#: :func:`problem`'s arrays of recent ``(model, terrain, rule)``, by their ids.
_PROBLEMS: dict[tuple[int, int, int], tuple] = {}


def _arrays(model: CompassGait | Walker, terrain: Terrain, rule: GuardRule) -> tuple:
    """``(walker, terrain, rule)`` arrays and the general walker (``None`` for the compass
    gait's closed forms)."""
    lift = rule.lift_off(model)
    rule_arr = np.array([rule.min_step_length, rule.min_hip_height,
                         float(rule.check_swing_path), float(lift)])
    if isinstance(model, CompassGait) and lift:  # the lift-off check needs the link tree
        model = general(model)
    if isinstance(model, Walker):
        return check_kind(walker_params(model)), terrain_arrays(terrain), rule_arr, model
    return check_kind(compass_params(model)), terrain_arrays(terrain), rule_arr, None


def run(model: CompassGait | Walker, q0: np.ndarray, dq0: np.ndarray, terrain: Terrain,
        controller: object, steps: int, t_max: float, foot: np.ndarray, rule: GuardRule,
        rtol: float, atol: float, sample_dt: float | None, on_step=None):
    """Walk with the kernel; returns the raw ``(status, t, x, foot, records, samples)``.

    With ``on_step``, called at the start of every step (after the controller's own
    ``on_step``) as the interpreted engine does, the kernel walks one step per call;
    without, the whole walk is one call and the kernel switches the controller's
    constraints itself.
    """
    P = problem(model, terrain, controller, rule)
    dt = -1.0 if sample_dt is None else float(sample_dt)
    x, fx, fy = np.concatenate([q0, dq0]), float(foot[0]), float(foot[1])
    if on_step is None:
        return kernel.walk(P, x, fx, fy, int(steps), float(t_max), float(rtol), float(atol),
                           dt)
    own = getattr(controller, "on_step", None)
    nq, m = x.size // 2, n_motors(model)
    t, recs, samples = 0.0, [], []
    code = kernel.STEPS_DONE
    for k in range(int(steps)):
        if own is not None:
            own(k, t, x[:nq].copy(), x[nq:].copy())
        if on_step(k, t, x[:nq].copy(), x[nq:].copy()) is False:
            code = STOPPED
            break
        code, t, x, feet, rec, smp = kernel.walk(P, x, fx, fy, 1, float(t_max), float(rtol),
                                                 float(atol), dt, t, k)
        recs.append(rec)
        samples.append(smp)
        fx, fy = float(feet[0]), float(feet[1])
        if code != kernel.STEPS_DONE:
            break
    if not samples:  # stopped before the first step: the start, as the kernel logs it
        first = np.zeros((0, 4 + m + x.size))
        if sample_dt is None:
            _c, _t, _x, _f, _r, first = kernel.walk(P, x, fx, fy, 0, float(t_max),
                                                    float(rtol), float(atol), dt)
        samples.append(first)
    rec = np.full((int(steps), kernel.n_record(nq)), np.nan)
    done = np.concatenate(recs) if recs else rec[:0]
    rec[:done.shape[0]] = done
    return code, t, x, np.array([fx, fy]), rec, np.concatenate(samples)


def simulate_compiled(model: CompassGait | Walker, q0: np.ndarray, dq0: np.ndarray,
                      terrain: Terrain,
                      controller: object, steps: int, t_max: float, foot: np.ndarray,
                      rule: GuardRule, rtol: float, atol: float, sample_dt: float | None,
                      on_step=None):
    """A :class:`~gaitcore.hybrid.simulate.Simulation` from the compiled kernel.

    Its ``energy`` and ``ground_reaction`` are :class:`~gaitcore.hybrid.simulate.Deferred`:
    computed when first read, from a copy of this walk's samples (the ground reactions
    of a sampled walk cost more than integrating it)."""
    from gaitcore.hybrid import simulate as sim

    stepped = on_step is not None
    code, t, x, foot_final, rec, smp = run(model, q0, dq0, terrain, controller, steps,
                                           t_max, foot, rule, rtol, atol, sample_dt, on_step)
    status = sim.WalkStatus(_STATUS_ORDER[code])
    n, m = q0.size, n_motors(model)
    records = _records(model, rec, n, q0, dq0)
    k_last = len(records) if status is not sim.WalkStatus.INVALID_IMPACT else len(records) - 1
    if code == kernel.LIFTED_OFF:
        message = sim.lift_message(k_last)
    else:
        message = _message(model, terrain, rule, status, code == kernel.TRIPPED_INSIDE,
                           k_last, t, x, foot_final, t_max, steps, records)
    if not stepped and controller is not None and hasattr(controller, "on_step"):
        controller.on_step(min(k_last, steps - 1), t, x[:n], x[n:])
    u = smp[:, 4:4 + m].copy()
    qs, dqs = smp[:, 4 + m:4 + m + n], smp[:, 4 + m + n:]
    step = smp[:, 1].astype(int)
    kept = smp.copy()  # the deferred fields' samples: the caller may write into its own
    return sim.simulation_of(
        status=status, message=message, steps=tuple(records), t=smp[:, 0], q=qs, dq=dqs,
        torque=u[:, 0].copy(), energy=sim.Deferred(_energy, model, kept, n, m), step=step,
        stance_foot=smp[:, 2:4], q_final=x[:n].copy(), dq_final=x[n:].copy(),
        stance_foot_final=foot_final, t_final=float(t), torques=u,
        ground_reaction=sim.Deferred(_ground_reaction, model, kept, n, m),
        outputs=outputs_of(controller, qs, dqs, step))


def _energy(model: CompassGait | Walker, smp: np.ndarray, n: int, m: int) -> np.ndarray:
    """The samples' energies, from the kernel's sample rows ``smp``."""
    feet = smp[:, 2:4]
    return model.energy(smp[:, 4 + m:4 + m + n], smp[:, 4 + m + n:], feet[:, 1])


def _ground_reaction(model: CompassGait | Walker, smp: np.ndarray, n: int, m: int
                     ) -> np.ndarray:
    """The samples' ground reactions, from the kernel's sample rows ``smp``."""
    return ground_reactions(model, smp[:, 4 + m:4 + m + n], smp[:, 4 + m + n:],
                            smp[:, 4:4 + m].copy())


def _records(model: CompassGait | Walker, rec: np.ndarray, n: int, q0: np.ndarray,
             dq0: np.ndarray) -> list:
    """The :class:`StepRecord` of every completed row of the kernel's records.

    The rows are this call's own array (a boolean index copies), so the records hold views
    of its disjoint slices, as good as copies; each column's views are made in one go
    (``list`` of a 2-D array) and the records built by :func:`step_records`, a few
    microseconds a step less than slicing row by row and calling the constructor."""
    from gaitcore.hybrid.simulate import step_records

    done = rec[~np.isnan(rec[:, 0])]
    if not done.size:
        return []
    pre, post = done[:, 5:5 + 2 * n], done[:, 5 + 2 * n:5 + 4 * n]
    lost = (model.kinetic_energy(pre[:, :n], pre[:, n:])
            - model.kinetic_energy(post[:, :n], post[:, n:]))
    t = done[:, 0].tolist()
    feet, holds, q_pre, dq_pre, q_post, dq_post, impulse = map(list, (
        done[:, 1:3], done[:, 3:5], pre[:, :n], pre[:, n:], post[:, :n], post[:, n:],
        done[:, 5 + 4 * n:7 + 4 * n]))
    return step_records(range(len(t)), [0.0, *t[:-1]], t, feet, holds,
                        [q0, *q_post[:-1]], [dq0, *dq_post[:-1]], q_pre, dq_pre, q_post,
                        dq_post, impulse, lost.tolist())


def _message(model, terrain, rule, status, inside, k, t, x, foot, t_max, steps, records) -> str:
    from gaitcore.hybrid import simulate as sim

    if status is sim.WalkStatus.STEPS_DONE:
        return f"completed {steps} steps"
    if status is sim.WalkStatus.STOPPED:
        return f"stopped at the start of step {k}"
    if status is sim.WalkStatus.INTEGRATION_FAILED:
        return f"step {k}: Required step size is less than spacing between numbers."
    if status is sim.WalkStatus.TIME_LIMIT:
        return f"reached t_max = {t_max} s during step {k}"
    ends = SwingEvents(model, terrain, foot, rule)  # built only for the messages that read it
    if status is sim.WalkStatus.FELL:
        return sim._fall_message(model, ends, x, k, rule)  # the hip (lift-off: above)
    if status is sim.WalkStatus.WALKED_BACKWARDS:
        return (f"step {k}: the stance leg stopped at q1 = {x[0]:.4f} rad and began "
                "to rotate backwards; the walker had too little energy to vault over")
    if status is sim.WalkStatus.INVALID_IMPACT:
        fx = float(records[-1].foothold[0])
        n = x.size // 2
        hit = impact_map(model, x[:n], x[n:], normal=terrain.normal(fx),
                         trailing_normal=terrain.normal(foot[0]))
        return f"step {k} at x = {fx:.4f} m: {hit.message}"
    if inside:
        return sim._scuff_message(ends, x, k)
    landing = sim._classify_landing(ends, x, k)
    return landing[1] if landing is not None else sim._scuff_message(ends, x, k)
