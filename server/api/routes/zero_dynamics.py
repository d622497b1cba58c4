"""POST /api/zero-dynamics: the closed-form zero dynamics of a constraint, in a worker."""

from __future__ import annotations

from typing import Annotated, Any

from fastapi import APIRouter, Body, Response

from server.api.errors import error_responses
from server.api.routes.constraints import model_and_constraints
from server.api.schemas.zero_dynamics import (
    WalkerZeroDynamicsResult,
    ZeroDynamicsRequest,
    ZeroDynamicsResult,
)
from server.services import Services, ServicesDep

router = APIRouter(tags=["zero dynamics"])

FLAT = {"kind": "gait", "name": "flat"}
EXAMPLES = {
    "hzd": {"summary": "The 'flat' HZD gait with torque and friction limits",
            "value": {"constraint": FLAT, "u_max": 40.0, "min_normal_force": 0.0, "mu": 0.6,
                      "step_time_z0": [0.5, 1.0, 2.0], "portrait_z0": [0.5, 1.0, 2.0]}},
    "transition": {"summary": "A step into a different next step, down a 0.03 rad slope",
                   "value": {"constraint": {"kind": "step", "step_length": 0.4,
                                            "height_change": -0.012, "slope_start": 0.0,
                                            "slope_end": -0.77},
                             "next_constraint": {"kind": "gait", "name": "slope"},
                             "slope": 0.03, "num": 2001, "max_points": 201}},
}


async def analyse_args(services: Services, body: ZeroDynamicsRequest) -> tuple[Any, ...]:
    """The arguments of :func:`server.compute.tasks.constraints.run_zero_dynamics` from a
    request (:func:`server.api.routes.constraints.model_and_constraints` builds them)."""
    model, constraint, after = await model_and_constraints(services, body, "constraint",
                                                           "next_constraint")
    after = constraint if after is None else after
    limits = {"u_max": body.u_max, "min_normal_force": body.min_normal_force, "mu": body.mu}
    return (model, constraint, after, body.unit_normal(), limits, body.num, body.max_points,
            body.step_time_z0, body.portrait_z0, body.iterate_steps, body.return_map_z)


@router.post("/zero-dynamics", response_model=ZeroDynamicsResult | WalkerZeroDynamicsResult,
             responses=error_responses(413, 422, 503), summary="Zero dynamics of a constraint",
             description="On `q = Φ(θ)` the walker obeys `α θ̈ + β θ̇² + γ = 0`, so "
                         "`Z = θ̇²` is `Γ Z0 + Ψ` in closed form (docs/theory.md §8). "
                         "Computed on `num` grid points and returned on at most "
                         "`max_points`: α, β, γ, Γ, Ψ, energies, the hip torque and the "
                         "stance-foot forces as coefficients affine in Z; the admissible "
                         "entry speeds under the limits given; the impact factor δ to "
                         "`next_constraint` (default: the same, periodic) and its invariance "
                         "defect; the restricted fixed point; step times, phase-portrait "
                         "curves and step-to-step iterates for the entry speeds asked; the "
                         "pointwise feasible band of the portrait and the restricted "
                         "return map. A constraint on which α "
                         "vanishes is a 422 naming θ. Any walker's outputs ('outputs', or "
                         "'initial': the gait optimiser's starting design) on any walker "
                         "answer WalkerZeroDynamicsResult by gaitcore's hybrid zero dynamics "
                         "(docs/theory.md §13): the same quantities, one torque per motor "
                         "(`u_max` bounds every motor; default the walker's own limits), "
                         "limits named 'torque:<joint>', and their pointwise band. The compass "
                         "gait's kinds need a compass walker (a 422 says so).")
async def analyse(body: Annotated[ZeroDynamicsRequest, Body(openapi_examples=EXAMPLES)],
                  services: ServicesDep) -> Response:
    out = await services.compute("zero_dynamics", *await analyse_args(services, body))
    return Response(out, media_type="application/json")
