"""Terrain in requests: the dictionaries ``gaitcore.terrain_from_dict`` reads, or a
seeded generator spec for ``gaitcore.generate_terrain``."""

from __future__ import annotations

import math
from typing import Annotated, Literal

from pydantic import BaseModel, Discriminator, Field, Tag

from gaitcore import Terrain, generate_terrain, terrain_from_dict
from gaitcore.terrain.generators import MAX_PIECES
from server.api.schemas.common import Coordinate, Request, Two

#: Longest array in a terrain description (gaitcore's generators make at most this many).
MAX_POINTS = MAX_PIECES + 1
Coordinates = Annotated[list[Coordinate], Field(max_length=MAX_POINTS)]
Height = Annotated[float, Field(ge=-1e4, le=1e4, description="[m]")]


class _TerrainSpec(Request):
    def build(self) -> Terrain:
        return terrain_from_dict(self.model_dump())


class FlatTerrain(_TerrainSpec):
    """Level ground."""

    kind: Literal["flat"]
    ground_height: Height = 0.0


class SlopeTerrain(_TerrainSpec):
    """A constant slope; a positive angle descends in the walking direction (Drake)."""

    kind: Literal["slope"]
    angle: float = Field(0.0525, gt=-math.pi / 4, lt=math.pi / 4, description="[rad]")
    ground_height: Height = 0.0


class BlocksTerrain(_TerrainSpec):
    """Block ``i`` spans ``[edges[i], edges[i+1])`` at ``heights[i]``; one edge more than
    heights, edges strictly increasing."""

    kind: Literal["blocks"]
    edges: Annotated[list[Coordinate], Field(min_length=2, max_length=MAX_POINTS)]
    heights: Annotated[list[Height], Field(min_length=1, max_length=MAX_PIECES)]


class SteppingStonesTerrain(_TerrainSpec):
    """Stones ``[starts[i], ends[i]]`` at ``heights[i]`` over a pit ``pit_depth`` below the
    lowest stone; a foot may land only on a stone."""

    kind: Literal["stepping_stones"]
    starts: Annotated[list[Coordinate], Field(min_length=1, max_length=MAX_PIECES)]
    ends: Annotated[list[Coordinate], Field(min_length=1, max_length=MAX_PIECES)]
    heights: Annotated[list[Height], Field(min_length=1, max_length=MAX_PIECES)]
    pit_depth: float = Field(1.0, gt=0, le=1e3, description="[m]")


class PolylineTerrain(_TerrainSpec):
    """A continuous profile through ``(x[i], y[i])``, level beyond the ends."""

    kind: Literal["polyline"]
    x: Annotated[list[Coordinate], Field(min_length=2, max_length=MAX_POINTS)]
    y: Annotated[list[Height], Field(min_length=2, max_length=MAX_POINTS)]


TerrainDict = Annotated[
    FlatTerrain | SlopeTerrain | BlocksTerrain | SteppingStonesTerrain | PolylineTerrain,
    Field(discriminator="kind"),
]
PeriodicTerrain = Annotated[FlatTerrain | SlopeTerrain, Field(discriminator="kind")]

Seed = Annotated[int, Field(ge=0, le=2**53, description="random seed; same seed, same course")]
CourseLength = Annotated[float, Field(ge=1e-3, le=1000.0, description="course after x = 0 [m]")]
RunUp = Annotated[float, Field(ge=0.0, le=100.0, description="flat ground before x = 0 [m]")]


class _GeneratorSpec(Request):
    generator: str  # each generator's name, a Literal

    def build(self) -> Terrain:
        params = self.model_dump(exclude={"generator"})
        return generate_terrain(self.generator, **params)


BlockLength = Annotated[float, Field(ge=0.05, le=100.0)]
HeightChange = Annotated[float, Field(ge=-1.0, le=1.0)]
GapLength = Annotated[float, Field(ge=0.01, le=10.0)]


class FlatGenerator(_GeneratorSpec):
    generator: Literal["flat"]
    ground_height: Height = 0.0


class SlopeGenerator(_GeneratorSpec):
    generator: Literal["slope"]
    angle: float = Field(0.0525, gt=-math.pi / 4, lt=math.pi / 4, description="[rad]")
    ground_height: Height = 0.0


class RandomBlocksGenerator(_GeneratorSpec):
    """Blocks of random length, each a random height change from the previous one."""

    generator: Literal["random_blocks"]
    seed: Seed = 0
    length: CourseLength = 10.0
    block_length: Two[BlockLength] = Field(
        [0.4, 1.0], description="(min, max) block length [m]")
    height_change: Two[HeightChange] = Field(
        [-0.05, 0.05], description="(min, max) change from one block to the next [m]")
    run_up: RunUp = 1.0
    height_step: float | None = Field(None, ge=1e-4, le=1.0,
                                      description="every change a whole multiple of this [m]")
    max_height: float | None = Field(None, ge=0.0, le=100.0,
                                     description="heights kept within ± this of the run-up [m]")


class StairsGenerator(_GeneratorSpec):
    """Equal stairs from x = 0, up or down, then level ground."""

    generator: Literal["stairs"]
    step_length: float = Field(0.5, ge=0.05, le=10.0, description="tread [m]")
    step_height: float = Field(0.03, ge=0.0, le=1.0, description="riser [m]")
    steps: int = Field(10, ge=1, le=MAX_PIECES, description="number of risers")
    up: bool = True
    run_up: RunUp = 1.0


class RandomStonesGenerator(_GeneratorSpec):
    """Stepping stones of random length and height with random gaps."""

    generator: Literal["random_stones"]
    seed: Seed = 0
    length: CourseLength = 10.0
    stone_length: Two[BlockLength] = Field(
        [0.2, 0.5], description="(min, max) stone length [m]")
    gap: Two[GapLength] = Field(
        [0.05, 0.25], description="(min, max) gap [m]")
    height_change: Two[HeightChange] = Field(
        [-0.03, 0.03], description="(min, max) change from one stone to the next [m]")
    run_up: RunUp = 1.0
    pit_depth: float = Field(1.0, gt=0.0, le=1e3, description="[m]")


GeneratorSpec = Annotated[
    FlatGenerator | SlopeGenerator | RandomBlocksGenerator | StairsGenerator
    | RandomStonesGenerator,
    Field(discriminator="generator"),
]


def _terrain_tag(value: object) -> str:
    if isinstance(value, dict):
        return "generated" if "generator" in value else "terrain"
    return "generated" if isinstance(value, _GeneratorSpec) else "terrain"


#: Any terrain a request may name: a terrain dict (``kind``) or a generator (``generator``).
TerrainSpec = Annotated[
    Annotated[TerrainDict, Tag("terrain")] | Annotated[GeneratorSpec, Tag("generated")],
    Discriminator(_terrain_tag),
    Field(description="a terrain dict with 'kind' (gaitcore.terrain_from_dict) or a seeded "
                      "generator spec with 'generator' (gaitcore.generate_terrain)"),
]


class TerrainProfile(BaseModel):
    x: list[float] = Field(description="[m]")
    y: list[float] = Field(description="[m]")
