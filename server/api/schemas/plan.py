"""POST /api/plan and POST /api/plan/execute: footstep plans and their execution."""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any, Literal

import numpy as np
from pydantic import BaseModel, Field, model_validator

from gaitcore import (
    COSTS,
    PLANNERS,
    Execution,
    ExecutionStatus,
    FootholdRules,
    Goal,
    Plan,
    PlanStart,
    PlanStatus,
    PrimitiveLibrary,
)
from gaitcore.planning.execute import MAX_EXECUTED_STEPS
from server.api.schemas.common import Coordinate, Pair, Request
from server.api.schemas.library import MAX_CONFIGURATIONS, LibraryId
from server.api.schemas.terrain import FlatTerrain, TerrainSpec
from server.api.schemas.walker import WalkerSpec

# Literals of the core's names (pydantic documents each as an inline enum, which the UI
# reads); mypy cannot evaluate a Literal built at run time, so it checks them as str.
if TYPE_CHECKING:
    PlannerName = str
    CostName = str
    PlanStatusName = str
    ExecutionStatusName = str
else:
    PlannerName = Literal[PLANNERS]
    CostName = Literal[COSTS]
    PlanStatusName = Literal[tuple(s.value for s in PlanStatus)]
    ExecutionStatusName = Literal[tuple(s.value for s in ExecutionStatus)]
#: Largest node budget and time limit of one synchronous plan.
MAX_NODES = 200_000
SYNC_TIME_LIMIT = 10.0
MAX_GOAL_STEPS = 1000
#: The benchmark's start: 0.9 m of run-up, a flat 0.3 m stance.
START_X, START_STEP_LENGTH = -0.9, 0.3


@dataclass(frozen=True)
class StartRecipe:
    """A start to resolve against the library in the worker: a configuration index, or
    the configuration with these foot displacements; ``z`` None is the middle of the
    intersection of that configuration's periodic primitives' intervals."""

    x: float
    configuration: int | None
    step_length: float
    height_change: float
    z: float | None


class StartSpec(Request):
    """Where planning starts: stance foot at ``x``, the feet in a library configuration
    (by index, or by its step length and height change), entry speed ``z`` = θ̇⁺²."""

    x: Coordinate = Field(START_X, description="world x of the stance foot [m]")
    configuration: int | None = Field(None, ge=0, lt=MAX_CONFIGURATIONS,
                                      description="library configuration index")
    step_length: float | None = Field(None, gt=0.0, le=2.0,
                                      description=f"of the stance configuration [m]; default "
                                                  f"{START_STEP_LENGTH}")
    height_change: float | None = Field(None, ge=-1.0, le=1.0,
                                        description="of the stance configuration [m]; "
                                                    "default 0")
    z: float | None = Field(None, gt=0.0, le=1e3,
                            description="entry θ̇⁺² [rad²/s²]; default: the middle of the "
                                        "intersection of the intervals of the primitives "
                                        "that repeat the stance configuration")

    @model_validator(mode="after")
    def _one_configuration(self) -> StartSpec:
        if self.configuration is not None and (self.step_length is not None
                                               or self.height_change is not None):
            raise ValueError("give configuration or step_length/height_change, not both")
        return self

    def recipe(self) -> StartRecipe:
        return StartRecipe(self.x, self.configuration,
                           START_STEP_LENGTH if self.step_length is None else self.step_length,
                           0.0 if self.height_change is None else self.height_change, self.z)


class GoalSpec(Request):
    """Stop when the stance foot reaches ``x`` or after ``steps`` steps (at least one)."""

    x: Coordinate | None = Field(None, description="[m]")
    steps: int | None = Field(None, ge=1, le=MAX_GOAL_STEPS)

    @model_validator(mode="after")
    def _something(self) -> GoalSpec:
        if self.x is None and self.steps is None:
            raise ValueError("goal needs an x to reach or a number of steps")
        return self

    def build(self) -> Goal:
        return Goal(x=self.x, steps=self.steps)


class FootholdRulesSpec(Request):
    """What makes a foothold valid (gaitcore.FootholdRules) [m]."""

    edge_margin: float = Field(FootholdRules.edge_margin, ge=0.0, le=0.5,
                               description="landing point to every riser and gap")
    clearance: float = Field(FootholdRules.clearance, ge=0.0, le=0.5,
                             description="swing foot above the terrain ahead")
    min_step_length: float = Field(FootholdRules.min_step_length, ge=0.0, le=1.0,
                                   description="swing foot checked from this far ahead")
    height_tolerance: float = Field(FootholdRules.height_tolerance, ge=1e-9, le=0.1,
                                    description="landing height against the primitive's")

    def build(self) -> FootholdRules:
        return FootholdRules(**self.model_dump())


class PlanRequest(Request):
    """Plan footsteps with a primitive library over a terrain (gaitcore.plan)."""

    library: LibraryId = "default"
    model: WalkerSpec | None = Field(
        None, description="the walker meant to walk (any walker spec): a library made for "
                          "another walker is a 422 naming the library's; null: the "
                          "library's own walker")
    terrain: TerrainSpec = Field(default_factory=lambda: FlatTerrain(kind="flat"))
    start: StartSpec = Field(default_factory=StartSpec)
    goal: GoalSpec
    planner: PlannerName = "greedy"
    cost: CostName = "steps"
    rules: FootholdRulesSpec = Field(default_factory=FootholdRulesSpec)
    max_nodes: int = Field(MAX_NODES, ge=1, le=MAX_NODES, description="expansions at most")
    time_limit: float = Field(5.0, gt=0.0, le=SYNC_TIME_LIMIT,
                              description="planning wall-clock limit [s]")
    heuristic_weight: float = Field(2.0, gt=0.0, le=100.0,
                                    description="w in f = g + w h (1 is A*)")
    z_resolution: float = Field(0.01, gt=0.0, le=1.0,
                                description="relative speed below which nodes merge")

    def plan_options(self) -> dict[str, object]:
        """Keyword arguments of gaitcore.plan besides library, terrain, start and goal."""
        return dict(planner=self.planner, cost=self.cost, rules=self.rules.build(),
                    max_nodes=self.max_nodes, time_limit=self.time_limit,
                    heuristic_weight=self.heuristic_weight, z_resolution=self.z_resolution)


class ExecuteRequest(PlanRequest):
    """As POST /api/plan, then walked in the full simulation with a receding horizon
    (gaitcore.planning.execute); ``time_limit`` etc. apply to every replanning."""

    horizon: int | None = Field(None, ge=1, le=MAX_GOAL_STEPS,
                                description="steps planned ahead each cycle; null: to the goal")
    terrain_noise: float = Field(0.0, ge=0.0, le=0.1,
                                 description="σ of the simulated block heights' error [m] "
                                             "(blocks and stepping stones only)")
    velocity_noise: float = Field(0.0, ge=0.0, le=0.5,
                                  description="σ of each post-impact velocity's relative error")
    seed: int = Field(0, ge=0, le=2**32 - 1, description="of the disturbances")
    kp: float = Field(2500.0, ge=0.0, le=1e5, description="controller gain [1/s²]")
    kd: float = Field(100.0, ge=0.0, le=1e4, description="controller gain [1/s]")
    max_steps: int = Field(500, ge=1, le=MAX_EXECUTED_STEPS, description="cycles at most")
    sample_dt: float | None = Field(0.01, ge=1e-3, le=1.0,
                                    description="display sampling [s]; null: impacts only")
    job_time_limit: float | None = Field(None, gt=0.0, le=86_400.0,
                                         description="the job's wall-clock limit [s]; "
                                                     "default and maximum: the server's")

    def execute_options(self) -> dict[str, object]:
        """Keyword arguments of gaitcore.execute besides library, terrain, start and goal."""
        o = self.plan_options()
        return dict(planner=o.pop("planner"), cost=o.pop("cost"), rules=o.pop("rules"),
                    plan_options=o, horizon=self.horizon, kp=self.kp, kd=self.kd,
                    terrain_noise=self.terrain_noise, velocity_noise=self.velocity_noise,
                    seed=self.seed, max_steps=self.max_steps, sample_dt=self.sample_dt)


class ResolvedStart(BaseModel):
    x: float = Field(description="[m]")
    configuration: int
    step_length: float = Field(description="of the stance configuration [m]")
    height_change: float = Field(description="[m]")
    z: float = Field(description="entry θ̇⁺² [rad²/s²]")


class GoalOut(BaseModel):
    x: float | None
    steps: int | None


class PlanResult(BaseModel):
    """A plan (gaitcore.Plan): one array entry per step unless noted."""

    result_id: str = Field(description="GET /api/results/{result_id}.json or .csv (a row "
                                       "per step)")
    library: str
    status: PlanStatusName
    message: str
    ok: bool = Field(description="status is success")
    planner: PlannerName
    cost_kind: CostName
    start: ResolvedStart
    goal: GoalOut
    primitives: list[int] = Field(description="library primitive of each step")
    footholds: list[Pair] = Field(description="(x, y) [m]: the start's stance foot, then "
                                              "where each step lands (one more than steps)")
    z_plus: list[float] = Field(description="entry θ̇² of each step [rad²/s²]")
    z_minus: list[float] = Field(description="θ̇² just before each impact [rad²/s²]")
    energy: list[float] = Field(description="predicted energy just before each impact [J]")
    step_times: list[float] = Field(description="[s]")
    total_time: float = Field(description="[s]")
    intervals: list[tuple[float, float | None]] = Field(
        description="each step's admissible entry interval [z_lo, z_hi] (null: unbounded)")
    configurations: list[Pair] = Field(description="(step_length, height_change) landed in")
    shapes: list[int] = Field(description="index into the library's spec.shapes")
    cost: float
    nodes_expanded: int
    wall_time: float = Field(description="planning time [s]")
    entry_interval: tuple[float | None, float | None] = Field(
        description="first-step entry speeds from which the whole sequence is feasible "
                    "(backward recursion); null when unbounded or no steps")

    @classmethod
    def from_core(cls, p: Plan, lib: PrimitiveLibrary, library_id: str, start: PlanStart,
                  goal: GoalSpec, result_id: str) -> PlanResult:
        """A plan: gaitcore.Plan's fields and per-step library data."""
        ks = p.primitives
        return cls.model_validate({
            "result_id": result_id, "library": library_id, "status": p.status.value,
            "message": p.message, "ok": p.ok, "planner": p.planner, "cost_kind": p.cost_kind,
            "start": resolved_start(lib, start), "goal": goal.model_dump(),
            "primitives": ks.tolist(), "footholds": _pairs(p.footholds),
            "z_plus": p.z_plus.tolist(), "z_minus": p.z_minus.tolist(),
            "energy": p.energy.tolist(), "step_times": p.step_times.tolist(),
            "total_time": p.total_time,
            "intervals": [[float(lib.z_lo[k]), _finite(lib.z_hi[k])] for k in ks],
            "configurations": _pairs(lib.configurations[lib.end[ks]]),
            "shapes": lib.shape[ks].tolist(), "cost": p.cost, "nodes_expanded": p.nodes_expanded,
            "wall_time": p.wall_time, "entry_interval": [_finite(v) for v in p.entry_interval],
        })


class ExecutedStepOut(BaseModel):
    index: int
    primitive: int
    predicted_theta_dot: float = Field(description="θ̇⁻ at the impact, closed form [rad/s]")
    simulated_theta_dot: float = Field(description="the same in the full simulation")
    speed_error: float = Field(description="|simulated − predicted| / predicted")
    planned_foothold: Pair
    foothold: Pair = Field(description="where the foot landed [m]")
    plan_steps: int = Field(description="steps of the plan made before this step")
    plan_nodes: int
    plan_wall_time: float = Field(description="[s]")


class ExecutionResult(BaseModel):
    """Receding-horizon execution (gaitcore.Execution); the walk plays in the 3D view
    (POST /api/viz/show) and its samples are the CSV."""

    result_id: str
    library: str
    status: ExecutionStatusName
    message: str
    ok: bool
    planner: PlannerName
    horizon: int | None
    start: ResolvedStart
    goal: GoalOut
    steps: list[ExecutedStepOut]
    footholds: list[Pair] = Field(description="walked, from the start")
    max_speed_error: float
    terrain: dict[str, object] = Field(description="the simulated terrain (with noise)")
    duration: float = Field(description="simulated time [s]")

    @classmethod
    def from_core(cls, run: Execution, lib: PrimitiveLibrary, library_id: str, start: PlanStart,
                  goal: GoalSpec, planner: str, horizon: int | None,
                  result_id: str) -> ExecutionResult:
        """A receding-horizon execution: predicted against simulated, step by step."""
        return cls.model_validate({
            "result_id": result_id, "library": library_id, "status": run.status.value,
            "message": run.message, "ok": run.ok, "planner": planner, "horizon": horizon,
            "start": resolved_start(lib, start), "goal": goal.model_dump(),
            "steps": [{"index": s.index, "primitive": s.primitive,
                       "predicted_theta_dot": s.predicted_theta_dot,
                       "simulated_theta_dot": s.simulated_theta_dot,
                       "speed_error": s.speed_error,
                       "planned_foothold": s.planned_foothold.tolist(),
                       "foothold": s.foothold.tolist(), "plan_steps": s.plan_steps,
                       "plan_nodes": s.plan_nodes, "plan_wall_time": s.plan_wall_time}
                      for s in run.steps],
            "footholds": _pairs(run.footholds), "max_speed_error": run.max_speed_error,
            "terrain": run.terrain.to_dict(), "duration": run.simulation.t_final,
        })


def resolved_start(lib: PrimitiveLibrary, start: PlanStart) -> dict[str, Any]:
    """A start in the library's terms: its configuration's step length and height."""
    length, height = lib.configurations[start.configuration]
    return {"x": start.x, "configuration": int(start.configuration),
            "step_length": float(length), "height_change": float(height), "z": start.z}


def _finite(v: float) -> float | None:
    return float(v) if math.isfinite(v) else None


def _pairs(a: np.ndarray) -> list[list[float]]:
    return np.asarray(a, dtype=float).reshape(-1, 2).tolist()


class NamedOption(BaseModel):
    name: str
    description: str


class PlannerOptions(BaseModel):
    planners: list[NamedOption]
    costs: list[NamedOption]
