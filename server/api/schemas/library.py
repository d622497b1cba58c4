"""Primitive libraries: building one (a job), listing them, one library's primitives.

A library is built for any walker (:data:`~server.api.schemas.walker.WalkerSpec`): a
compass gait (a compass preset or compass parameters) by ``gaitcore.build_library`` from
``spec`` (:class:`LibrarySpecBody`), any other walker by
``gaitcore.build_walker_library`` from ``walker_spec`` (:class:`GaitLibrarySpecBody`).
Every library is listed with its walker (:class:`LibraryWalker`: name, preset, the
``links`` form and a key of its description), which a plan or execution checks.
"""

from __future__ import annotations

import functools
import hashlib
import json
import math
from dataclasses import asdict
from typing import Annotated, Any, Literal

import numpy as np
from pydantic import BaseModel, Field, model_validator

from gaitcore import (
    WALKERS,
    CompassGait,
    GaitLibrarySpec,
    GaitLimits,
    LibrarySpec,
    PrimitiveLibrary,
    as_walker,
)
from gaitcore.planning.library import describe_walker
from server.api.schemas.common import ModelParameters, Pair, Request, Two, compass_of
from server.api.schemas.walker import WalkerSpec, walker_form

#: Bounds of a library built on request: its size is configurations² × shapes primitives.
MAX_CONFIGURATIONS = 64
MAX_SHAPES = 8
GRID = (51, 2001)
#: A general walker's library: optimal gaits (one per step length) and Bézier degree.
MAX_STEP_LENGTHS = 8
MAX_DEGREE = 9
#: Primitives one GET /api/libraries/{id} returns at most (page with offset).
MAX_DETAIL = 5000

#: A library's id: "default", or the hex id of a built one.
LibraryId = Annotated[str, Field(min_length=1, max_length=64, pattern=r"^[A-Za-z0-9_-]+$",
                                 description="a library id from GET /api/libraries")]

StepLength = Annotated[float, Field(gt=0.0, le=2.0, description="[m]")]
#: A general walker's library shape: a scaling of the optimal gait's inner bend, and a
#: torso lean [rad].
Bend = Annotated[float, Field(ge=-5.0, le=5.0)]
MAX_LEAN = 1.0
HeightChange = Annotated[float, Field(ge=-1.0, le=1.0, description="[m]")]
Offset = Annotated[float, Field(ge=-3.0, le=3.0, description="[rad]")]


class LibrarySpecBody(Request):
    """How to build a library (gaitcore.LibrarySpec): a grid of foot configurations
    (``step_lengths × height_changes``, or explicit ``pairs``) and the primitive shapes."""

    step_lengths: list[StepLength] = Field(
        default_factory=lambda: list(LibrarySpec.step_lengths), min_length=1,
        max_length=MAX_CONFIGURATIONS, description="strictly increasing [m]")
    height_changes: list[HeightChange] = Field(
        default_factory=lambda: list(LibrarySpec.height_changes), min_length=1,
        max_length=MAX_CONFIGURATIONS, description="strictly increasing [m]")
    slope_end: float = Field(LibrarySpec.slope_end, ge=-10.0, le=10.0,
                             description="φ'(θf) of every primitive when touchdown_descent "
                                         "is null")
    touchdown_descent: float | None = Field(
        LibrarySpec.touchdown_descent, ge=0.0, le=2.0,
        description="vertical over horizontal speed of the swing foot coming down onto its "
                    "foothold; sets each landing configuration's φ'(θf); null: slope_end")
    shapes: list[Two[Offset]] = Field(
        default_factory=lambda: [list(s) for s in LibrarySpec.shapes], min_length=1,
        max_length=MAX_SHAPES, description="offsets of the two inner Bézier coefficients [rad]")
    u_max: float | None = Field(LibrarySpec.u_max, gt=0.0, le=1e4,
                                description="hip torque limit [N·m]; null: none")
    mu: float | None = Field(LibrarySpec.mu, gt=0.0, le=10.0,
                             description="friction coefficient; null: none")
    min_normal_force: float | None = Field(LibrarySpec.min_normal_force, ge=0.0, le=1e5,
                                           description="least stance normal force [N]")
    grid: int = Field(LibrarySpec.grid, ge=GRID[0], le=GRID[1],
                      description="zero-dynamics grid points per primitive")
    min_step_length: float = Field(LibrarySpec.min_step_length, ge=0.0, le=1.0,
                                   description="the guard's minimum step length [m]")
    pairs: Annotated[list[Two[float]] | None,
                     Field(min_length=1, max_length=MAX_CONFIGURATIONS,
                           description="explicit (step_length, height_change) "
                                       "configurations instead of the grid")] = None

    @model_validator(mode="after")
    def _bounded(self) -> LibrarySpecBody:
        n = len(self.pairs) if self.pairs is not None else (
            len(self.step_lengths) * len(self.height_changes))
        if n > MAX_CONFIGURATIONS:
            raise ValueError(f"at most {MAX_CONFIGURATIONS} configurations (step_lengths × "
                             f"height_changes), got {n}")
        for length, height in self.pairs or ():
            if not (0.0 < length <= 2.0 and -1.0 <= height <= 1.0):
                raise ValueError(f"pairs: each (step_length, height_change) must lie in "
                                 f"(0, 2] × [-1, 1] m, got ({length}, {height})")
        return self

    def build(self) -> LibrarySpec:
        d = self.model_dump()
        d["shapes"] = tuple(map(tuple, d["shapes"]))
        d["pairs"] = None if d["pairs"] is None else tuple(map(tuple, d["pairs"]))
        return LibrarySpec(**d)


class GaitLimitsBody(Request):
    """What each configuration's optimal flat gait must respect (gaitcore.GaitLimits)."""

    mu: float = Field(GaitLimits.mu, ge=0.0, le=10.0, description="friction coefficient")
    min_clearance: float | None = Field(GaitLimits.min_clearance, ge=0.0, le=1.0,
                                        description="swing-foot height at mid-step [m]; "
                                                    "null: straight legs")
    torque_limit: float | None = Field(None, gt=0.0, le=1e4,
                                       description="|u| of every motor [N·m]; null: the "
                                                   "walker's own limits")
    margin: float = Field(GaitLimits.margin, ge=0.0, lt=0.5,
                          description="relative margin of Z* inside its interval")
    max_multiplier: float = Field(GaitLimits.max_multiplier, gt=0.0, lt=1.0,
                                  description="δ²Γ at most (stable with a margin)")

    def build(self) -> GaitLimits:
        return GaitLimits(mu=self.mu, min_clearance=self.min_clearance,
                          torque_limits=self.torque_limit, margin=self.margin,
                          max_multiplier=self.max_multiplier)


def _default_shapes() -> list[float | list[float]]:
    """gaitcore's default shapes (bend scalings), as a request body holds them."""
    return [float(v) for v in GaitLibrarySpec.shapes]


class GaitLibrarySpecBody(Request):
    """How to build a general walker's library (gaitcore.GaitLibrarySpec): a grid of foot
    configurations ``step_lengths × height_changes``, one optimal flat gait per step
    length, and the shapes (scalings of the optimal gaits' inner bend)."""

    step_lengths: list[StepLength] = Field(
        default_factory=lambda: list(GaitLibrarySpec.step_lengths), min_length=1,
        max_length=MAX_STEP_LENGTHS, description="strictly increasing [m]")
    height_changes: list[HeightChange] = Field(
        default_factory=lambda: list(GaitLibrarySpec.height_changes), min_length=1,
        max_length=MAX_CONFIGURATIONS, description="strictly increasing [m]")
    shapes: list[Bend | Two[Bend]] = Field(
        default_factory=_default_shapes, min_length=1,
        max_length=MAX_SHAPES, description="scalings of the optimal gaits' inner bend [–], "
                                           "or (bend, lean [rad]) pairs: a lean tilts the "
                                           "torso forward (> 0) or back through the hips' "
                                           "inner columns")
    speed: float | None = Field(GaitLibrarySpec.speed, gt=0.0, le=5.0,
                                description="the optimal gaits' speed [m/s]; null: free")
    limits: GaitLimitsBody = Field(default_factory=GaitLimitsBody)
    mu: float | None = Field(GaitLibrarySpec.mu, gt=0.0, le=10.0,
                             description="friction coefficient of the primitives' "
                                         "intervals; null: not checked")
    min_normal_force: float | None = Field(GaitLibrarySpec.min_normal_force, ge=0.0,
                                           le=1e5, description="least stance normal force "
                                                               "[N]; null: not checked")
    torque_limit: float | None = Field(GaitLibrarySpec.torque_limit, gt=0.0, le=1e4,
                                       description="|u| of every motor in the intervals "
                                                   "[N·m]; null: the walker's own")
    grid: int = Field(GaitLibrarySpec.grid, ge=GRID[0], le=GRID[1],
                      description="zero-dynamics grid points per primitive")
    min_step_length: float = Field(GaitLibrarySpec.min_step_length, ge=0.0, le=1.0,
                                   description="the guard's minimum step length [m]")
    degree: int = Field(GaitLibrarySpec.degree, ge=4, le=MAX_DEGREE,
                        description="Bézier degree of every output of the optimal gaits")
    hip_drop: float = Field(GaitLibrarySpec.hip_drop, ge=0.0, le=1.0,
                            description="how much of a lower foothold's drop the landing "
                                        "posture's hip takes [–]")
    stance_rate: float | None = Field(GaitLibrarySpec.stance_rate, gt=0.0, lt=1.0,
                                      description="keep the stance link turning forward "
                                                  "(the least change of each primitive's "
                                                  "inner columns); null: as designed")
    elevation: int = Field(GaitLibrarySpec.elevation, ge=0, le=MAX_DEGREE - 4,
                           description="raise every primitive exactly by this many Bézier "
                                       "degrees (degree + elevation ≤ 9)")
    smooth_ends: list[Literal["start", "end"]] = Field(
        default_factory=list, max_length=2,
        description="no output curvature next to the impacts ('start', 'end')")

    @model_validator(mode="after")
    def _bounded(self) -> GaitLibrarySpecBody:
        n = len(self.step_lengths) * len(self.height_changes)
        if n > MAX_CONFIGURATIONS:
            raise ValueError(f"at most {MAX_CONFIGURATIONS} configurations (step_lengths × "
                             f"height_changes), got {n}")
        for i, v in enumerate(self.shapes):
            if isinstance(v, list) and not abs(v[1]) <= MAX_LEAN:
                raise ValueError(f"shapes[{i}]: a torso lean lies in [-{MAX_LEAN}, "
                                 f"{MAX_LEAN}] rad, got {v[1]}")
        if self.degree + self.elevation > MAX_DEGREE:
            raise ValueError(f"degree + elevation is the primitives' Bézier degree: at most "
                             f"{MAX_DEGREE}, got {self.degree + self.elevation}")
        if len(set(self.smooth_ends)) != len(self.smooth_ends):
            raise ValueError("smooth_ends names 'start' and 'end' once each")
        if self.degree + self.elevation - 3 <= len(self.smooth_ends):
            raise ValueError(f"smooth_ends {self.smooth_ends} leaves no inner column free at "
                             f"degree {self.degree + self.elevation}: raise elevation")
        return self

    def build(self) -> GaitLibrarySpec:
        d = self.model_dump(exclude={"limits"})
        for name in ("step_lengths", "height_changes", "smooth_ends"):
            d[name] = tuple(d[name])
        d["shapes"] = tuple(v if isinstance(v, float) else tuple(v) for v in d["shapes"])
        return GaitLibrarySpec(limits=self.limits.build(), **d)


class LibraryRequest(Request):
    """POST /api/libraries: build a library for a walker (a job): ``spec`` for a compass
    gait, ``walker_spec`` for any other walker (each defaulting to gaitcore's)."""

    model: WalkerSpec = "heavy_hip"
    spec: LibrarySpecBody | None = Field(None, description="a compass gait's library "
                                                           "(gaitcore.LibrarySpec); null: "
                                                           "the default")
    walker_spec: GaitLibrarySpecBody | None = Field(
        None, description="any other walker's library (gaitcore.GaitLibrarySpec); null: "
                          "the default")
    name: str | None = Field(None, min_length=1, max_length=80,
                             description="a label for lists; default: from model and size")
    time_limit: float | None = Field(None, gt=0.0, le=86_400.0,
                                     description="wall-clock limit [s]; default and maximum: "
                                                 "the server's job time limit")

    @model_validator(mode="after")
    def _one_kind_of_spec(self) -> LibraryRequest:
        compass = compass_of(self.model) is not None
        if compass and self.walker_spec is not None:
            raise ValueError("walker_spec is for a general walker's library; a compass "
                             "gait's takes spec (gaitcore.LibrarySpec)")
        if not compass and self.spec is not None:
            raise ValueError("spec is the compass gait's library spec; this walker's "
                             "library takes walker_spec (gaitcore.GaitLibrarySpec)")
        return self

    def compass_spec(self) -> LibrarySpec:
        return (self.spec or LibrarySpecBody()).build()

    def general_spec(self) -> GaitLibrarySpec:
        return (self.walker_spec or GaitLibrarySpecBody()).build()


class LibrarySpecOut(BaseModel):
    step_lengths: list[float]
    height_changes: list[float]
    slope_end: float
    touchdown_descent: float | None
    shapes: list[Pair]
    u_max: float | None
    mu: float | None
    min_normal_force: float | None
    grid: int
    min_step_length: float
    pairs: list[Pair] | None


class GaitLimitsOut(BaseModel):
    mu: float
    min_clearance: float | None
    torque_limits: float | list[float] | None
    margin: float
    max_multiplier: float
    swing_path: bool


class GaitLibrarySpecOut(BaseModel):
    """A general walker's library spec (gaitcore.GaitLibrarySpec)."""

    kind: Literal["walker"] = "walker"
    step_lengths: list[float]
    height_changes: list[float]
    shapes: list[float | Pair]
    speed: float | None
    limits: GaitLimitsOut
    mu: float | None
    min_normal_force: float | None
    torque_limit: float | None
    grid: int
    min_step_length: float
    degree: int
    hip_drop: float = 0.0
    stance_rate: float | None = None
    elevation: int = 0
    smooth_ends: list[str] = Field(default_factory=list)


class LibraryWalker(BaseModel):
    """The walker a library was made for: its primitives are valid for it alone."""

    name: str = Field(description="the walker's own name")
    preset: str | None = Field(description="the preset it equals (GET /api/walkers), if any")
    key: str = Field(description="a hash of the walker's full description: equal keys, "
                                 "equal walkers")
    links: int = Field(description="links (= coordinates)")
    total_mass: float = Field(description="[kg]")
    form: dict[str, Any] = Field(description="the walker as a 'links' spec (as in "
                                             "POST /api/walkers/describe's form)")


class LibraryInfo(BaseModel):
    """One library: what it was built from and how many of its primitives are feasible."""

    id: LibraryId
    name: str
    origin: Literal["default", "cache", "job"] = Field(
        description="the server's default library, built at start-up ('default') or read "
                    "from the data directory ('cache'); or built by POST /api/libraries")
    created_at: float = Field(description="Unix time [s]")
    size: int = Field(description="primitives (configurations² × shapes)")
    feasible: int = Field(description="primitives with a non-empty admissible interval")
    walker: LibraryWalker
    model: ModelParameters | None = Field(description="a compass gait's parameters; null "
                                                      "for another walker (see walker)")
    spec: LibrarySpecOut | GaitLibrarySpecOut
    configurations: list[Pair] = Field(description="(step_length, height_change) [m] by index")
    delta: list[float] = Field(description="impact factor δ into each configuration")

    @classmethod
    def from_core(cls, lib: PrimitiveLibrary, header: dict[str, Any]) -> LibraryInfo:
        """A library's entry: ``header`` (id, name, origin, created_at) and its summary."""
        return cls.model_validate({**header, **library_summary(lib)})


class PrimitiveTable(BaseModel):
    """Primitives ``offset … offset + len − 1``, one array entry each (infinite or NaN
    bounds are null)."""

    offset: int
    total: int
    start: list[int] = Field(description="configuration it starts from")
    end: list[int] = Field(description="configuration it lands in")
    shape: list[int] = Field(description="index into spec.shapes")
    feasible: list[bool]
    z_lo: list[float | None] = Field(description="admissible entry θ̇² [rad²/s²]")
    z_hi: list[float | None]
    lower_limit: list[str] = Field(description="which limit binds below")
    upper_limit: list[str]
    gamma_f: list[float | None] = Field(description="Γ at the impact: Z⁻ = Γ Z⁺ + Ψ")
    psi_f: list[float | None]
    theta0: list[float | None] = Field(description="[rad]")
    thetaf: list[float | None] = Field(description="[rad]")


class LibraryDetail(LibraryInfo):
    primitives: PrimitiveTable

    @classmethod
    def from_core(cls, lib: PrimitiveLibrary, header: dict[str, Any], offset: int = 0,
                  limit: int | None = None) -> LibraryDetail:
        """``header`` (a LibraryInfo's fields) and primitives ``offset … offset + limit − 1``
        (``limit`` None: to the last)."""
        end = len(lib) if limit is None else min(len(lib), offset + limit)
        s = slice(offset, end)
        table = {"offset": offset, "total": len(lib), "start": lib.start[s].tolist(),
                 "end": lib.end[s].tolist(), "shape": lib.shape[s].tolist(),
                 "feasible": lib.feasible[s].tolist(),
                 "lower_limit": lib.lower_limit[s].tolist(),
                 "upper_limit": lib.upper_limit[s].tolist(),
                 **{name: finite_list(getattr(lib, name)[s])
                    for name in ("z_lo", "z_hi", "gamma_f", "psi_f", "theta0", "thetaf")}}
        return cls.model_validate({**header, **library_summary(lib), "primitives": table})


def finite_list(a: np.ndarray) -> list[float | None]:
    """Numbers of a response, NaN and infinities as null."""
    return [float(v) if math.isfinite(v) else None for v in np.asarray(a, dtype=float).tolist()]


def walker_key(description: dict[str, Any]) -> str:
    """The key of a walker's description (gaitcore's describe_walker)."""
    text = json.dumps(description, sort_keys=True, allow_nan=False)
    return hashlib.sha256(text.encode()).hexdigest()[:32]


@functools.cache
def _preset_keys() -> dict[str, str]:
    return {walker_key(describe_walker(make())): name for name, make in WALKERS.items()}


def library_walker(model: CompassGait | Any) -> dict[str, Any]:
    """A :class:`LibraryWalker`'s fields for a library's walker."""
    key = walker_key(describe_walker(model))
    preset = _preset_keys().get(key)
    w = as_walker(model)
    return {"name": w.name, "preset": preset, "key": key, "links": w.n,
            "total_mass": w.total_mass, "form": walker_form(w).model_dump(mode="json")}


def library_summary(lib: PrimitiveLibrary) -> dict[str, Any]:
    """What GET /api/libraries says about a library besides its id, name and origin."""
    compass = isinstance(lib.model, CompassGait)
    return {"size": len(lib), "feasible": int(lib.feasible.sum()),
            "walker": library_walker(lib.model),
            "model": lib.model.to_dict() if compass else None,
            "spec": asdict(lib.spec) if compass else {"kind": "walker", **lib.spec.to_dict()},
            "configurations": np.asarray(lib.configurations, dtype=float).reshape(-1, 2).tolist(),
            "delta": lib.delta.tolist()}
