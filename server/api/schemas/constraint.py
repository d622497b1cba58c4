"""Virtual constraints in requests: Bézier, linear, a step between footholds, a named gait.

Every spec has ``build(model)`` returning a gaitcore constraint (a frozen, picklable
dataclass), so a route builds it before the work goes to a worker and gaitcore's own
``ValueError`` sentences (``theta0 must be < thetaf``, a step beyond the legs' reach)
become 422s naming the constraint.
"""

from __future__ import annotations

from functools import lru_cache
from typing import Annotated, Any, Literal

import numpy as np
from pydantic import BaseModel, Field, model_validator

from gaitcore import (
    GAIT_NAMES,
    BezierConstraint,
    CompassGait,
    Constraint,
    LinearConstraint,
    hzd_gait,
    step_constraint,
)
from server.api.schemas.common import ModelSpec, Request

#: Most Bézier coefficients (degree 20); more only adds round-off.
MAX_COEFFICIENTS = 21
#: Shortest phase range of a constraint [rad]: shorter makes φ', φ'' overflow.
MIN_SPAN = 1e-3
#: Most θ samples of one evaluation.
MAX_GRID = 10_001

Phase = Annotated[float, Field(ge=-10.0, le=10.0, description="phase θ = q1 [rad]")]
Coefficient = Annotated[float, Field(ge=-20.0, le=20.0, description="q2 [rad]")]
Slope = Annotated[float, Field(ge=-100.0, le=100.0, description="dq2/dq1 [–]")]
StepLength = Annotated[float, Field(gt=0.0, le=100.0, description="[m], forward")]
HeightChange = Annotated[float, Field(ge=-100.0, le=100.0, description="[m], up")]


def _check_span(theta0: float, thetaf: float) -> None:
    if not thetaf - theta0 >= MIN_SPAN:
        raise ValueError(f"thetaf − theta0 must be ≥ {MIN_SPAN} rad (q1 grows through a "
                         f"step), got theta0 = {theta0}, thetaf = {thetaf}")


class BezierSpec(Request):
    """``q2 = Σ C(n,i)(1−t)^{n−i} t^i ϑ_i``, ``t = (q1 − θ0)/(θf − θ0)`` (docs/theory.md §7.2)."""

    kind: Literal["bezier"]
    coefficients: Annotated[list[Coefficient], Field(
        min_length=3, max_length=MAX_COEFFICIENTS, description="ϑ_0 … ϑ_n [rad], n ≥ 2")]
    theta0: Phase
    thetaf: Phase

    @model_validator(mode="after")
    def _span(self) -> BezierSpec:
        _check_span(self.theta0, self.thetaf)
        return self

    def build(self, model: CompassGait) -> Constraint:
        return BezierConstraint(coefficients=self.coefficients, theta0=self.theta0,
                                thetaf=self.thetaf)


class LinearSpec(Request):
    """``q2 = slope · q1 + offset`` on ``[θ0, θf]``; (2.1) of [CN14] is slope −2, offset 0."""

    kind: Literal["linear"]
    slope: Slope = -2.0
    offset: Annotated[float, Field(ge=-100.0, le=100.0, description="[rad]")] = 0.0
    theta0: Phase = LinearConstraint.theta0
    thetaf: Phase = LinearConstraint.thetaf

    @model_validator(mode="after")
    def _span(self) -> LinearSpec:
        _check_span(self.theta0, self.thetaf)
        return self

    def build(self, model: CompassGait) -> Constraint:
        return LinearConstraint(theta0=self.theta0, thetaf=self.thetaf, slope=self.slope,
                                offset=self.offset)


class StepSpec(Request):
    """A step from feet to feet (gaitcore.step_constraint): a Bézier that starts where the
    previous step landed and ends with the swing foot ``step_length`` ahead and
    ``height_change`` above the stance foot."""

    kind: Literal["step"]
    step_length: StepLength
    height_change: HeightChange = 0.0
    previous_step_length: StepLength | None = Field(None, description="default: step_length")
    previous_height_change: HeightChange | None = Field(None,
                                                        description="default: height_change")
    slope_start: Slope = Field(-1.0, description="φ'(θ0)")
    slope_end: Slope = Field(-1.0, description="φ'(θf)")
    shape_points: Annotated[list[Coefficient], Field(max_length=MAX_COEFFICIENTS - 4)] | None = (
        Field(None, description="ϑ_2 … ϑ_{n−2} [rad]; their count sets the degree n; "
                                "default: on the line between ϑ_1 and ϑ_{n−1}"))
    degree: int = Field(5, ge=3, le=MAX_COEFFICIENTS - 1,
                        description="n when shape_points is not given")

    def build(self, model: CompassGait) -> Constraint:
        curve = step_constraint(model, self.step_length, self.height_change,
                                previous_step_length=self.previous_step_length,
                                previous_height_change=self.previous_height_change,
                                slope_start=self.slope_start, slope_end=self.slope_end,
                                shape_points=self.shape_points, degree=self.degree)
        _check_span(curve.theta0, curve.thetaf)
        return curve


@lru_cache(maxsize=len(GAIT_NAMES))
def _gait_constraint(name: str) -> BezierConstraint:
    return hzd_gait(name).constraint


class GaitInfo(BaseModel):
    """What a named gait was designed for: its ground and step length."""

    name: str
    description: str
    slope: float = Field(description="ground slope it walks [rad]; 0 on flat ground, > 0 "
                                     "descends")
    step_length: float = Field(description="[m]")


@lru_cache(maxsize=len(GAIT_NAMES))
def gait_info(name: str) -> GaitInfo:
    """The design of a named gait (``gaitcore.hzd_gait``)."""
    gait = hzd_gait(name)
    return GaitInfo(name=name, description=gait.description,
                    slope=float(getattr(gait.terrain, "angle", 0.0)),
                    step_length=gait.step_length)


class GaitSpec(Request):
    """The constraint of a named periodic HZD gait (gaitcore.hzd_gait), designed for the
    'goswami' walker; with another model it is the same curve ``q2 = φ(q1)``."""

    kind: Literal["gait"]
    name: Literal[GAIT_NAMES] = Field(  # type: ignore[valid-type]
        description=f"one of {', '.join(GAIT_NAMES)}")

    def build(self, model: CompassGait) -> Constraint:
        return _gait_constraint(self.name)


ConstraintSpec = Annotated[
    BezierSpec | LinearSpec | StepSpec | GaitSpec,
    Field(discriminator="kind",
          description="a virtual constraint q2 = φ(q1): 'bezier', 'linear', 'step' or 'gait'"),
]


def constraint_dict(c: Constraint) -> dict[str, object]:
    """A built constraint as the spec that rebuilds it ('bezier' or 'linear')."""
    if isinstance(c, BezierConstraint):
        return {"kind": "bezier", "coefficients": c.coefficients.tolist(),
                "theta0": c.theta0, "thetaf": c.thetaf}
    return {"kind": "linear", "slope": c.slope, "offset": c.offset, "theta0": c.theta0,
            "thetaf": c.thetaf}


# -- POST /api/constraints/evaluate ------------------------------------------------------
class EvaluateRequest(Request):
    """A constraint and the θ grid to sample it on."""

    model: ModelSpec = "goswami"
    constraint: ConstraintSpec
    num: int = Field(201, ge=2, le=MAX_GRID, description="θ samples, evenly spaced")
    theta_start: Phase | None = Field(None, description="default: the constraint's θ0")
    theta_end: Phase | None = Field(None, description="default: the constraint's θf")

    @model_validator(mode="after")
    def _ordered(self) -> EvaluateRequest:
        if (self.theta_start is not None and self.theta_end is not None
                and not self.theta_start < self.theta_end):
            raise ValueError(f"theta_start must be < theta_end, got {self.theta_start} and "
                             f"{self.theta_end}")
        return self


Point = tuple[float, float]


class ResolvedConstraint(BaseModel):
    """The built constraint, as a 'bezier' or 'linear' spec (send it back as is)."""

    kind: Literal["bezier", "linear"]
    theta0: float
    thetaf: float
    coefficients: list[float] | None = Field(None, description="bezier: ϑ_0 … ϑ_n [rad]")
    slope: float | None = Field(None, description="linear")
    offset: float | None = Field(None, description="linear")


class EvaluateResult(BaseModel):
    """``Φ(θ) = [θ, φ(θ)]`` and its derivatives on the grid, and the feet it puts where."""

    constraint: ResolvedConstraint
    theta: list[float] = Field(description="[rad]")
    phi: list[float] = Field(description="φ(θ) = q2 [rad]")
    dphi: list[float] = Field(description="φ'(θ) [–]")
    ddphi: list[float] = Field(description="φ''(θ) [1/rad]")
    swing_foot: list[Point] = Field(description="world (x, y) of the swing foot relative to "
                                                "the stance foot [m]: Φ's foot path")
    hip: list[Point] = Field(description="world (x, y) of the hip relative to the stance "
                                         "foot [m]")
    gait: GaitInfo | None = Field(default=None, description="for a named gait: what it was "
                                  "designed for (its ground slope and step length)")

    @classmethod
    def from_core(cls, constraint: Constraint, theta: np.ndarray, q: np.ndarray,
                  points: dict[str, np.ndarray]) -> EvaluateResult:
        """The constraint sampled at ``theta`` (``q = Φ(θ)``, ``points`` the walker's
        points there), built without validating it again."""
        spec: dict[str, Any] = constraint_dict(constraint)
        return cls.model_construct(
            constraint=ResolvedConstraint.model_construct(**spec),
            theta=theta.tolist(), phi=q[:, 1].tolist(), dphi=constraint.dphi(theta).tolist(),
            ddphi=constraint.ddphi(theta).tolist(),
            swing_foot=list(map(tuple, points["swing_foot"].tolist())),
            hip=list(map(tuple, points["hip"].tolist())), gait=None)
