"""Shared schema pieces: strict request models, the walker's parameters, states."""

from __future__ import annotations

import dataclasses
from collections.abc import Callable
from typing import Annotated, Any, Literal, TypeVar

import numpy as np
from pydantic import BaseModel, ConfigDict, Discriminator, Field, Tag, model_validator

from gaitcore import CompassGait, from_drake
from server.api.errors import InputError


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


#: The server's own range of each walker parameter (its upper end, and a floor that keeps
#: requests' work and numbers finite), beside gaitcore's bound in the field's metadata.
SERVER_RANGE: dict[str, tuple[float | None, float]] = {
    "leg_mass": (1e-3, 1e4), "leg_length": (1e-2, 100.0), "leg_com_from_foot": (None, 100.0),
    "leg_inertia": (None, 1e4), "hip_mass": (None, 1e5), "gravity": (1e-2, 100.0)}


def core_field(dc: type, name: str, floor: float | None, top: float) -> Any:
    """A pydantic ``Field`` for the dataclass ``dc``'s field ``name``: gaitcore's bound
    (``gt``/``ge``), meaning and unit from the field's metadata, then the server's range
    (``floor``, ``top``)."""
    meta = next(f for f in dataclasses.fields(dc) if f.name == name).metadata
    bounds = {k: meta[k] for k in ("gt", "ge") if k in meta}
    if floor is not None:
        bounds["ge"] = max(floor, bounds.get("ge", floor))
    relation = f", < {meta['lt']}" if "lt" in meta else ""
    return Field(le=top, description=f"{meta['doc']} [{meta['unit']}]{relation}", **bounds)


class ModelParameters(Request):
    """The compass gait's parameters (gaitcore.CompassGait), SI units; checked by
    gaitcore itself (its ValueError sentence names the field)."""

    model_config = ConfigDict(json_schema_extra={"examples": [{**CompassGait.goswami().to_dict()}]})

    leg_mass: float = core_field(CompassGait, "leg_mass", *SERVER_RANGE["leg_mass"])
    leg_length: float = core_field(CompassGait, "leg_length", *SERVER_RANGE["leg_length"])
    leg_com_from_foot: float = core_field(CompassGait, "leg_com_from_foot",
                                          *SERVER_RANGE["leg_com_from_foot"])
    leg_inertia: float = core_field(CompassGait, "leg_inertia", *SERVER_RANGE["leg_inertia"])
    hip_mass: float = core_field(CompassGait, "hip_mass", *SERVER_RANGE["hip_mass"])
    gravity: float = core_field(CompassGait, "gravity", *SERVER_RANGE["gravity"])

    @model_validator(mode="after")
    def _gaitcore_accepts(self) -> ModelParameters:
        self.build()  # gaitcore's ValueError: a 422 at `model.parameters`
        return self

    def build(self) -> CompassGait:
        return CompassGait(**self.model_dump())


def model_out(model: CompassGait) -> ModelParameters:
    """A walker in a response, built without validating it again."""
    fields: dict[str, Any] = model.to_dict()
    return ModelParameters.model_construct(**fields)


def pair(a: np.ndarray) -> tuple[float, float]:
    """Two numbers of a response (a ``Pair``)."""
    x, y = np.asarray(a, dtype=float).tolist()
    return (x, y)


def pairs(a: np.ndarray) -> list[tuple[float, float]]:
    """Rows of two numbers of a response (a ``list[Pair]``)."""
    return list(map(tuple, np.asarray(a, dtype=float).reshape(-1, 2).tolist()))


PRESETS: dict[str, tuple[str, Callable[[], CompassGait]]] = {
    "seed": ("Two uniform rods, no hip mass (the course notes' walker).", CompassGait.seed),
    "goswami": ("Point-mass legs and a 10 kg hip (Goswami et al. 1998, Drake).",
                CompassGait.goswami),
    "heavy_hip": ("Uniform-rod legs under a 40 kg hip: the planning walker (its primitives "
                  "admit wide speed intervals).", CompassGait.heavy_hip),
}
#: The walker presets that are the compass gait (their requests keep its closed forms).
COMPASS_PRESETS = frozenset(PRESETS)


def is_compass(spec: object) -> bool:
    """Whether a ``model`` spec is the compass gait's (a compass preset's name or compass
    parameters): its requests keep the compass gait's closed forms."""
    return isinstance(spec, ModelParameters) or (isinstance(spec, str)
                                                 and spec in COMPASS_PRESETS)


def compass_of(spec: object) -> CompassGait | None:
    """The compass gait of a ``model`` spec that is one (:func:`is_compass`); ``None`` for
    every other walker."""
    if isinstance(spec, ModelParameters):
        return spec.build()
    if isinstance(spec, str) and spec in COMPASS_PRESETS:
        return PRESETS[spec][1]()
    return None


def spec_name(spec: object) -> str:
    """How a sentence names the walker of a ``model`` spec, without building it."""
    if isinstance(spec, str):
        return repr(spec)
    name = getattr(spec, "name", None)
    kind = getattr(spec, "kind", "walker")
    return repr(name) if name else f"the {kind} walker"


def not_compass(spec: object, what: str, instead: str) -> str:
    """The sentence for a walker that is not the compass gait where ``what`` needs it."""
    return (f"{what} needs the compass gait (a preset 'seed', 'goswami' or 'heavy_hip', or "
            f"compass parameters); walker {spec_name(spec)} is not one: {instead}")


def compass_only(spec: object, what: str, instead: str) -> CompassGait:
    """The compass gait of ``spec``; for any other walker an :class:`InputError` (a 422 at
    ``model``) saying that ``what`` needs the compass gait and to use ``instead``."""
    model = compass_of(spec)
    if model is None:
        raise InputError(not_compass(spec, what, instead), ("body", "model"))
    return model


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
