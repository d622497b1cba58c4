"""Walkers: the presets with their drawings and parameters, and any walker described.

``GET /api/walkers`` lists ``gaitcore.WALKERS``; ``POST /api/walkers/describe`` validates
any walker spec (a preset name, compass parameters, links or a URDF document) and answers
its structure, parameters (units, bounds) and drawing at a posture, all from gaitcore's
kinematics. Both are computed in a worker process; the presets once per server.
"""

from __future__ import annotations

from typing import Annotated

from fastapi import APIRouter, Body, Response

from server.api.errors import InputError, error_responses
from server.api.schemas.walker import DescribeRequest
from server.api.schemas.walker_description import WalkerDescription
from server.services import ServicesDep

router = APIRouter(prefix="/walkers", tags=["walkers"])

#: The presets' descriptions, computed on the first request (they never change).
_PRESETS: dict[str, bytes] = {}

THREE_LINK = {"kind": "links", "name": "stick", "links": [
    {"name": "stance_leg", "parent": -1, "com": [0.5, 0.0], "mass": 20.0, "inertia": 0.5},
    {"name": "swing_leg", "parent": 0, "com": [0.5, 0.0], "mass": 5.0, "inertia": 0.4,
     "joint": [1.0, 0.0], "actuated": True, "joint_name": "hip"}],
    "points": {"hip": {"link": 0, "x": 1.0, "y": 0.0},
               "swing_foot": {"link": 1, "x": 1.0, "y": 0.0}}}
EXAMPLES = {
    "rabbit": {"summary": "RABBIT, standing", "value": {"model": "rabbit"}},
    "compass": {"summary": "Compass parameters",
                "value": {"model": {"kind": "compass", "leg_mass": 5.0, "leg_length": 1.0,
                                    "leg_com_from_foot": 0.5, "leg_inertia": 0.0,
                                    "hip_mass": 10.0, "gravity": 9.81}}},
    "links": {"summary": "Two links, no mirror data (drawn at q = (π/2, 0))",
              "value": {"model": THREE_LINK}},
}


@router.get("", response_model=list[WalkerDescription], responses=error_responses(503),
            summary="The preset walkers, described",
            description="Every preset of gaitcore.WALKERS: its links, joints and motors, "
                        "masses and inertias, each parameter with its unit and bounds, and "
                        "its drawing (link segments, joints, masses; world frame, stance "
                        "foot at the origin) in the standing posture. Use a preset's name "
                        "as any request's `model`, or edit its `form` and send that.")
async def presets(services: ServicesDep) -> Response:
    if "all" not in _PRESETS:
        _PRESETS["all"] = await services.compute("walker_presets")
    return Response(_PRESETS["all"], media_type="application/json")


@router.post("/describe", response_model=WalkerDescription,
             responses=error_responses(413, 422, 503), summary="Validate and draw any walker",
             description="Builds the walker of `model` with gaitcore (a URDF document is "
                         "parsed strictly: no DOCTYPE, entities or external references; at "
                         "most 256 KiB) and answers its description as GET /api/walkers "
                         "does, drawn at `q` or standing. What gaitcore rejects (a singular "
                         "mass matrix, a mirror that is no symmetry, a malformed URDF "
                         "element) is a 422 naming it.")
async def describe(body: Annotated[DescribeRequest, Body(openapi_examples=EXAMPLES)],
                   services: ServicesDep) -> Response:
    try:
        out = await services.compute("describe_walker", body.model, body.q)
    except InputError as exc:  # gaitcore's sentence names the element; the field is model
        raise InputError(exc.message, ("body", "q" if exc.message.startswith("q ")
                                       else "model")) from exc
    return Response(out, media_type="application/json")
