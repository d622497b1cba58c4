"""gaitcore: the compute core of the gait explorer (numpy and scipy only).

The public API is what this module re-exports; see the README for a tour.
"""

from gaitcore.impact import Impact, impact_map, impact_matrix, relabel
from gaitcore.limit_cycle import CycleStatus, LimitCycle, find_limit_cycle
from gaitcore.model import B, CompassGait, from_drake, seed_to_world, to_drake
from gaitcore.simulate import GuardRule, Simulation, Status, StepRecord, simulate
from gaitcore.terrain import (
    Blocks,
    Flat,
    Polyline,
    Slope,
    SteppingStones,
    Terrain,
    terrain_from_dict,
)
from gaitcore.terrain_generators import generate_terrain, random_blocks, random_stones, stairs

__version__ = "0.1.0"

__all__ = [
    "B",
    "Blocks",
    "CompassGait",
    "CycleStatus",
    "Flat",
    "GuardRule",
    "Impact",
    "LimitCycle",
    "Polyline",
    "Simulation",
    "Slope",
    "Status",
    "StepRecord",
    "SteppingStones",
    "Terrain",
    "find_limit_cycle",
    "from_drake",
    "generate_terrain",
    "impact_map",
    "impact_matrix",
    "random_blocks",
    "random_stones",
    "relabel",
    "seed_to_world",
    "simulate",
    "stairs",
    "terrain_from_dict",
    "to_drake",
]
