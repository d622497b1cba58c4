"""POST /api/terrain/generate: a terrain and its profile for drawing."""

from __future__ import annotations

from typing import Any

import numpy as np
from pydantic import BaseModel, Field, model_validator

from gaitcore import Terrain
from server.api.schemas.common import Coordinate, Pair, Request
from server.api.schemas.terrain import TerrainSpec


class TerrainRequest(Request):
    """A generator spec (or a terrain dict) and where to sample its profile."""

    terrain: TerrainSpec
    x_min: Coordinate | None = Field(None, description="default: the start of the course")
    x_max: Coordinate | None = Field(None, description="default: the end of the course")
    samples: int = Field(400, ge=2, le=20_000, description="evenly spaced profile points "
                                                         "(riser ends are added)")

    @model_validator(mode="after")
    def _ordered(self) -> TerrainRequest:
        if self.x_min is not None and self.x_max is not None and not self.x_min < self.x_max:
            raise ValueError(f"x_min must be < x_max, got {self.x_min} and {self.x_max}")
        return self


class Profile(BaseModel):
    x: list[float] = Field(description="[m]")
    y: list[float] = Field(description="[m]")
    landable: list[bool] = Field(description="may a foot land at x")


class TerrainResult(BaseModel):
    result_id: str = Field(description="GET /api/results/{result_id}.json or .csv")
    terrain: dict[str, Any] = Field(description="gaitcore's Terrain.to_dict; send it back "
                                                "as a request's terrain")
    x_range: Pair
    risers: list[float] = Field(description="x of the vertical risers [m]")
    profile: Profile

    @classmethod
    def from_core(cls, terrain: Terrain, x_range: tuple[float, float], xs: np.ndarray,
                  ys: np.ndarray, landable: np.ndarray, result_id: str) -> TerrainResult:
        """A terrain's profile response, built without validating it again."""
        lo, hi = x_range
        return cls.model_construct(
            result_id=result_id, terrain=terrain.to_dict(), x_range=(float(lo), float(hi)),
            risers=terrain.risers().tolist(),
            profile=Profile.model_construct(x=xs.tolist(), y=ys.tolist(),
                                            landable=landable.astype(bool).tolist()))
