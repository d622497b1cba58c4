"""POST /api/dynamics: the equations of motion and energies at one state.

The compass gait answers :class:`DynamicsResult` (its seed and Drake coordinates); any
other walker :class:`WalkerDynamicsResult`, at a state of its own n coordinates
(``{convention: 'seed', q, dq}``).
"""

from __future__ import annotations

from typing import Annotated

from pydantic import BaseModel, Field

from server.api.schemas.common import Coordinate, ModelParameters, Pair, Request, Two
from server.api.schemas.state import WalkerState
from server.api.schemas.walker import MAX_LINKS, WalkerSpec

Torque = Annotated[float, Field(ge=-1e5, le=1e5, description="[N·m]")]


class DynamicsRequest(Request):
    """A walker, a state and the motor torques."""

    model: WalkerSpec = "goswami"
    state: WalkerState
    u: Torque | Annotated[list[Torque], Field(min_length=1, max_length=MAX_LINKS - 1)] = Field(
        0.0, description="hip torque [N·m]; a general walker: one number for every motor or "
                         "one per motor")
    stance_foot: Two[Coordinate] = Field(
        [0.0, 0.0], description="world position of the stance foot [m] (kinematics and V)")


class Points(BaseModel):
    """World positions (x forward, y up) [m]."""

    stance_foot: Pair
    stance_com: Pair
    hip: Pair
    swing_com: Pair
    swing_foot: Pair


class DynamicsResult(BaseModel):
    """``M q̈ + C q̇ + G = B u`` at the state (docs/theory.md §3), and what follows from it."""

    model: ModelParameters
    q: Pair = Field(description="seed coordinates [rad]")
    dq: Pair = Field(description="[rad/s]")
    drake_state: tuple[float, float, float, float]
    u: float
    mass_matrix: tuple[Pair, Pair] = Field(description="M(q) [kg·m²]")
    coriolis: tuple[Pair, Pair] = Field(description="C(q, q̇)")
    gravity_vector: Pair = Field(description="G(q) = ∂V/∂q [N·m]")
    B: Pair = Field(description="actuation matrix: the hip torque acts on q2")
    accelerations: Pair = Field(description="q̈ = M⁻¹(B u − C q̇ − G) [rad/s²]")
    drake_accelerations: Pair = Field(description="[θ̈_st, θ̈_sw] in Drake's convention")
    kinetic_energy: float = Field(description="[J]")
    potential_energy: float = Field(description="[J], zero at the stance foot's height 0")
    energy: float = Field(description="[J]")
    angular_momentum: float = Field(
        description="about the stance foot, world z out of the page [kg·m²/s]")
    points: Points


class WalkerDynamicsResult(BaseModel):
    """``M q̈ + h = B u`` (``h = C q̇ + G``) of a general walker at the state
    (docs/theory.md §4.2), and what follows from it."""

    walker: str
    coordinates: list[str] = Field(description="each coordinate's joint (q[0]: the stance "
                                               "foot's)")
    motors: list[str] = Field(description="each motor's joint, the columns of B")
    q: list[float] = Field(description="[rad]")
    dq: list[float] = Field(description="[rad/s]")
    u: list[float] = Field(description="motor torques [N·m]")
    mass_matrix: list[list[float]] = Field(description="M(q) [kg·m²], n × n")
    coriolis: list[list[float]] = Field(description="C(q, q̇) [kg·m²/s], n × n")
    gravity_vector: list[float] = Field(description="G(q) = ∂V/∂q [N·m]")
    bias: list[float] = Field(description="h = C q̇ + G [N·m]")
    B: list[list[float]] = Field(description="actuation matrix, n × m")
    accelerations: list[float] = Field(description="q̈ = M⁻¹(B u − h) [rad/s²]")
    kinetic_energy: float = Field(description="[J]")
    potential_energy: float = Field(description="[J], zero at the stance foot's height 0")
    energy: float = Field(description="[J]")
    angular_momentum: float = Field(
        description="about the stance foot, world z out of the page [kg·m²/s]")
    points: dict[str, Pair] = Field(description="every named point's world position [m]")
