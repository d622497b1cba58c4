"""POST /api/gaits/optimize: an optimal periodic gait of any walker (a job).

One request model for the REST route and the command line (``gait-explorer optimize``
loads its JSON into :class:`OptimizeRequest`). Bounds mirror gaitcore's own checks
(``gaitcore.GaitLimits``: a margin in [0, 0.5), ``δ²Γ`` bound in (0, 1), Bézier degree
≥ 4) and keep the work bounded (at most :data:`MAX_ITER` SLSQP iterations on at most
:data:`MAX_NUM` phase samples).
"""

from __future__ import annotations

import math
from typing import Any, Literal

import numpy as np
from pydantic import BaseModel, Field, model_validator

from gaitcore import GaitLimits, OptimalGait
from gaitcore.vhc.optimize import COSTS
from server.api.schemas.common import Request
from server.api.schemas.jobs import TimeLimit
from server.api.schemas.outputs import ConstraintFields
from server.api.schemas.walker import WalkerSpec

MAX_ITER = 500
MAX_NUM = 401
MAX_DEGREE = 10
CostName = Literal["torque²", "cost_of_transport"]
assert COSTS == ("torque²", "cost_of_transport")

#: The unit of each cost (gaitcore.vhc.optimize's module docstring).
COST_UNITS = {"torque²": "N²·m·s", "cost_of_transport": "–"}


class GaitLimitsSpec(Request):
    """What the gait must respect (``gaitcore.GaitLimits``)."""

    mu: float = Field(0.6, ge=0.0, le=10.0, description="friction coefficient [–]")
    min_clearance: float | None = Field(
        0.1, ge=0.0, le=1.0, description="swing-foot height at mid-step [m]; null for "
                                         "straight legs (clear once 0.05 m ahead)")
    torque_limit: float | None = Field(None, gt=0.0, le=1e5,
                                       description="|u| bound of every motor [N·m]; null: "
                                                   "the walker's own joint limits")
    margin: float = Field(0.05, ge=0.0, lt=0.5, description="relative margin of Z* inside "
                                                            "the admissible interval [–]")
    max_multiplier: float = Field(0.9, gt=0.0, lt=1.0, description="δ²Γ ≤ this: stable "
                                                                   "with a margin [–]")
    swing_path: bool = Field(True, description="impose the swing foot's path and the "
                                               "impact's validity")

    def build(self) -> GaitLimits:
        return GaitLimits(mu=self.mu, min_clearance=self.min_clearance,
                          torque_limits=self.torque_limit, margin=self.margin,
                          max_multiplier=self.max_multiplier, swing_path=self.swing_path)


class OptimizeRequest(Request):
    """A walker and the gait asked of it."""

    model: WalkerSpec = "rabbit"
    speed: float | None = Field(0.75, gt=0.0, le=5.0, description="average speed [m/s]; "
                                                                   "null: free")
    step_length: float | None = Field(None, gt=0.0, le=5.0,
                                      description="[m]; null: free (with a free speed too, "
                                                  "0.4 of the leg reach)")
    cost: CostName = Field("torque²", description="'torque²': ∫Σu² dt / L [N²·m·s]; "
                                                  "'cost_of_transport': ∫Σ|u q̇| dt / (m g L)")
    limits: GaitLimitsSpec = Field(default_factory=lambda: GaitLimitsSpec.model_validate({}),
                                   description="what the gait must respect")
    degree: int = Field(5, ge=4, le=MAX_DEGREE, description="Bézier degree of every output")
    num: int = Field(61, ge=21, le=MAX_NUM, description="phase samples inside the search")
    max_iter: int = Field(200, ge=1, le=MAX_ITER, description="SLSQP iterations per stage")
    time_limit: float | None = TimeLimit

    @model_validator(mode="after")
    def _finite(self) -> OptimizeRequest:
        for name in ("speed", "step_length"):
            v = getattr(self, name)
            if v is not None and not math.isfinite(v):
                raise ValueError(f"{name} must be finite")
        return self

    def options(self) -> dict[str, Any]:
        """gaitcore.optimize_gait's keyword arguments (the walker apart)."""
        return {"speed": self.speed, "step_length": self.step_length, "cost": self.cost,
                "limits": self.limits.build(), "degree": self.degree, "num": self.num,
                "max_iter": self.max_iter}


class GaitConstraint(ConstraintFields):
    """The gait's virtual constraint (:class:`server.api.schemas.outputs.ConstraintFields`):
    POST it back as the ``constraint`` of an ``hzd`` controller."""


def _number(v: float) -> float | None:
    return float(v) if math.isfinite(v) else None


class OptimizeResult(BaseModel):
    """The optimiser's answer: a gait, or the status and reason why there is none."""

    kind: Literal["gait_optimize"] = "gait_optimize"
    result_id: str = Field(description="GET /api/results/{result_id}.json or .csv")
    status: Literal["optimal", "infeasible", "stopped"]
    reason: str
    walker: str
    cost_name: CostName
    cost: float | None = Field(description="the cost at the answer, in cost_unit")
    cost_unit: str
    speed: float | None = Field(description="average speed [m/s] (optimal only)")
    step_length: float | None = Field(description="[m]")
    period: float | None = Field(description="step time [s]")
    z_star: float | None = Field(description="fixed point Z* = θ̇⁺² [rad²/s²]")
    multiplier: float | None = Field(description="δ²Γ [–]")
    binding: list[str] = Field(description="constraints active at the answer")
    violations: dict[str, float] = Field(description="unmet constraint → worst violation")
    iterations: int
    evaluations: int
    optimizer_message: str
    constraint: GaitConstraint | None
    request: dict[str, object] | None = Field(description="the request, to reproduce it")

    @classmethod
    def from_core(cls, gait: OptimalGait, walker_name: str, cost: str, result_id: str,
                  request: dict[str, Any] | None) -> OptimizeResult:
        """The result of :func:`gaitcore.optimize_gait` (non-finite numbers as null)."""
        vc = gait.constraint
        constraint = None if vc is None else GaitConstraint(
            H0=np.asarray(vc.H0).tolist(), c=np.asarray(vc.c).tolist(),
            theta_plus=float(vc.theta_plus), theta_minus=float(vc.theta_minus),
            degree=int(np.asarray(vc.coefficients).shape[1] - 1),
            coefficients=np.asarray(vc.coefficients).tolist())
        # The status and cost names are the core's strings; the result's Literals check them.
        status: Any = gait.status.value
        cost_name: Any = cost
        return cls(
            result_id=result_id, status=status, reason=gait.reason,
            walker=walker_name, cost_name=cost_name, cost=_number(gait.cost),
            cost_unit=COST_UNITS[cost], speed=_number(gait.speed),
            step_length=_number(gait.step_length), period=_number(gait.period),
            z_star=_number(gait.z_star), multiplier=_number(gait.multiplier),
            binding=list(gait.binding),
            violations={k: float(v) for k, v in gait.violations.items()},
            iterations=gait.iterations, evaluations=gait.evaluations,
            optimizer_message=gait.optimizer_message, constraint=constraint, request=request)
