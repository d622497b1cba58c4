"""POST /api/simulate: a hybrid simulation of any walker, its steps and its display samples.

The walker is any ``WalkerSpec`` (server.api.schemas.walker). A compass gait (the presets
``seed``, ``goswami``, ``heavy_hip`` or compass parameters) walks through gaitcore's
``CompassGait`` closed forms and answers exactly as it always has; the new fields of a
response (``walker``, ``trajectory.u``, the steps' ``theta_start``/``theta_dot_start``)
are absent for it, except ``theta_start``/``theta_dot_start`` under an ``hzd``
controller. Any other walker (``three_link``, ``rabbit``, links, a URDF) walks as a
``gaitcore.Walker``: its states are lists of its ``n`` coordinates, ``model`` in the
response is its ``links`` form (enough to draw it), ``walker`` names its joints and motors
and ``trajectory.u`` holds every motor's torque.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING, Any, Literal

import numpy as np
import orjson
from pydantic import BaseModel, Field, model_validator

from gaitcore import (
    CompassGait,
    GuardRule,
    HZDController,
    Simulation,
    StepRecord,
    Terrain,
    Walker,
    WalkStatus,
    resolved_ground_reaction,
    to_drake,
)
from gaitcore.hybrid.simulate import MAX_TIME
from server.api.schemas.common import (
    Coordinate,
    ModelParameters,
    Pair,
    Request,
    compass_of,
    is_compass,
    model_out,
)
from server.api.schemas.controller import (
    CONSTRAINT_KINDS,
    ControllerSpec,
    JointPDController,
    PassiveController,
)
from server.api.schemas.state import WalkerState, check_length
from server.api.schemas.terrain import FlatTerrain, TerrainSpec
from server.api.schemas.walker import (
    WalkerSpec,
    build_walker,
    walker_form,
)

#: Steps one synchronous request may ask for; more run as a job.
SYNC_MAX_STEPS = 100
#: Display samples one simulation may produce (bounds the response and the cache).
MAX_SAMPLES = 100_000
DEFAULT_SAMPLE_DT = 0.01

# Literals of the core's names (pydantic documents each as an inline enum, which the UI
# reads); mypy cannot evaluate a Literal built at run time, so it checks them as str.
if TYPE_CHECKING:
    StatusName = str
else:
    StatusName = Literal[tuple(s.value for s in WalkStatus)]


class GuardRuleSpec(Request):
    """When a foot strike counts and when the walker has fallen (gaitcore.GuardRule)."""

    min_step_length: float = Field(GuardRule.min_step_length, ge=0.0, le=10.0,
                                   description="swing foot ahead of the stance foot [m]")
    min_hip_height: float = Field(GuardRule.min_hip_height, ge=0.0, le=10.0,
                                  description="fallen when the hip is this low [m]")

    def build(self) -> GuardRule:
        return GuardRule(**self.model_dump())


class ConstraintStart(Request):
    """Start on the constraint controller's first constraint at its first phase θ0:
    ``q = Φ(θ0)``, ``q̇ = Φ'(θ0) √z0`` (gaitcore.on_constraint_state) — for an
    impact-invariant (HZD) gait, a start on its orbit."""

    on_constraint: Literal[True]
    z0: float | None = Field(None, gt=0.0, le=1e4,
                             description="θ̇0² [rad²/s²]; default: the restricted fixed point "
                                         "Z* of the first constraint (then the second)")


def build_model_of(spec: Any) -> CompassGait | Walker:
    """A compass spec's ``CompassGait`` (its closed forms), any other's ``Walker``."""
    compass = compass_of(spec)
    return build_walker(spec) if compass is None else compass


class SimulateRequest(Request):
    """A walk of any walker from ``state`` (or ``start``) for up to ``steps`` foot strikes
    (gaitcore.hybrid.simulate)."""

    model: WalkerSpec = "goswami"
    state: WalkerState | None = Field(None, description="initial state, usually just after "
                                                        "an impact; give this or start")
    start: ConstraintStart | None = Field(
        None, description="or start on the first constraint of a 'vhc' or 'hzd' controller")
    terrain: TerrainSpec = Field(default_factory=lambda: FlatTerrain(kind="flat"))
    controller: ControllerSpec = Field(default_factory=lambda: PassiveController(kind="passive"))
    steps: int = Field(10, ge=1, le=SYNC_MAX_STEPS,
                       description=f"foot strikes to simulate (more than {SYNC_MAX_STEPS}: "
                                   "POST /api/jobs/simulate)")
    t_max: float | None = Field(None, gt=0.0, le=MAX_TIME,
                                description="simulated-time limit [s]; default 10 s a step")
    stance_foot_x: Coordinate = Field(0.0, description="world x of the initial stance foot")
    rule: GuardRuleSpec = Field(default_factory=GuardRuleSpec)
    rtol: float = Field(1e-10, ge=1e-12, le=1e-3, description="integrator relative tolerance")
    atol: float = Field(1e-12, ge=1e-14, le=1e-3, description="integrator absolute tolerance")
    sample_dt: float | None = Field(
        DEFAULT_SAMPLE_DT, ge=1e-3, le=10.0,
        description=f"display sampling period [s]; null keeps impact states only. The "
                    f"default, {DEFAULT_SAMPLE_DT} s, is coarsened so that at most "
                    f"{MAX_SAMPLES} samples can be produced; a value given explicitly must "
                    f"satisfy t_max / sample_dt ≤ {MAX_SAMPLES}.")

    @property
    def effective_t_max(self) -> float:
        return min(MAX_TIME, 10.0 * self.steps) if self.t_max is None else self.t_max

    @model_validator(mode="after")
    def _one_start(self) -> SimulateRequest:
        if (self.state is None) == (self.start is None):
            raise ValueError("give exactly one of state and start")
        if self.start is not None and self.controller.kind not in CONSTRAINT_KINDS:
            raise ValueError("start.on_constraint needs a controller of kind 'vhc' or 'hzd' "
                             "(the constraint to start on)")
        return self

    @model_validator(mode="after")
    def _fits_the_walker(self) -> SimulateRequest:
        if is_compass(self.model):
            return self
        if self.state is not None and self.state.convention == "drake":
            raise ValueError("state.convention 'drake' (Drake's absolute leg angles) is the "
                             "compass gait's only: give this walker's own coordinates, "
                             "{\"convention\": \"seed\", \"q\": [...], \"dq\": [...]}")
        if self.controller.kind == "vhc":
            raise ValueError("controller.kind 'vhc' (y = q2 − φ(q1)) is the compass gait's "
                             "only: use kind 'hzd' with this walker's outputs (the "
                             "'constraint' of a POST /api/gaits/optimize result)")
        return self

    @model_validator(mode="after")
    def _bounded_samples(self) -> SimulateRequest:
        if self.sample_dt is None:
            return self
        t_max = self.effective_t_max
        if t_max / self.sample_dt > MAX_SAMPLES:
            if "sample_dt" in self.model_fields_set:
                raise ValueError(
                    f"sample_dt = {self.sample_dt} s over t_max = {t_max:g} s could give "
                    f"{math.ceil(t_max / self.sample_dt)} samples, more than {MAX_SAMPLES}: "
                    f"use sample_dt ≥ {t_max / MAX_SAMPLES:.4g} s, a smaller t_max, or null")
            self.sample_dt = t_max / MAX_SAMPLES
        return self

    def task_args(self, result_id: str) -> tuple[Any, ...]:
        """The arguments of :func:`server.compute.tasks.walks.run_simulation`, the same for
        the HTTP routes and the command line. Raises gaitcore's ValueError for input only
        it can judge (the routes turn it into a 422)."""
        from server.compute.recipes import OnConstraintStart

        model = build_model_of(self.model)
        terrain = self.terrain.build()
        start: Any
        if self.start is not None:
            controller: Any = self.controller.build(model)
            start = OnConstraintStart(controller.constraint_for(0),
                                      controller.constraint_for(1), self.start.z0)
        else:
            assert self.state is not None
            start = self.state.seed()
            n = 2 if isinstance(model, CompassGait) else model.n
            check_length(start[0], n, self.model if isinstance(self.model, str)
                         else getattr(model, "name", "compass"))
            controller = (self.controller.build(model, start[0])
                          if isinstance(self.controller, JointPDController)
                          else self.controller.build(model))
        request = self.model_dump(mode="json", exclude_unset=True)
        return model, start, terrain, controller, self.core_options(), request, result_id

    def core_options(self) -> dict[str, Any]:
        """Keyword arguments of gaitcore.hybrid.simulate besides model, state and controller."""
        return dict(steps=self.steps, t_max=self.effective_t_max,
                    stance_foot_x=self.stance_foot_x, rule=self.rule.build(), rtol=self.rtol,
                    atol=self.atol, sample_dt=self.sample_dt)


def _absent(value: object) -> bool:
    """A field the response leaves out (kept off compass walks, byte-identical to before)."""
    return value is None


#: A state of ``n`` numbers (a compass gait's two).
Vector = list[float]


class StepOut(BaseModel):
    """One swing phase and the foot strike that ended it (gaitcore.StepRecord)."""

    index: int
    t_start: float = Field(description="[s]")
    t_impact: float = Field(description="[s]")
    duration: float = Field(description="[s]")
    stance_foot: Pair = Field(description="world (x, y) [m]")
    foothold: Pair = Field(description="world (x, y) where the swing foot landed [m]")
    step_length: float = Field(description="distance between the feet at impact [m]")
    step_dx: float
    step_dy: float
    q_start: Vector = Field(description="the n coordinates at the step's start [rad]")
    dq_start: Vector = Field(description="[rad/s]")
    q_pre: Vector = Field(description="just before the foot strike [rad]")
    dq_pre: Vector
    q_post: Vector = Field(description="just after it, relabelled [rad]")
    dq_post: Vector
    impulse: Pair = Field(description="ground impulse on the landing foot, world [N·s]")
    energy_lost: float = Field(description="kinetic energy lost at impact [J]")
    theta_start: float | None = Field(
        None, exclude_if=_absent,
        description="hzd controller only: the phase θ = c q of the step's constraint at the "
                    "step's start [rad]")
    theta_dot_start: float | None = Field(
        None, exclude_if=_absent,
        description="hzd controller only: its rate θ̇ = c q̇ at the step's start (θ̇⁺ₖ) [rad/s]")


class FinalState(BaseModel):
    """Where the run stopped (post-impact after a completed step)."""

    q: Vector
    dq: Vector
    drake_state: tuple[float, float, float, float] | None = Field(
        description="Drake's [θ_st, θ_sw, θ̇_st, θ̇_sw] of a compass gait; null for any "
                    "other walker")
    stance_foot: Pair
    t: float


class Trajectory(BaseModel):
    """Display samples, one entry per sample time (both sides of every impact included)."""

    t: list[float]
    step: list[int]
    q: list[Vector] = Field(description="the n coordinates per sample [rad]")
    dq: list[Vector] = Field(description="[rad/s]")
    torque: list[float] = Field(description="the first motor's torque (the compass gait's "
                                            "hip) [N·m]")
    u: list[Vector] | None = Field(
        None, exclude_if=_absent,
        description="every motor's torque, m numbers per sample in walker.motors' order "
                    "[N·m]; absent for a compass gait (its one motor is torque)")
    energy: list[float] = Field(description="total mechanical energy [J]")
    stance_foot: list[Pair]
    ground_reaction: list[Pair] | None = Field(
        None, description="force of the ground on the stance foot (F_x, F_y) [N], world frame "
                          "(x forward, y up)")
    normal_force: list[float] | None = Field(
        None, description="the ground reaction along the terrain's upward normal under the "
                          "stance foot, F_n [N]")
    tangential_force: list[float] | None = Field(
        None, description="the ground reaction along the terrain, forward, F_t [N]")
    friction_ratio: list[float | None] | None = Field(
        None, description="|F_t| / F_n, the least friction coefficient that holds the stance "
                          "foot [-]; null where F_n ≤ 0")
    outputs: list[list[float]] | None = Field(
        None, description="tracking error of the constraint controller, one row per sample: "
                          "y = q2 − φ(q1) [rad] ('vhc'), y = H₀ q − h_d(θ), m numbers ('hzd'); "
                          "null for other controllers")


class WalkerLabels(BaseModel):
    """Names to label a walk's plots by (any walker but the compass gait)."""

    name: str
    joints: list[str] = Field(description="the n coordinates' joint names, in q's order")
    motors: list[str] = Field(description="the m motors' joint names, in u's order")


def walker_labels(walker: Walker) -> WalkerLabels:
    """The walker's name and its joints' and motors' names (a link's name where its joint
    has none)."""
    names = [k.joint_name or k.name for k in walker.links]
    return WalkerLabels.model_construct(name=walker.name, joints=names,
                                        motors=[names[j] for j in walker.actuated])


class SimulateResult(BaseModel):
    """The outcome of a simulation: how it ended, every step, the samples."""

    result_id: str = Field(description="GET /api/results/{result_id}.json or .csv")
    status: StatusName
    message: str
    ok: bool = Field(description="status is steps_done")
    model: ModelParameters | dict[str, Any] = Field(
        description="a compass gait's parameters; any other walker's 'links' form "
                    "(LinksWalker: what the walk is drawn from; its numbers are the walker's "
                    "own, also beyond the form's input bounds)")
    walker: WalkerLabels | None = Field(
        None, exclude_if=_absent, description="absent for a compass gait")
    terrain: dict[str, Any] = Field(description="the terrain as gaitcore's Terrain.to_dict")
    steps: list[StepOut]
    final: FinalState
    trajectory: Trajectory
    request: dict[str, Any] | None = Field(
        default=None, description="the request that produced this walk (model, controller, "
                                  "start, terrain, steps): POST it again to reproduce the run")


#: What the response body's encoder takes: numpy arrays (and their scalars) as JSON
#: arrays and numbers, NaN and ±∞ as null — what pydantic's serializer writes for the
#: same numbers (``ser_json_inf_nan="null"``), without a Python list per row.
_NUMPY = orjson.OPT_SERIALIZE_NUMPY


def _rows(a: np.ndarray, width: int | None = None) -> np.ndarray:
    """An array as the encoder takes it: float64, C-contiguous, ``(N, width)`` if given."""
    a = np.ascontiguousarray(a, dtype=float)
    return a if width is None else a.reshape(-1, width)


def _floats(a: np.ndarray) -> list[float]:
    """A short vector (a state, a point) as floats: cheaper than an array for a few."""
    return np.asarray(a, dtype=float).tolist()


def _step(rec: StepRecord, phase: Any) -> dict[str, Any]:
    """One :class:`StepOut`, field by field; ``phase`` (the step's
    ``VirtualConstraint``) adds θ, θ̇."""
    out: dict[str, Any] = {
        "index": int(rec.index), "t_start": float(rec.t_start),
        "t_impact": float(rec.t_impact), "duration": float(rec.duration),
        "stance_foot": _floats(rec.stance_foot), "foothold": _floats(rec.foothold),
        "step_length": float(rec.step_length), "step_dx": float(rec.step_dx),
        "step_dy": float(rec.step_dy),
        **{name: _floats(getattr(rec, name)) for name in (
            "q_start", "dq_start", "q_pre", "dq_pre", "q_post", "dq_post")},
        "impulse": _floats(rec.impulse), "energy_lost": float(rec.energy_lost)}
    if phase is not None:
        out["theta_start"] = float(phase.phase(rec.q_start))
        out["theta_dot_start"] = float(phase.phase(rec.dq_start))
    return out


def _trajectory(sim: Simulation, terrain: Terrain, compass: bool) -> dict[str, Any]:
    """The :class:`Trajectory` of a walk, field by field, as arrays."""
    assert sim.torques is not None  # Simulation.__post_init__
    contact: dict[str, Any] = {"normal_force": None, "tangential_force": None,
                               "friction_ratio": None}
    if sim.ground_reaction is not None:
        r = resolved_ground_reaction(sim, terrain)
        # |F_t| / F_n is NaN where F_n ≤ 0: null, as the field documents.
        contact = {"normal_force": _rows(r.normal), "tangential_force": _rows(r.tangential),
                   "friction_ratio": _rows(r.ratio)}
    out: dict[str, Any] = {
        "t": _rows(sim.t), "step": np.ascontiguousarray(sim.step, dtype=np.int64),
        "q": _rows(sim.q), "dq": _rows(sim.dq), "torque": _rows(sim.torque)}
    if not compass:
        out["u"] = _rows(sim.torques)
    out |= {"energy": _rows(sim.energy), "stance_foot": _rows(sim.stance_foot, 2),
            "ground_reaction": (None if sim.ground_reaction is None
                                else _rows(sim.ground_reaction, 2)),
            **contact, "outputs": None if sim.outputs is None else _rows(sim.outputs)}
    return out


def simulation_json(sim: Simulation, model: CompassGait | Walker, terrain: Terrain,
                    result_id: str, request: dict[str, Any] | None = None,
                    controller: object = None) -> bytes:
    """A simulation's response body, the JSON of a :class:`SimulateResult` (its fields in
    their order, those absent for a compass gait left out), encoded straight from the
    walk's arrays: gaitcore made them and the request was validated at the boundary, so
    nothing is validated again, and no number becomes a Python object on the way.
    ``controller`` (the one that ran) adds each step's phase under an ``HZDController``."""
    compass = isinstance(model, CompassGait)
    phases: list[Any] = [None] * len(sim.steps)
    if isinstance(controller, HZDController):
        cs = controller.constraints
        phases = [cs[min(k, len(cs) - 1)] for k in range(len(sim.steps))]
    body: dict[str, Any] = {"result_id": result_id, "status": sim.status.value,
                            "message": sim.message, "ok": bool(sim.ok)}
    if isinstance(model, CompassGait):
        body["model"] = model_out(model).model_dump(mode="json")
    else:
        body["model"] = walker_form(model).model_dump(mode="json")
        body["walker"] = walker_labels(model).model_dump(mode="json")
    body |= {
        "terrain": terrain.to_dict(),
        "steps": [_step(r, p) for r, p in zip(sim.steps, phases, strict=True)],
        "final": {"q": _rows(sim.q_final), "dq": _rows(sim.dq_final),
                  "drake_state": (_rows(to_drake(sim.q_final, sim.dq_final)) if compass
                                  else None),
                  "stance_foot": _rows(sim.stance_foot_final), "t": float(sim.t_final)},
        "trajectory": _trajectory(sim, terrain, compass),
        "request": request}
    return orjson.dumps(body, option=_NUMPY)
