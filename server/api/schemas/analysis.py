"""Analysis jobs (gaitcore.analysis): the bifurcation diagram of the passive gait, basins
of attraction of a limit cycle, and admissible-interval widths over Bézier shapes.

Every grid is an evenly spaced range (``start``, ``stop``, ``num``, as numpy.linspace).
The caps keep one job within minutes on one worker; each is named in its field's
description, and a request over one is a 422 naming the field.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING, Any, Literal

import numpy as np
from pydantic import BaseModel, Field, ValidationInfo, field_validator, model_validator

from gaitcore import (
    Basin,
    BifurcationDiagram,
    CompassGait,
    PeriodDoubling,
    SweepResult,
    SweepStatus,
)
from server.api.schemas.common import DrakeState, ModelParameters, Pair, Request, State
from server.api.schemas.jobs import TimeLimit
from server.api.schemas.simulate import StatusName
from server.api.schemas.walker import WalkerSpec

# Literals of the core's names (pydantic documents each as an inline enum, which the UI
# reads); mypy cannot evaluate a Literal built at run time, so it checks them as str.
if TYPE_CHECKING:
    SweepStatusName = str
else:
    SweepStatusName = Literal[tuple(s.value for s in SweepStatus)]

#: Slopes one bifurcation diagram walks at most, and steps in all (slopes × (transient +
#: record)): about 5 ms a step, so at most a couple of minutes.
MAX_SLOPES = 201
MAX_BIFURCATION_STEPS = 20_000
#: Points on one axis of a basin or shape grid.
MAX_AXIS = 101
#: Basin grid points, and points × steps (each walked by the batched simulator, about
#: 0.4 ms a state-step): at most about a minute.
MAX_BASIN_POINTS = 4096
MAX_BASIN_STATE_STEPS = 100_000

#: Why each analysis needs the compass gait, and what a general walker uses instead.
COMPASS_ANALYSES = {
    "bifurcation": (
        "the bifurcation diagram (gaitcore.bifurcation_diagram: the passive compass gait "
        "walked down a range of slopes)",
        "a general walker has no passive gait there to continue; its gait's stability is "
        "δ²Γ of its restricted return map (POST /api/gaits/optimize, then POST "
        "/api/zero-dynamics with that constraint)"),
    "basin": (
        "the basin of attraction (gaitcore.basin_of_attraction: post-impact states around "
        "the compass gait's limit cycle, walked by its batched simulator)",
        "for a general walker's gait use POST /api/zero-dynamics (its restricted return map "
        "and step_iterates from several entry speeds) or POST /api/simulate from states "
        "near it"),
    "shape_sweep": (
        "the shape sweep (gaitcore.shape_interval_widths: the two inner coefficients of the "
        "compass gait's Bézier step q2 = φ(q1))",
        "for a general walker edit its outputs' coefficients and read the admissible "
        "interval from POST /api/zero-dynamics (one Bézier per motor)"),
}
_COMPASS = ("a compass walker (a preset 'seed', 'goswami', 'heavy_hip' or compass "
            "parameters); any other is a 422 saying what to use instead")

#: The passive Goswami walker's fixed point on the 0.0525 rad slope (Drake's convention).
PASSIVE_FIXED_POINT = [-0.21877462, 0.32377462, 1.09286681, 0.37613459]


def _passive_guess() -> DrakeState:
    return DrakeState(convention="drake", x=list(PASSIVE_FIXED_POINT))


class _Range(Request):
    """``num`` evenly spaced values from ``start`` to ``stop`` (one value: ``start``)."""

    start: float
    stop: float
    num: int

    @model_validator(mode="after")
    def _spread(self) -> _Range:
        if self.num > 1 and self.start == self.stop:
            raise ValueError(f"a range of num = {self.num} values needs stop ≠ start, got "
                             f"both {self.start}")
        return self

    def values(self) -> np.ndarray:
        return np.linspace(self.start, self.stop, self.num)


class SlopeRange(_Range):
    """Slope angles walked in this order [rad] (descending slopes only: a passive gait)."""

    start: float = Field(gt=0.0, lt=math.pi / 4, description="first slope [rad], in (0, π/4)")
    stop: float = Field(gt=0.0, lt=math.pi / 4, description="last slope [rad], in (0, π/4)")
    num: int = Field(ge=1, le=MAX_SLOPES, description=f"slopes, at most {MAX_SLOPES}")


class RateOffsets(_Range):
    """Offsets from the cycle's post-impact rate [rad/s]."""

    start: float = Field(ge=-20.0, le=20.0, description="[rad/s], in [−20, 20]")
    stop: float = Field(ge=-20.0, le=20.0, description="[rad/s], in [−20, 20]")
    num: int = Field(ge=1, le=MAX_AXIS,
                     description=f"grid points on this axis, at most {MAX_AXIS} (and at most "
                                 f"{MAX_BASIN_POINTS} in the whole grid)")


class ShapeOffsets(_Range):
    """Offsets of one inner Bézier coefficient from the straight-line curve [rad]."""

    start: float = Field(ge=-3.0, le=3.0, description="[rad], in [−3, 3]")
    stop: float = Field(ge=-3.0, le=3.0, description="[rad], in [−3, 3]")
    num: int = Field(ge=1, le=MAX_AXIS,
                     description=f"grid points on this axis, at most {MAX_AXIS}")


# -- requests --------------------------------------------------------------------------
class BifurcationRequest(Request):
    """The passive walker walked down each slope in turn, each from the last one's final
    state (gaitcore.bifurcation_diagram)."""

    model: WalkerSpec = Field("goswami", description=_COMPASS)
    slopes: SlopeRange = Field(default_factory=lambda: SlopeRange(start=0.06, stop=0.08, num=21),
                               description=f"the slopes in walking order, at most {MAX_SLOPES}")
    start: State = Field(default_factory=_passive_guess,
                         description="post-impact state for the first slope (default: the "
                                     "Goswami walker's fixed point on the 0.0525 rad slope)")
    settle: bool = Field(True, description="first find the limit cycle on the first slope "
                                           "from `start` and start from its fixed point "
                                           "(when it converges; otherwise from `start`)")
    transient: int = Field(100, ge=1, le=2000,
                           description="steps discarded at each slope, at most 2000")
    record: int = Field(16, ge=2, le=128, validate_default=True,
                        description=f"steps kept at each slope, at most 128; slopes.num × "
                                    f"(transient + record) ≤ {MAX_BIFURCATION_STEPS}")
    tol: float = Field(1e-4, ge=1e-10, le=1.0,
                       description="values closer than this are one branch [s] and [rad]")
    time_limit: float | None = TimeLimit

    @field_validator("record")
    @classmethod
    def _bounded(cls, record: int, info: ValidationInfo) -> int:
        slopes, transient = info.data.get("slopes"), info.data.get("transient")
        if slopes is not None and transient is not None:
            steps = slopes.num * (transient + record)
            if steps > MAX_BIFURCATION_STEPS:
                raise ValueError(f"slopes.num × (transient + record) = {slopes.num} × "
                                 f"{transient + record} = {steps} steps is more than the cap "
                                 f"of {MAX_BIFURCATION_STEPS}; walk fewer slopes or steps")
        return record


class BasinRequest(Request):
    """A limit cycle found from ``guess``, then every post-impact state ``(q1*, q̇1* + a,
    q̇2* + b)`` of the grid walked for ``steps`` (gaitcore.basin_of_attraction)."""

    model: WalkerSpec = Field("goswami", description=_COMPASS)
    slope: float = Field(0.0525, gt=-math.pi / 4, lt=math.pi / 4,
                         description="slope angle [rad]; > 0 descends")
    guess: State = Field(default_factory=_passive_guess,
                         description="post-impact guess of the cycle (default: the Goswami "
                                     "walker's fixed point on the 0.0525 rad slope)")
    dq1: RateOffsets = Field(default_factory=lambda: RateOffsets(start=-0.6, stop=0.6, num=21),
                             description="offsets from the cycle's stance rate q̇1* [rad/s]")
    dq2: RateOffsets = Field(default_factory=lambda: RateOffsets(start=-2.0, stop=2.0, num=21),
                             validate_default=True,
                             description=f"offsets from the cycle's swing rate q̇2* [rad/s]; "
                                         f"dq1.num × dq2.num ≤ {MAX_BASIN_POINTS}")
    steps: int = Field(20, ge=1, le=100, validate_default=True,
                       description=f"steps walked from each state, at most 100; grid points "
                                   f"× steps ≤ {MAX_BASIN_STATE_STEPS}")
    tol: float = Field(1e-3, ge=1e-9, le=10.0,
                       description="converged: every step walked and |z − z*| < tol at the end")
    time_limit: float | None = TimeLimit

    @field_validator("dq2")
    @classmethod
    def _points(cls, dq2: RateOffsets, info: ValidationInfo) -> RateOffsets:
        dq1 = info.data.get("dq1")
        if dq1 is not None and dq1.num * dq2.num > MAX_BASIN_POINTS:
            raise ValueError(f"dq1.num × dq2.num = {dq1.num} × {dq2.num} = "
                             f"{dq1.num * dq2.num} grid points is more than the cap of "
                             f"{MAX_BASIN_POINTS}")
        return dq2

    @field_validator("steps")
    @classmethod
    def _work(cls, steps: int, info: ValidationInfo) -> int:
        dq1, dq2 = info.data.get("dq1"), info.data.get("dq2")
        if dq1 is not None and dq2 is not None:
            work = dq1.num * dq2.num * steps
            if work > MAX_BASIN_STATE_STEPS:
                raise ValueError(f"grid points × steps = {dq1.num * dq2.num} × {steps} = "
                                 f"{work} is more than the cap of {MAX_BASIN_STATE_STEPS}")
        return steps


class ShapeSweepRequest(Request):
    """The admissible entry-speed interval of the periodic primitive ``(c → c)``,
    ``c = (step_length, height_change)``, for every pair of shape offsets
    (gaitcore.shape_interval_widths)."""

    model: WalkerSpec = Field("heavy_hip", description=_COMPASS)
    offset1: ShapeOffsets = Field(
        default_factory=lambda: ShapeOffsets(start=-0.9, stop=0.3, num=25),
        description=f"offsets of the first inner Bézier coefficient [rad], at most {MAX_AXIS}")
    offset2: ShapeOffsets = Field(
        default_factory=lambda: ShapeOffsets(start=-0.9, stop=0.3, num=25),
        description=f"offsets of the second inner Bézier coefficient [rad], at most "
                    f"{MAX_AXIS}")
    step_length: float = Field(0.3, gt=0.0, le=2.0, description="[m], within the legs' reach")
    height_change: float = Field(0.0, ge=-1.0, le=1.0, description="[m]")
    slope_end: float = Field(-1.5, ge=-10.0, le=10.0, description="φ'(θf) of the primitive")
    u_max: float | None = Field(None, gt=0.0, le=1e4,
                                description="hip torque limit [N·m]; null: none")
    mu: float | None = Field(None, gt=0.0, le=10.0, description="friction coefficient; "
                                                                "null: none")
    time_limit: float | None = TimeLimit


# -- results ---------------------------------------------------------------------------
class BifurcationStart(BaseModel):
    q: Pair = Field(description="post-impact state the first slope was walked from, seed "
                                "coordinates [rad]")
    dq: Pair = Field(description="[rad/s]")
    source: Literal["limit_cycle", "given"]
    message: str


class DoublingEstimate(BaseModel):
    """The first period doubling read off the diagram (gaitcore.doubling_from_diagram)."""

    slope: float = Field(description="[rad]")
    bracket: Pair = Field(description="the last period-1 and first period-2 slope [rad]")
    message: str


class BifurcationResult(BaseModel):
    result_id: str = Field(description="GET /api/results/{result_id}.json or .csv")
    status: Literal["completed"]
    message: str
    model: ModelParameters
    slopes: list[float] = Field(description="[rad], in walking order")
    periods: list[list[float]] = Field(description="per slope, the sorted distinct step "
                                                   "periods of the kept steps [s]; empty where "
                                                   "the walker failed")
    angles: list[list[float]] = Field(description="per slope, the sorted distinct inter-leg "
                                                  "angles at impact −π − q2⁻ [rad]")
    branches: list[int] = Field(description="distinct periods per slope (0: failed)")
    walk_status: list[StatusName] = Field(description="how the walk at each slope ended")
    start: BifurcationStart
    doubling: DoublingEstimate | None = Field(
        description="where the period-1 branch first splits (increasing slopes only)")
    transient: int
    record: int
    tol: float

    @classmethod
    def from_core(cls, diagram: BifurcationDiagram, doubling: PeriodDoubling | None,
                  model: CompassGait, start: dict[str, Any], options: dict[str, Any],
                  message: str, result_id: str) -> BifurcationResult:
        """A bifurcation diagram (gaitcore.BifurcationDiagram) and its first doubling."""
        return cls.model_validate({
            "result_id": result_id, "status": "completed", "message": message,
            "model": model.to_dict(), "slopes": diagram.slopes.tolist(),
            "periods": [p.tolist() for p in diagram.periods],
            "angles": [a.tolist() for a in diagram.angles],
            "branches": diagram.branches.tolist(), "walk_status": diagram.status.tolist(),
            "start": start, "tol": diagram.tol, **options,
            "doubling": None if doubling is None else {
                "slope": doubling.slope, "bracket": list(doubling.bracket),
                "message": doubling.message},
        })

class CycleSummary(BaseModel):
    q: Pair = Field(description="post-impact fixed point, seed coordinates [rad]")
    dq: Pair = Field(description="[rad/s]")
    drake_state: tuple[float, float, float, float]
    period: float = Field(description="[s]")
    eigenvalue_moduli: list[float]
    stable: bool


class BasinResult(BaseModel):
    """Grids are indexed ``[i][j]``: ``i`` along dq1, ``j`` along dq2."""

    result_id: str = Field(description="GET /api/results/{result_id}.json or .csv")
    status: Literal["completed", "cancelled"] = Field(
        description="'cancelled': a partial result, the rows walked before the job's cancel")
    message: str
    model: ModelParameters
    slope: float = Field(description="[rad]")
    cycle: CycleSummary
    dq1_offsets: list[float] = Field(description="[rad/s] from the cycle's q̇1*")
    dq2_offsets: list[float] = Field(description="[rad/s] from the cycle's q̇2*")
    dq1: list[float] = Field(description="the stance rates walked from [rad/s]")
    dq2: list[float] = Field(description="the swing rates walked from [rad/s]")
    converged: list[list[bool]]
    walk_status: list[list[StatusName | Literal["not_walked"]]] = Field(
        description="how each walk ended; 'not_walked' in a partial result's rows not walked")
    steps_taken: list[list[int]]
    distance: list[list[float | None]] = Field(
        description="|z − z*| after the last step (null where the walk failed)")
    fraction: float = Field(description="share of the states walked that converged")
    steps: int
    tol: float
    partial: bool = Field(False, description="true when the job was cancelled: only the rows "
                                             "of walked_rows were walked (the CSV has those)")
    walked_rows: list[bool] | None = Field(None, description="per dq1 row, whether it was "
                                                             "walked")

    @classmethod
    def from_core(cls, basin: Basin, offsets1: np.ndarray, offsets2: np.ndarray,
                  model: CompassGait, angle: float, status: str, message: str,
                  rows: np.ndarray, partial: bool, result_id: str) -> BasinResult:
        """A basin of attraction (gaitcore.Basin); ``rows`` the q̇1 rows walked."""
        cycle = basin.cycle
        return cls.model_validate({
            "result_id": result_id, "status": status, "message": message,
            "model": model.to_dict(), "slope": angle,
            "cycle": {"q": cycle.q.tolist(), "dq": cycle.dq.tolist(),
                      "drake_state": np.asarray(cycle.drake_state).tolist(),
                      "period": cycle.period,
                      "eigenvalue_moduli": np.abs(cycle.eigenvalues).tolist(),
                      "stable": cycle.stable},
            "dq1_offsets": offsets1.tolist(), "dq2_offsets": offsets2.tolist(),
            "dq1": basin.dq1.tolist(), "dq2": basin.dq2.tolist(),
            "converged": basin.converged.tolist(), "walk_status": basin.status.tolist(),
            "steps_taken": basin.steps_taken.tolist(),
            "distance": finite_grid(basin.distance),
            "fraction": float(basin.converged[rows].mean()), "steps": basin.steps,
            "tol": basin.tol, "partial": partial, "walked_rows": rows.tolist(),
        })

class ShapeSweepResult(BaseModel):
    """Grids are indexed ``[i][j]``: ``i`` along offset1, ``j`` along offset2."""

    result_id: str = Field(description="GET /api/results/{result_id}.json or .csv")
    status: SweepStatusName
    message: str
    model: ModelParameters
    step_length: float
    height_change: float
    slope_end: float
    u_max: float | None
    mu: float | None
    offset1: list[float] = Field(description="[rad]")
    offset2: list[float] = Field(description="[rad]")
    feasible: list[list[bool]]
    z_lo: list[list[float | None]] = Field(description="admissible entry θ̇² from [rad²/s²] "
                                                       "(null: infeasible or failed)")
    z_hi: list[list[float | None]] = Field(description="… to (null: also unbounded above)")
    width: list[list[float | None]] = Field(description="z_hi − z_lo, 0 where infeasible "
                                                        "(null: unbounded, or failed)")
    ok: list[list[bool]] = Field(description="the case returned a value")
    errors: list[list[str]] = Field(description="why a case failed ('' when ok)")
    widest: Pair | None = Field(description="(offset1, offset2) of the widest finite "
                                            "interval [rad]")
    constraints: list[list[dict[str, Any] | None]] = Field(
        default_factory=list,
        description="each cell's primitive as a 'bezier' constraint spec {kind, coefficients, "
                    "theta0, thetaf} (send it as a constraint; the Design tab loads it); null "
                    "where the shape could not be designed or was not analysed")

    @classmethod
    def from_core(cls, res: SweepResult, model: CompassGait, options: dict[str, Any],
                  message: str, feasible: np.ndarray, width: np.ndarray,
                  widest: list[float] | None, result_id: str) -> ShapeSweepResult:
        """A shape sweep (gaitcore.SweepResult over the two offsets)."""
        assert res.axes is not None  # a grid sweep has its axes
        o1, o2 = res.axes["offset1"], res.axes["offset2"]
        return cls.model_validate({
            "result_id": result_id, "status": res.status.value, "message": message,
            "model": model.to_dict(), **options, "offset1": o1.tolist(),
            "offset2": o2.tolist(), "feasible": feasible.tolist(),
            "z_lo": finite_grid(res.values["z_lo"]), "z_hi": finite_grid(res.values["z_hi"]),
            "width": finite_grid(width), "ok": res.ok.tolist(),
            "errors": res.errors.astype(str).tolist(), "widest": widest,
            "constraints": cell_constraints(res),
        })


def cell_constraints(res: SweepResult) -> list[list[dict[str, Any] | None]]:
    """The Bézier curve each cell of a shape sweep analysed, as a constraint spec."""
    if "coefficients" not in res.values:
        return [[None] * res.ok.shape[1] for _ in range(res.ok.shape[0])]
    coeffs = np.asarray(res.values["coefficients"], dtype=float)
    theta0 = np.asarray(res.values["theta0"], dtype=float)
    thetaf = np.asarray(res.values["thetaf"], dtype=float)
    return [[{"kind": "bezier", "coefficients": coeffs[i, j].tolist(),
              "theta0": float(theta0[i, j]), "thetaf": float(thetaf[i, j])}
             if res.ok[i, j] and np.all(np.isfinite(coeffs[i, j]))
             and math.isfinite(theta0[i, j]) and math.isfinite(thetaf[i, j]) else None
             for j in range(res.ok.shape[1])] for i in range(res.ok.shape[0])]


def finite_grid(a: np.ndarray) -> list[list[float | None]]:
    """A grid of a response, NaN and infinities as null."""
    return [[float(v) if math.isfinite(v) else None for v in row]
            for row in np.asarray(a, dtype=float).tolist()]
