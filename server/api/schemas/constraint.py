"""Virtual constraints in requests: Bézier, linear, a step between footholds, a named gait
(the compass gait's ``q2 = φ(q1)``), and any walker's outputs ``y = H₀ q − h_d(θ)``.

Every spec has ``build(model)`` returning a gaitcore constraint (a frozen, picklable
dataclass), so a route builds it before the work goes to a worker and gaitcore's own
``ValueError`` sentences (``theta0 must be < thetaf``, a step beyond the legs' reach)
become 422s naming the constraint. :data:`ConstraintSpec` holds the compass gait's kinds;
:data:`AnyConstraintSpec` adds a general walker's: ``'outputs'`` (one Bézier per motor,
``gaitcore.VirtualConstraint``) and ``'initial'`` (the gait optimiser's starting design).
"""

from __future__ import annotations

from functools import lru_cache
from typing import TYPE_CHECKING, Annotated, Any, Literal

import numpy as np
from pydantic import BaseModel, Field, model_validator

from gaitcore import (
    GAIT_NAMES,
    BezierConstraint,
    CompassGait,
    Constraint,
    LinearConstraint,
    VirtualConstraint,
    Walker,
    as_walker,
    hzd_gait,
    step_constraint,
)
from gaitcore.vhc.gait_design import constraint_from_design, initial_design
from server.api.schemas.common import Request
from server.api.schemas.outputs import OutputsSpec
from server.api.schemas.walker import WalkerSpec

# Literals of the core's names (pydantic documents each as an inline enum, which the UI
# reads); mypy cannot evaluate a Literal built at run time, so it checks them as str.
if TYPE_CHECKING:
    GaitName = str
else:
    GaitName = Literal[GAIT_NAMES]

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
        return BezierConstraint(coefficients=np.asarray(self.coefficients), theta0=self.theta0,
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
    name: GaitName = Field(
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


#: The compass gait's kinds (:data:`ConstraintSpec`).
COMPASS_KINDS = ("bezier", "linear", "step", "gait")

class OutputsConstraint(OutputsSpec):
    """Outputs ``y = H₀ q − h_d(θ)``, phase ``θ = c q``, each ``h_d,i`` a Bézier polynomial
    of degree ``M ≥ 3`` in ``s = (θ − θ⁺)/(θ⁻ − θ⁺)`` (``gaitcore.VirtualConstraint``,
    docs/theory.md §13.1): the ``constraint`` of a POST /api/gaits/optimize result with
    ``kind: 'outputs'``. One row of ``H0`` and of ``coefficients`` per motor."""

    kind: Literal["outputs"]

    def build(self, model: object = None) -> VirtualConstraint:
        return super().build()


class InitialOutputsSpec(Request):
    """An impact-invariant gait with straight-line outputs, the feet ``step_length`` apart
    at the strike: the gait optimiser's starting design (gaitcore.vhc.gait_design) for the
    walker, answered as ``'outputs'`` to edit."""

    kind: Literal["initial"]
    step_length: float = Field(0.3, gt=0.0, le=5.0, description="[m]")
    degree: int = Field(5, ge=3, le=10, description="Bézier degree M of every output")

    def build(self, model: CompassGait | Walker) -> VirtualConstraint:
        walker = as_walker(model)
        x, c = initial_design(walker, self.step_length, self.degree)
        return constraint_from_design(walker, x, c, self.degree)


#: A general walker's kinds.
WALKER_KINDS = ("outputs", "initial")

AnyConstraintSpec = Annotated[
    BezierSpec | LinearSpec | StepSpec | GaitSpec | OutputsConstraint | InitialOutputsSpec,
    Field(discriminator="kind",
          description="the compass gait's q2 = φ(q1): 'bezier', 'linear', 'step' or 'gait'; "
                      "any walker's outputs: 'outputs' (one Bézier per motor) or 'initial' "
                      "(the optimiser's starting design)"),
]


def outputs_dict(vc: VirtualConstraint) -> dict[str, Any]:
    """A built virtual constraint as the 'outputs' spec that rebuilds it."""
    return {"kind": "outputs", "H0": vc.H0.tolist(), "c": vc.c.tolist(),
            "theta_plus": vc.theta_plus, "theta_minus": vc.theta_minus,
            "degree": vc.degree, "coefficients": vc.coefficients.tolist()}


def output_names(walker: Walker, vc: VirtualConstraint) -> list[str]:
    """A label per output: the joint's name where the row picks one actuated joint
    coordinate (``H₀ = Bᵀ``, the optimiser's outputs), else ``y<i>``."""
    names = []
    for i, row in enumerate(vc.H0.tolist()):
        picks = [j for j, v in enumerate(row) if v != 0.0]
        j = picks[0] if len(picks) == 1 and row[picks[0]] == 1.0 else None
        link = walker.links[j] if j is not None and j in walker.actuated else None
        names.append((link.joint_name or link.name) if link is not None else f"y{i}")
    return names


# -- POST /api/constraints/evaluate ------------------------------------------------------
class EvaluateRequest(Request):
    """A constraint and the θ grid to sample it on."""

    model: WalkerSpec = "goswami"
    constraint: AnyConstraintSpec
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


class ResolvedOutputs(BaseModel):
    """The built outputs, as an 'outputs' spec (send it back as is)."""

    kind: Literal["outputs"]
    H0: list[list[float]]
    c: list[float]
    theta_plus: float
    theta_minus: float
    degree: int
    coefficients: list[list[float]] = Field(description="(m, M + 1) [rad]")


class OutputCurve(BaseModel):
    """One desired output ``h_d,i(θ)`` and its derivatives on the grid."""

    name: str = Field(description="the actuated joint it drives, or y<i>")
    unit: Literal["rad"] = "rad"
    h: list[float] = Field(description="h_d(θ) [rad]")
    dh: list[float] = Field(description="h_d'(θ) [–]")
    ddh: list[float] = Field(description="h_d''(θ) [1/rad]")


class WalkerEvaluateResult(BaseModel):
    """A general walker's outputs ``h_d(θ)`` on the grid, the configuration ``q = Φ(θ)``
    and the feet it puts where."""

    constraint: ResolvedOutputs
    walker: str
    theta: list[float] = Field(description="[rad]")
    outputs: list[OutputCurve] = Field(description="one per motor, in H0's row order")
    q: list[list[float]] = Field(description="Φ(θ), one row of n coordinates per θ [rad]")
    swing_foot: list[Point] = Field(description="world (x, y) of the swing foot relative to "
                                                "the stance foot [m]")
    hip: list[Point] = Field(description="world (x, y) of the hip relative to the stance "
                                         "foot [m]")

    @classmethod
    def from_core(cls, walker: Walker, vc: VirtualConstraint, theta: np.ndarray,
                  desired: tuple[np.ndarray, np.ndarray, np.ndarray], q: np.ndarray,
                  points: np.ndarray) -> WalkerEvaluateResult:
        """``desired = (h, h', h'')``, each ``(N, m)``; ``points`` the swing foot and the hip
        in the world, ``(N, 2, 2)``; built without validating it again."""
        h, dh, ddh = desired
        spec: dict[str, Any] = outputs_dict(vc)
        return cls.model_construct(
            constraint=ResolvedOutputs.model_construct(**spec), walker=walker.name,
            theta=theta.tolist(),
            outputs=[OutputCurve.model_construct(name=name, unit="rad", h=h[:, i].tolist(),
                                                 dh=dh[:, i].tolist(), ddh=ddh[:, i].tolist())
                     for i, name in enumerate(output_names(walker, vc))],
            q=q.tolist(), swing_foot=list(map(tuple, points[:, 0].tolist())),
            hip=list(map(tuple, points[:, 1].tolist())))
