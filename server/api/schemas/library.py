"""Primitive libraries: building one (a job), listing them, one library's primitives."""

from __future__ import annotations

import math
from dataclasses import asdict
from typing import Annotated, Any, Literal

import numpy as np
from pydantic import BaseModel, Field, model_validator

from gaitcore import LibrarySpec, PrimitiveLibrary
from server.api.schemas.common import ModelParameters, ModelSpec, Pair, Request, fixed

#: Bounds of a library built on request: its size is configurations² × shapes primitives.
MAX_CONFIGURATIONS = 64
MAX_SHAPES = 8
GRID = (51, 2001)
#: Primitives one GET /api/libraries/{id} returns at most (page with offset).
MAX_DETAIL = 5000

#: A library's id: "default", or the hex id of a built one.
LibraryId = Annotated[str, Field(min_length=1, max_length=64, pattern=r"^[A-Za-z0-9_-]+$",
                                 description="a library id from GET /api/libraries")]

StepLength = Annotated[float, Field(gt=0.0, le=2.0, description="[m]")]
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
    shapes: list[fixed(Offset, 2)] = Field(  # type: ignore[valid-type]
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
    pairs: Annotated[list[fixed(float, 2)] | None,  # type: ignore[valid-type]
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


class LibraryRequest(Request):
    """POST /api/libraries: build a library for a walker (a job)."""

    model: ModelSpec = "heavy_hip"
    spec: LibrarySpecBody = Field(default_factory=LibrarySpecBody)
    name: str | None = Field(None, min_length=1, max_length=80,
                             description="a label for lists; default: from model and size")
    time_limit: float | None = Field(None, gt=0.0, le=86_400.0,
                                     description="wall-clock limit [s]; default and maximum: "
                                                 "the server's job time limit")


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
    model: ModelParameters
    spec: LibrarySpecOut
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


def library_summary(lib: PrimitiveLibrary) -> dict[str, Any]:
    """What GET /api/libraries says about a library besides its id, name and origin."""
    return {"size": len(lib), "feasible": int(lib.feasible.sum()), "model": lib.model.to_dict(),
            "spec": asdict(lib.spec),
            "configurations": np.asarray(lib.configurations, dtype=float).reshape(-1, 2).tolist(),
            "delta": lib.delta.tolist()}
