"""Shared schema pieces: strict request models, the walker's parameters, states."""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Annotated, Literal, TypeVar

import numpy as np
from pydantic import BaseModel, ConfigDict, Discriminator, Field, Tag, model_validator

from gaitcore import CompassGait, from_drake


class Request(BaseModel):
    """Base of request bodies: unknown fields and NaN/Infinity are errors."""

    model_config = ConfigDict(extra="forbid", allow_inf_nan=False, strict=True)


#: Bounded finite numbers used across requests.
Angle = Annotated[float, Field(ge=-100.0, le=100.0, description="[rad]")]
Rate = Annotated[float, Field(ge=-100.0, le=100.0, description="[rad/s]")]
Coordinate = Annotated[float, Field(ge=-1e6, le=1e6, description="[m]")]
Pair = tuple[float, float]


_T = TypeVar("_T")
#: A JSON array of exactly two items, ``Two[Angle]`` (requests are strict: lists, not tuples).
Two = Annotated[list[_T], Field(min_length=2, max_length=2)]


class ModelParameters(Request):
    """The compass gait's parameters (gaitcore.CompassGait), SI units."""

    model_config = ConfigDict(json_schema_extra={"examples": [{**CompassGait.goswami().to_dict()}]})

    leg_mass: float = Field(ge=1e-3, le=1e4, description="mass of each leg [kg]")
    leg_length: float = Field(ge=1e-2, le=100.0, description="leg length [m]")
    leg_com_from_foot: float = Field(gt=0, le=100.0,
                                     description="foot to leg centre of mass [m], "
                                                 "< leg_length")
    leg_inertia: float = Field(ge=0, le=1e4, description="leg inertia about its COM [kg·m²]")
    hip_mass: float = Field(ge=0, le=1e5, description="point mass at the hip [kg]")
    gravity: float = Field(ge=1e-2, le=100.0, description="gravitational acceleration [m/s²]")

    @model_validator(mode="after")
    def _com_on_leg(self) -> ModelParameters:
        if not self.leg_com_from_foot < self.leg_length:
            raise ValueError(f"leg_com_from_foot must lie in (0, leg_length) = "
                             f"(0, {self.leg_length}), got {self.leg_com_from_foot}")
        if mass_matrix_conditioning(self) < MIN_CONDITIONING:
            raise ValueError(
                "these parameters make the mass matrix M(q) singular or nearly so with the "
                "legs together (det M / (M11 M22) < 1e-8): the stance leg has almost no "
                "inertia about its foot; raise leg_com_from_foot, leg_inertia or hip_mass")
        return self

    def build(self) -> CompassGait:
        return CompassGait(**self.model_dump())


#: Least ``min det M / (M11 M22)`` accepted: below it M⁻¹ is numerically meaningless.
MIN_CONDITIONING = 1e-8


def mass_matrix_conditioning(p: ModelParameters) -> float:
    """``min over q2 of det M / (M11 M22)`` for M of docs/theory.md §3.

    ``det M`` is a concave quadratic in ``c = cos q2`` (its ``c²`` coefficient is
    ``−(m l b)²``), so the minimum is at ``c = ±1``.
    """
    m, l, a = p.leg_mass, p.leg_length, p.leg_com_from_foot
    b = l - a
    i1, i2 = p.leg_inertia + m * a * a, p.leg_inertia
    worst = math.inf
    for c in (-1.0, 1.0):
        m11 = i1 + i2 + p.hip_mass * l * l + m * (l * l + b * b + 2.0 * l * b * c)
        m12 = i2 + m * (b * b + l * b * c)
        m22 = i2 + m * b * b
        scale = m11 * m22
        worst = min(worst, (scale - m12 * m12) / scale if scale > 0.0 else 0.0)
    return worst


PRESETS: dict[str, tuple[str, Callable[[], CompassGait]]] = {
    "seed": ("Two uniform rods, no hip mass (the course notes' walker).", CompassGait.seed),
    "goswami": ("Point-mass legs and a 10 kg hip (Goswami et al. 1998, Drake).",
                CompassGait.goswami),
    "heavy_hip": ("Uniform-rod legs under a 40 kg hip: the planning walker (its primitives "
                  "admit wide speed intervals).", CompassGait.heavy_hip),
}
PresetName = Literal["seed", "goswami", "heavy_hip"]


def _model_tag(value: object) -> str:
    return "preset" if isinstance(value, str) else "parameters"


#: A walker: a preset's name, or explicit parameters.
ModelSpec = Annotated[
    Annotated[PresetName, Tag("preset")] | Annotated[ModelParameters, Tag("parameters")],
    Discriminator(_model_tag),
    Field(description="a preset name ('seed', 'goswami', 'heavy_hip') or explicit parameters"),
]


def build_model(spec: str | ModelParameters) -> CompassGait:
    if isinstance(spec, ModelParameters):
        return spec.build()
    return PRESETS[spec][1]()


class SeedState(Request):
    """Seed coordinates: ``q = (q1, q2)`` stance angle from the ground and swing angle
    relative to the stance leg [rad]; ``dq`` their rates [rad/s]."""

    convention: Literal["seed"] = "seed"
    q: Two[Angle] = Field(description="(q1, q2) [rad]")
    dq: Two[Rate] = Field(description="(q̇1, q̇2) [rad/s]")

    def seed(self) -> tuple[np.ndarray, np.ndarray]:
        return np.array(self.q), np.array(self.dq)


class DrakeState(Request):
    """Drake's absolute angles from the vertical: ``x = [θ_st, θ_sw, θ̇_st, θ̇_sw]``."""

    convention: Literal["drake"]
    x: Annotated[list[Annotated[float, Field(ge=-100.0, le=100.0)]],
                 Field(min_length=4, max_length=4,
                       description="[θ_st, θ_sw] [rad], [θ̇_st, θ̇_sw] [rad/s]")]

    def seed(self) -> tuple[np.ndarray, np.ndarray]:
        return from_drake(np.array(self.x))


def _state_tag(value: object) -> str | None:
    if isinstance(value, dict):
        return value.get("convention", "seed")
    return getattr(value, "convention", None)


#: A state in either convention, told apart by ``convention`` (default "seed").
State = Annotated[
    Annotated[SeedState, Tag("seed")] | Annotated[DrakeState, Tag("drake")],
    Discriminator(_state_tag),
    Field(description="model (q, dq) or Drake's [θ_st, θ_sw, θ̇_st, θ̇_sw]"),
]
