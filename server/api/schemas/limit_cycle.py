"""POST /api/limit-cycle: a periodic gait by Newton on the return map."""

from __future__ import annotations

from typing import TYPE_CHECKING, Annotated, Any, Literal

import numpy as np
from pydantic import BaseModel, Field

from gaitcore import CompassGait, CycleStatus, LimitCycle, Terrain
from server.api.schemas.common import (
    ModelParameters,
    Pair,
    Request,
    State,
    compass_of,
    model_out,
    not_compass,
    pair,
    pairs,
)
from server.api.schemas.controller import PassiveController, VHCController
from server.api.schemas.simulate import GuardRuleSpec
from server.api.schemas.terrain import PeriodicTerrain, SlopeTerrain
from server.api.schemas.walker import WalkerSpec

#: Newton iterations one synchronous request may ask for; more run as a job.
SYNC_MAX_ITERATIONS = 50

#: Why a walker that is not the compass gait has no limit-cycle search, and what to use.
COMPASS_SEARCH = ("the limit-cycle search (gaitcore.find_limit_cycle: Newton on the "
                  "compass gait's post-impact section (q1, q̇1, q̇2), passive or under its "
                  "hip controller)")
GENERAL_INSTEAD = ("for a general walker's periodic gait use POST /api/gaits/optimize (an "
                   "impact-invariant gait under its motors), then POST /api/zero-dynamics "
                   "with that constraint for the fixed point Z*, δ and the stability δ²Γ of "
                   "its restricted return map, and POST /api/simulate to walk it")

# Literals of the core's names (pydantic documents each as an inline enum, which the UI
# reads); mypy cannot evaluate a Literal built at run time, so it checks them as str.
if TYPE_CHECKING:
    CycleStatusName = str
else:
    CycleStatusName = Literal[tuple(s.value for s in CycleStatus)]


#: The controllers of the compass gait's search: passive, or its hip's VHC.
CycleController = Annotated[PassiveController | VHCController, Field(discriminator="kind")]


class LimitCycleRequest(Request):
    """A post-impact guess; ``q2`` of the guess is replaced by the section's value."""

    model: WalkerSpec = Field("goswami", description="a compass walker (a preset 'seed', "
                              "'goswami', 'heavy_hip' or compass parameters); any other is "
                              "a 422 naming what to use instead")
    guess: State
    terrain: PeriodicTerrain = Field(
        default_factory=lambda: SlopeTerrain(kind="slope", angle=0.0525),
        description="flat or a constant slope (default: the 0.0525 rad slope)")
    controller: CycleController = Field(
        default_factory=lambda: PassiveController(kind="passive"),
        description="'passive' or 'vhc' (the compass gait's hip controller)")
    tol: float = Field(1e-10, ge=1e-13, le=1e-2, description="on |P(z) − z|")
    max_iterations: int = Field(30, ge=1, le=SYNC_MAX_ITERATIONS)
    rule: GuardRuleSpec = Field(default_factory=GuardRuleSpec)
    rtol: float = Field(1e-12, ge=1e-13, le=1e-3, description="integrator relative tolerance")
    atol: float = Field(1e-13, ge=1e-14, le=1e-3, description="integrator absolute tolerance")

    def task_args(self, result_id: str) -> tuple[Any, ...]:
        """The arguments of :func:`server.compute.tasks.walks.run_limit_cycle`, the same for
        the HTTP routes and the command line (gaitcore's ValueError for bad input)."""
        model = compass_of(self.model)
        if model is None:
            raise ValueError(not_compass(self.model, COMPASS_SEARCH, GENERAL_INSTEAD))
        q, dq = self.guess.seed()
        terrain = self.terrain.build()
        controller = self.controller.build(model)
        options = {"tol": self.tol, "max_iterations": self.max_iterations,
                   "rule": self.rule.build(), "rtol": self.rtol, "atol": self.atol}
        return model, q, dq, terrain, controller, options, result_id


class LimitCycleResult(BaseModel):
    """Fixed point, period, eigenvalues and stability (gaitcore.LimitCycle)."""

    result_id: str = Field(description="GET /api/results/{result_id}.json or .csv")
    status: CycleStatusName
    message: str
    converged: bool
    model: ModelParameters
    terrain: dict[str, object]
    q: Pair = Field(description="post-impact fixed point, seed coordinates")
    dq: Pair
    drake_state: tuple[float, float, float, float]
    period: float | None = Field(description="step time [s]; null unless converged")
    step_length: float | None = Field(description="[m]; null unless converged")
    eigenvalues: list[Pair] = Field(
        description="of the return map's Jacobian, [re, im] pairs, largest modulus first")
    eigenvalue_moduli: list[float]
    stable: bool
    iterations: int
    residual: float | None = Field(description="final |P(z) − z|; null if never evaluated")

    @classmethod
    def from_core(cls, cycle: LimitCycle, model: CompassGait, terrain: Terrain,
                  result_id: str) -> LimitCycleResult:
        """A limit cycle's response, built without validating it again."""
        eig = np.asarray(cycle.eigenvalues, dtype=complex)
        return cls.model_construct(
            result_id=result_id, status=cycle.status.value, message=cycle.message,
            converged=bool(cycle.converged), model=model_out(model), terrain=terrain.to_dict(),
            q=pair(cycle.q), dq=pair(cycle.dq),
            drake_state=tuple(np.asarray(cycle.drake_state, dtype=float).tolist()),
            period=_number(cycle.period), step_length=_number(cycle.step_length),
            eigenvalues=pairs(np.column_stack([eig.real, eig.imag])),
            eigenvalue_moduli=np.abs(eig).tolist(), stable=bool(cycle.stable),
            iterations=int(cycle.iterations),
            residual=float(cycle.residual) if np.isfinite(cycle.residual) else None)


def _number(x: float | None) -> float | None:
    return None if x is None else float(x)
