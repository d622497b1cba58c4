"""POST /api/constraints/evaluate: a virtual constraint sampled on a θ grid.

The compass gait's ``q2 = φ(q1)`` ('bezier', 'linear', 'step', 'gait') on a compass walker;
any walker's outputs ('outputs', 'initial') on any walker, the compass gait included.
"""

from __future__ import annotations

import json
from typing import Annotated, Any

from fastapi import APIRouter, Body, Response

from gaitcore import as_walker
from server.api.errors import InputError, core_input, error_responses
from server.api.schemas.common import compass_of, spec_name
from server.api.schemas.constraint import (
    WALKER_KINDS,
    EvaluateRequest,
    EvaluateResult,
    GaitSpec,
    OutputsConstraint,
    WalkerEvaluateResult,
    gait_info,
)
from server.services import Services, ServicesDep

router = APIRouter(prefix="/constraints", tags=["constraints"])

EXAMPLES = {
    "bezier": {"summary": "A quintic Bézier on [1.34, 1.80] rad",
               "value": {"constraint": {"kind": "bezier", "theta0": 1.3408, "thetaf": 1.8008,
                                        "coefficients": [-3.60, -3.45, -3.52, -3.68, -3.67,
                                                         -3.60]}, "num": 101}},
    "linear": {"summary": "The course notes' q2 = −2 q1: the swing foot level with the stance foot",
               "value": {"constraint": {"kind": "linear", "slope": -2.0, "offset": 0.0}}},
    "step": {"summary": "A 0.3 m step up 2 cm, after a 0.25 m step",
             "value": {"constraint": {"kind": "step", "step_length": 0.3,
                                      "height_change": 0.02, "previous_step_length": 0.25,
                                      "slope_start": 0.0, "slope_end": 1.5}}},
    "gait": {"summary": "The 'flat' HZD gait's constraint, on a wider θ range",
             "value": {"constraint": {"kind": "gait", "name": "flat"}, "num": 401,
                       "theta_start": 1.4, "theta_end": 1.8}},
    "initial": {"summary": "RABBIT's starting design: straight-line outputs, 0.3 m steps",
                "value": {"model": "rabbit", "constraint": {"kind": "initial",
                                                            "step_length": 0.3}, "num": 51}},
}


async def model_and_constraints(services: Services, body: Any, *names: str
                                ) -> tuple[Any, ...]:
    """The walker of ``body.model`` and the constraints of the fields ``names`` (None where
    not given), built for it.

    A compass walker with the compass gait's constraints stays the compass gait (its closed
    forms, the responses as they were). A walker's outputs go with any walker, built in a
    worker (a URDF is parsed there); an 'initial' design is left for the worker to solve.
    A compass constraint on a walker that is not the compass gait, or constraints of both
    families, are 422s saying what to send instead.
    """
    specs = [getattr(body, name) for name in names]
    general = specs[0].kind in WALKER_KINDS
    for name, spec in zip(names[1:], specs[1:], strict=True):
        if spec is not None and (spec.kind in WALKER_KINDS) != general:
            raise InputError(f"{name} must be of the same family as {names[0]}: both the "
                             "compass gait's q2 = φ(q1) or both a walker's outputs",
                             ("body", name, spec.kind))
    model: Any = compass_of(body.model)
    if model is None:
        if not general:
            raise InputError(
                f"a '{specs[0].kind}' constraint is the compass gait's q2 = φ(q1), and walker "
                f"{spec_name(body.model)} is not the compass gait: send kind 'outputs' (one "
                f"Bézier per motor, e.g. the constraint of a POST /api/gaits/optimize result) "
                f"or 'initial' (a starting design)", ("body", names[0], specs[0].kind))
        try:
            model = await services.compute("build_walker", body.model)
        except InputError as exc:
            raise InputError(exc.message, ("body", "model")) from exc
    if not general:
        built = []
        for name, spec in zip(names, specs, strict=True):
            with core_input(("body", name)):
                built.append(None if spec is None else spec.build(model))
        return (model, *built)
    walker = as_walker(model)
    outputs: list[Any] = []
    for name, spec in zip(names, specs, strict=True):
        if not isinstance(spec, OutputsConstraint):
            outputs.append(spec)  # None, or an InitialOutputsConstraint the worker solves
            continue
        m, n = len(spec.H0), len(spec.c)
        if n != walker.n or m != len(walker.actuated):
            raise InputError(f"the outputs have {m} rows on {n} coordinates; walker "
                             f"{walker.name!r} has {len(walker.actuated)} motors on "
                             f"{walker.n} coordinates (H0 must be {len(walker.actuated)} × "
                             f"{walker.n})", ("body", name, "outputs", "H0"))
        with core_input(("body", name)):
            outputs.append(spec.build(walker))
    return (walker, *outputs)


@router.post("/evaluate", response_model=EvaluateResult | WalkerEvaluateResult,
             responses=error_responses(413, 422, 503), summary="Sample a virtual constraint",
             description="φ, φ', φ'' of `q2 = φ(q1)` on `num` evenly spaced θ (default: the "
                         "constraint's [θ0, θf]; a Bézier is held flat outside it), with the "
                         "swing-foot and hip paths in the world frame relative to the stance "
                         "foot. `constraint` in the response is the curve as built ('step' "
                         "and 'gait' resolve to 'bezier'), to send back or edit. A walker's "
                         "outputs ('outputs', or 'initial': the gait optimiser's starting "
                         "design) on any walker answer WalkerEvaluateResult: each output "
                         "h_d(θ) with h_d', h_d'' by its joint's name, q = Φ(θ) and the same "
                         "paths; 'initial' resolves to 'outputs'. The compass gait's kinds "
                         "need a compass walker (a 422 says so).")
async def evaluate(body: Annotated[EvaluateRequest, Body(openapi_examples=EXAMPLES)],
                   services: ServicesDep) -> Response:
    model, constraint = await model_and_constraints(services, body, "constraint")
    out = await services.compute("evaluate_constraint", model, constraint, body.theta_start,
                                 body.theta_end, body.num)
    if isinstance(body.constraint, GaitSpec):
        data = json.loads(out)
        data["gait"] = gait_info(body.constraint.name).model_dump()
        out = json.dumps(data)
    return Response(out, media_type="application/json")
