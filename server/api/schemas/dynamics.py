"""POST /api/dynamics: the equations of motion and energies at one state."""

from __future__ import annotations

from pydantic import BaseModel, Field

from server.api.schemas.common import (
    Coordinate,
    ModelParameters,
    ModelSpec,
    Pair,
    Request,
    State,
    Two,
)


class DynamicsRequest(Request):
    """A walker, a state and a hip torque."""

    model: ModelSpec = "goswami"
    state: State
    u: float = Field(0.0, ge=-1e5, le=1e5, description="hip torque [N·m]")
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
