"""The compiled engine's :class:`Simulation`, field by field, bit for bit, against the
result built from the same kernel output by the formulas the engine used before it
deferred ``energy`` and ``ground_reaction`` and built its records and problem arrays
faster: the walker's energy and ground reaction at every sample, the records through
``StepRecord``'s own constructor, the problem arrays built afresh.

Any change of a value, a dtype, a shape, a type or a field's order fails here; so does a
deferred field that reads samples the caller has written into, or one that leaks out of
a pickle, ``dataclasses.replace`` or ``repr``.
"""

from __future__ import annotations

import dataclasses
import pickle

import numpy as np
import pytest

from gaitcore import (
    CompassGait,
    GuardRule,
    JointPD,
    Slope,
    WalkStatus,
    from_drake,
    hzd_gait,
    simulate,
    walker_preset,
)
from gaitcore.hybrid import compiled, kernel
from gaitcore.hybrid.compass_kernel import compass_params
from gaitcore.hybrid.controllers import controller_arrays, general_controller_arrays
from gaitcore.hybrid.simulate import Simulation, StepRecord
from gaitcore.hybrid.terrain_kernel import terrain_arrays
from gaitcore.hybrid.walk_data import general, ground_reactions, n_motors, outputs_of
from gaitcore.hybrid.walker_kernel import check_kind, walker_params
from gaitcore.model.walker import Walker
from tests.reference import PASSIVE_FIXED_POINT

GOSWAMI = CompassGait.goswami()
SLOPE = Slope(0.0525)
CYCLE = from_drake(PASSIVE_FIXED_POINT)
RABBIT_START = (np.array([1.17623637, 0.4398121, -3.08699952, 3.33014533, -0.01716519]),
                np.array([2.93974809, -3.79116181, 1.10894159, -0.94909095, 2.91325827]))
RABBIT_PD = dict(target=(-0.36, -3.196, 3.096, -0.51), kp=(160.0, 226.0, 274.0, 464.0),
                 kd=(49.0, 17.6, 13.8, 38.3))
FIELDS = [f.name for f in dataclasses.fields(Simulation)]
RECORD_FIELDS = [f.name for f in dataclasses.fields(StepRecord)]


def _walks() -> dict[str, tuple]:
    """``name -> (model, q0, dq0, simulate keywords)``: the compass gait passive (the
    benchmark's impact-only walk and the HTTP API's sampled one; with the lift-off
    check, on the general walker), under a constraint controller and a hip PD law
    (which walks a step and trips), a fall, a walk that tips back, RABBIT under a joint
    PD law, and stepped walks (``on_step``: one kernel call a step)."""
    gait = hzd_gait("flat")
    rabbit = walker_preset("rabbit")
    api = from_drake([0.0, 0.0, 0.4, -2.0])
    return {
        "passive impacts only": (GOSWAMI, *CYCLE, dict(terrain=SLOPE, steps=20,
                                                      sample_dt=None)),
        "passive api walk": (GOSWAMI, *api, dict(terrain=SLOPE, steps=10)),
        "vhc": (gait.model, *gait.initial_state(), dict(controller=gait.controller(),
                                                       steps=4)),
        "vhc stepped": (gait.model, *gait.initial_state(),
                        dict(controller=gait.controller(), steps=3,
                             on_step=lambda *_: True)),
        "hip pd": (GOSWAMI, *CYCLE, dict(terrain=SLOPE, steps=3,
                                        controller=JointPD(target=-2.4, kp=2.0, kd=0.2))),
        "fall": (GOSWAMI, np.array([1.3, -2.6]), np.array([3.0, 0.0]), dict(steps=3)),
        "backwards": (GOSWAMI, np.array([1.4, -2.8]), np.array([0.2, -0.3]), dict(steps=3)),
        "passive lift-off check": (GOSWAMI, *CYCLE,
                                   dict(terrain=SLOPE, steps=3,
                                        rule=GuardRule(check_lift_off=True))),
        "rabbit pd": (rabbit, *RABBIT_START, dict(controller=JointPD(**RABBIT_PD),
                                                  steps=4)),
        "rabbit pd stepped": (rabbit, *RABBIT_START,
                              dict(controller=JointPD(**RABBIT_PD), steps=3,
                                   on_step=lambda *_: True)),
    }


WALKS = _walks()


def _old_problem(model, terrain, controller, rule: GuardRule) -> tuple:
    """The kernel's problem tuple, every array built afresh."""
    lift = rule.lift_off(model)
    rule_arr = np.array([rule.min_step_length, rule.min_hip_height,
                         float(rule.check_swing_path), float(lift)])
    if isinstance(model, CompassGait) and lift:
        model = general(model)
    if isinstance(model, Walker):
        return (check_kind(walker_params(model)), general_controller_arrays(model, controller),
                terrain_arrays(terrain), rule_arr)
    return (check_kind(compass_params(model)), controller_arrays(controller),
            terrain_arrays(terrain), rule_arr)


def _old_records(model, rec: np.ndarray, n: int, q0: np.ndarray, dq0: np.ndarray) -> list:
    """The records through ``StepRecord``'s constructor, row by row."""
    done = rec[~np.isnan(rec[:, 0])]
    if not done.size:
        return []
    pre, post = done[:, 5:5 + 2 * n], done[:, 5 + 2 * n:5 + 4 * n]
    lost = (model.kinetic_energy(pre[:, :n], pre[:, n:])
            - model.kinetic_energy(post[:, :n], post[:, n:])).tolist()
    t = done[:, 0].tolist()
    return [StepRecord(index=k, t_start=t[k - 1] if k else 0.0, t_impact=t[k],
                       stance_foot=done[k, 1:3], foothold=done[k, 3:5],
                       q_start=post[k - 1, :n] if k else q0,
                       dq_start=post[k - 1, n:] if k else dq0,
                       q_pre=pre[k, :n], dq_pre=pre[k, n:], q_post=post[k, :n],
                       dq_post=post[k, n:], impulse=done[k, 5 + 4 * n:7 + 4 * n],
                       energy_lost=lost[k])
            for k in range(done.shape[0])]


def _old_fields(model, q0, dq0, terrain, controller, steps, t_max, rule, raw) -> dict:
    """Every field from the kernel's raw output, as the engine computed it before."""
    code, t, x, foot_final, rec, smp = raw
    status = WalkStatus(compiled._STATUS_ORDER[code])
    n, m = q0.size, n_motors(model)
    records = _old_records(model, rec, n, q0, dq0)
    k_last = len(records) if status is not WalkStatus.INVALID_IMPACT else len(records) - 1
    message = compiled._message(model, terrain, rule, status,
                                code == kernel.TRIPPED_INSIDE, k_last, t, x, foot_final,
                                t_max, steps, records)
    u = smp[:, 4:4 + m].copy()
    qs, dqs = smp[:, 4 + m:4 + m + n], smp[:, 4 + m + n:]
    feet = smp[:, 2:4]
    step = smp[:, 1].astype(int)
    return dict(status=status, message=message, steps=tuple(records), t=smp[:, 0], q=qs,
                dq=dqs, torque=u[:, 0].copy(), energy=model.energy(qs, dqs, feet[:, 1]),
                step=step, stance_foot=feet, q_final=x[:n].copy(), dq_final=x[n:].copy(),
                stance_foot_final=foot_final, t_final=float(t), torques=u,
                ground_reaction=ground_reactions(model, qs, dqs, u),
                outputs=outputs_of(controller, qs, dqs, step))


def _assert_same(value, want, what: str) -> None:
    """The same type, and for arrays the same dtype, shape, writability and bytes."""
    assert type(value) is type(want), what
    if isinstance(want, np.ndarray):
        assert value.dtype == want.dtype and value.shape == want.shape, what
        assert value.flags.writeable == want.flags.writeable, what
        assert value.tobytes() == want.tobytes(), what
    elif isinstance(want, float):
        assert value == want or (value != value and want != want), what
    elif not isinstance(want, tuple):
        assert value == want, what


def _frozen_like(arr: np.ndarray, like: np.ndarray) -> np.ndarray:
    arr.flags.writeable = like.flags.writeable
    return arr


def _run(name: str, monkeypatch) -> tuple[Simulation, dict, tuple, tuple]:
    """The walk ``name`` and its fields the old way, from a copy of the raw output of
    the very kernel calls it made; the problem tuple of its first kernel call and the
    one built afresh before the walk (a constraint controller's index moves)."""
    model, q0, dq0, kw = WALKS[name]
    terrain, rule = kw.get("terrain", compiled.Flat()), kw.get("rule", GuardRule())
    fresh = _old_problem(model, terrain, kw.get("controller"), rule)
    raws, problems = [], []
    run, walk = compiled.run, kernel.walk

    def spy_run(*args, **kwargs):
        out = run(*args, **kwargs)
        raws.append(tuple(v.copy() if isinstance(v, np.ndarray) else v for v in out))
        return out

    def spy_walk(P, *args):
        problems.append(tuple(_frozen_like(a.copy(), a) for a in P))
        return walk(P, *args)

    monkeypatch.setattr(compiled, "run", spy_run)
    monkeypatch.setattr(kernel, "walk", spy_walk)
    sim = simulate(model, q0, dq0, **kw)
    assert len(raws) == 1
    controller = kw.get("controller")
    steps = kw["steps"]
    want = _old_fields(model, q0, dq0, terrain, controller, steps, min(3600.0, 10.0 * steps),
                       rule, raws[0])
    return sim, want, problems[0], fresh


@pytest.mark.parametrize("name", list(WALKS))
def test_every_field_is_the_one_the_old_formulas_give(name, monkeypatch):
    """Status, message, every record field (through the constructor), every sample
    array (the energy and ground reaction computed at once), the final state: the same
    types and bits; the problem arrays the kernel got are those built afresh."""
    sim, want, problem, fresh = _run(name, monkeypatch)
    assert type(sim) is Simulation and list(vars(sim)) == FIELDS
    for field in FIELDS:
        if field != "steps":
            _assert_same(getattr(sim, field), want[field], field)
    assert type(sim.steps) is tuple and len(sim.steps) == len(want["steps"])
    for rec, old in zip(sim.steps, want["steps"], strict=True):
        assert type(rec) is StepRecord and list(vars(rec)) == RECORD_FIELDS
        for field in RECORD_FIELDS:
            _assert_same(getattr(rec, field), getattr(old, field), f"steps.{field}")
    for got, arr in zip(problem, fresh, strict=True):
        _assert_same(got, arr, "problem")


def test_the_walks_cover_what_they_claim():
    """Statuses and controllers the walks above stand for (else they test less)."""
    sims = {name: simulate(m, q0, dq0, **kw) for name, (m, q0, dq0, kw) in WALKS.items()}
    assert sims["fall"].status is WalkStatus.FELL
    assert sims["backwards"].status is WalkStatus.WALKED_BACKWARDS
    assert sims["hip pd"].status is WalkStatus.TRIPPED and len(sims["hip pd"].steps) == 1
    assert abs(sims["hip pd"].torque).max() > 0.1
    assert all(s.ok for name, s in sims.items() if name not in ("fall", "backwards", "hip pd"))
    assert sims["vhc"].outputs is not None and sims["hip pd"].outputs is None
    assert sims["rabbit pd"].torques.shape[1] == 4 and len(sims["rabbit pd"].steps) == 4


def test_problem_arrays_are_fresh_copies_of_kept_ones():
    """``problem`` hands out copies: writing into one changes neither the next nor the
    walk; writable exactly where the kernel's types say (the compass gait's walker
    array), equal to arrays built afresh."""
    rule = GuardRule()
    for model in (GOSWAMI, walker_preset("rabbit")):
        first = compiled.problem(model, SLOPE, None, rule)
        fresh = _old_problem(model, SLOPE, None, rule)
        for arr in first:
            if arr.flags.writeable:
                arr[:] = 7.0
        again = compiled.problem(model, SLOPE, None, rule)
        for got, arr in zip(again, fresh, strict=True):
            _assert_same(got, arr, "problem")
    model, q0, dq0, kw = WALKS["passive impacts only"]
    a, b = simulate(model, q0, dq0, **kw), simulate(model, q0, dq0, **kw)
    assert a.q.tobytes() == b.q.tobytes()


def test_deferred_fields_read_the_walk_not_what_the_caller_wrote():
    """Writing into the samples before the first read of ``energy`` or
    ``ground_reaction`` changes neither: they are the walk's, as if computed at once."""
    model, q0, dq0, kw = WALKS["passive api walk"]
    sim, clean = simulate(model, q0, dq0, **kw), simulate(model, q0, dq0, **kw)
    for arr in (sim.q, sim.dq, sim.torques, sim.torque, sim.stance_foot, sim.t):
        arr[...] = 0.5
    _assert_same(sim.energy, clean.energy, "energy")
    _assert_same(sim.ground_reaction, clean.ground_reaction, "ground_reaction")
    assert sim.energy is sim.energy  # computed once, then kept


def test_deferred_fields_behave_as_plain_fields():
    """Pickling (results cross to and from worker processes), ``dataclasses.replace``,
    ``asdict``, ``repr``, frozenness and the class's defaults see the values."""
    model, q0, dq0, kw = WALKS["rabbit pd"]
    sim, ref = simulate(model, q0, dq0, **kw), simulate(model, q0, dq0, **kw)
    data = pickle.dumps(sim)
    assert b"Deferred" not in data
    back = pickle.loads(data)
    for field in FIELDS:
        if field != "steps":
            _assert_same(getattr(back, field), getattr(ref, field), field)
    copy = dataclasses.replace(simulate(model, q0, dq0, **kw), message="changed")
    assert copy.message == "changed"
    _assert_same(copy.energy, ref.energy, "energy")
    _assert_same(copy.ground_reaction, ref.ground_reaction, "ground_reaction")
    assert "Deferred" not in repr(simulate(model, q0, dq0, **kw))
    as_dict = dataclasses.asdict(simulate(model, q0, dq0, **kw))
    _assert_same(as_dict["ground_reaction"], ref.ground_reaction, "asdict")
    with pytest.raises(dataclasses.FrozenInstanceError):
        sim.energy = ref.energy  # type: ignore[misc]
    with pytest.raises(dataclasses.FrozenInstanceError):
        sim.ground_reaction = None  # type: ignore[misc]
    assert Simulation.ground_reaction is None
    with pytest.raises(AttributeError):
        Simulation.energy  # noqa: B018 - a field without a default, as before
    built = Simulation(**{f: getattr(ref, f) for f in FIELDS})  # the constructor as ever
    assert built.energy is ref.energy and built.ground_reaction is ref.ground_reaction
