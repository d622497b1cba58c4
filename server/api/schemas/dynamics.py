"""POST /api/dynamics: the equations of motion and energies at one state.

The compass gait answers :class:`DynamicsResult` (its seed and Drake coordinates); any
other walker :class:`WalkerDynamicsResult`, at a state of its n coordinates.
"""

from __future__ import annotations

from typing import Annotated, Literal

import numpy as np
from pydantic import BaseModel, Discriminator, Field, Tag, model_validator

from server.api.schemas.common import (
    Angle,
    Coordinate,
    DrakeState,
    ModelParameters,
    Pair,
    Rate,
    Request,
    SeedState,
    Two,
)
from server.api.schemas.walker import MAX_LINKS, WalkerSpec

Torque = Annotated[float, Field(ge=-1e5, le=1e5, description="[N·m]")]


class CoordinatesState(Request):
    """A state of any walker in its own coordinates (docs/theory.md §4.1): ``q[0]`` the
    stance link's angle from the ground, the rest joint angles [rad]; ``dq`` their rates."""

    convention: Literal["coordinates"]
    q: Annotated[list[Angle], Field(min_length=1, max_length=MAX_LINKS,
                                    description="the n coordinates [rad]")]
    dq: Annotated[list[Rate], Field(min_length=1, max_length=MAX_LINKS,
                                    description="their rates [rad/s]")]

    @model_validator(mode="after")
    def _same_length(self) -> CoordinatesState:
        if len(self.q) != len(self.dq):
            raise ValueError(f"q and dq must have the same length, got {len(self.q)} and "
                             f"{len(self.dq)}")
        return self

    def seed(self) -> tuple[np.ndarray, np.ndarray]:
        return np.array(self.q), np.array(self.dq)


def _state_tag(value: object) -> str | None:
    if isinstance(value, dict):
        return value.get("convention", "seed")
    return getattr(value, "convention", None)


#: The state of a dynamics request: the compass gait's conventions, or any walker's own.
DynamicsState = Annotated[
    Annotated[SeedState, Tag("seed")] | Annotated[DrakeState, Tag("drake")]
    | Annotated[CoordinatesState, Tag("coordinates")],
    Discriminator(_state_tag),
    Field(description="the compass gait's (q, dq) or Drake's [θ_st, θ_sw, θ̇_st, θ̇_sw]; or "
                      "any walker's n coordinates {convention: 'coordinates', q, dq}"),
]


class DynamicsRequest(Request):
    """A walker, a state and the motor torques."""

    model: WalkerSpec = "goswami"
    state: DynamicsState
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
