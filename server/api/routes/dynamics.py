"""POST /api/dynamics: M, C, G, accelerations and energies at one state, of any walker.

A general walker (a preset, links, a URDF document) is built in a worker process, never
in the event loop (:meth:`~server.services.Services.walker`): a large URDF cannot
stall the server; the equations at one state are then cheap.
"""

from __future__ import annotations

from typing import Annotated

import numpy as np
from fastapi import APIRouter, Body

from server.api.convert import dynamics_result, walker_dynamics_result
from server.api.errors import InputError, core_input, error_responses
from server.api.schemas.common import DrakeState, compass_of
from server.api.schemas.dynamics import DynamicsRequest, DynamicsResult, WalkerDynamicsResult
from server.services import Services, ServicesDep

router = APIRouter(tags=["dynamics"])

EXAMPLES = {
    "drake": {"summary": "Drake's test state, with a hip torque",
              "value": {"model": "goswami", "u": 1.0,
                        "state": {"convention": "drake", "x": [0.1, -0.2, 0.3, -0.4]}}},
    "seed": {"summary": "Seed coordinates, explicit parameters",
             "value": {"model": {"leg_mass": 5.0, "leg_length": 1.0,
                                 "leg_com_from_foot": 0.5, "leg_inertia": 0.4167,
                                 "hip_mass": 0.0, "gravity": 9.81},
                       "state": {"convention": "seed", "q": [1.8, -3.6], "dq": [0.5, -1.0]}}},
    "rabbit": {"summary": "RABBIT standing straight, rates and four motor torques",
               "value": {"model": "rabbit", "u": [10.0, -5.0, 5.0, 0.0],
                         "state": {"convention": "seed",
                                   "q": [1.5708, 0.0, -3.1416, 3.1416, 0.0],
                                   "dq": [0.5, 0.0, 0.0, 0.0, 0.0]}}},
}


async def _general(body: DynamicsRequest, services: Services) -> WalkerDynamicsResult:
    walker = await services.walker(body.model)
    if isinstance(body.state, DrakeState):
        raise InputError(f"Drake's angles are the compass gait's: give walker "
                         f"{walker.name!r}'s state as its own {walker.n} coordinates "
                         f"{{convention: 'seed', q, dq}}", ("body", "state", "drake"))
    q, dq = body.state.seed()
    if q.size != walker.n:
        raise InputError(f"state.q must have the walker's n = {walker.n} coordinates, got "
                         f"{q.size}", ("body", "state", "seed", "q"))
    m = len(walker.actuated)
    u = np.full(m, float(body.u)) if isinstance(body.u, float) else np.array(body.u)
    if u.size != m:
        motors = ", ".join(walker.links[i].joint_name or walker.links[i].name
                           for i in walker.actuated)
        raise InputError(f"u must be one number or one per motor ({m}: {motors}), got "
                         f"{u.size}", ("body", "u"))
    return walker_dynamics_result(walker, q, dq, u, body.stance_foot)


@router.post("/dynamics", response_model=DynamicsResult | WalkerDynamicsResult,
             responses=error_responses(413, 422), summary="Equations of motion at a state",
             description="`M q̈ + C q̇ + G = B u` (docs/theory.md §3) at the state, in seed "
                         "coordinates or Drake's; with accelerations, energies, the angular "
                         "momentum about the stance foot and the points' world positions. "
                         "Any other walker (RABBIT, the three-link walker, links, a URDF) "
                         "answers WalkerDynamicsResult at a state of its own n coordinates "
                         "({convention: 'seed', q, dq}; docs/theory.md §4.2): M, C, "
                         "G, h = C q̇ + G, B, q̈ under `u` (one number for every motor or one "
                         "per motor), energies, angular momentum and every named point.")
async def dynamics(body: Annotated[DynamicsRequest, Body(openapi_examples=EXAMPLES)],
                   services: ServicesDep) -> DynamicsResult | WalkerDynamicsResult:
    model = compass_of(body.model)
    if model is None:
        return await _general(body, services)
    if not isinstance(body.state, DrakeState) and len(body.state.q) != 2:
        raise InputError(f"state.q must have the compass gait's 2 coordinates (q1, q2), got "
                         f"{len(body.state.q)}", ("body", "state", "seed", "q"))
    if isinstance(body.u, list):
        raise InputError("the compass gait has one motor, the hip: u must be one number",
                         ("body", "u"))
    with core_input():
        q, dq = body.state.seed()
    return dynamics_result(model, q, dq, body.u, body.stance_foot)
