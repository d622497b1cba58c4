"""gaitcore: the compute core of the gait explorer (numpy and scipy only).

The public API is what this module re-exports; see the README for a tour.
"""

from gaitcore.bezier import (
    BezierConstraint,
    Constraint,
    LinearConstraint,
    feet_configuration,
    step_constraint,
    step_on_terrain,
)
from gaitcore.controller import ConstraintController
from gaitcore.gaits import GAIT_NAMES, HZDGait, hzd_gait
from gaitcore.impact import Impact, impact_map, impact_matrix, relabel
from gaitcore.impact_factor import (
    GaitStatus,
    ImpactFactor,
    RestrictedFixedPoint,
    StepPrediction,
    fixed_point,
    impact_factor,
    make_impact_invariant,
    predict_steps,
    restricted_map,
)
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
from gaitcore.zero_dynamics import (
    AdmissibleInterval,
    Limit,
    SingularConstraintError,
    ZeroDynamics,
    admissible_interval,
    zero_dynamics,
)

__version__ = "0.1.0"

__all__ = [
    "GAIT_NAMES",
    "AdmissibleInterval",
    "B",
    "BezierConstraint",
    "Blocks",
    "CompassGait",
    "Constraint",
    "ConstraintController",
    "CycleStatus",
    "Flat",
    "GaitStatus",
    "GuardRule",
    "HZDGait",
    "Impact",
    "ImpactFactor",
    "Limit",
    "LimitCycle",
    "LinearConstraint",
    "Polyline",
    "RestrictedFixedPoint",
    "Simulation",
    "SingularConstraintError",
    "Slope",
    "Status",
    "StepPrediction",
    "StepRecord",
    "SteppingStones",
    "Terrain",
    "ZeroDynamics",
    "admissible_interval",
    "feet_configuration",
    "find_limit_cycle",
    "fixed_point",
    "from_drake",
    "generate_terrain",
    "hzd_gait",
    "impact_factor",
    "impact_map",
    "impact_matrix",
    "make_impact_invariant",
    "predict_steps",
    "random_blocks",
    "random_stones",
    "relabel",
    "restricted_map",
    "seed_to_world",
    "simulate",
    "stairs",
    "step_constraint",
    "step_on_terrain",
    "terrain_from_dict",
    "to_drake",
    "zero_dynamics",
]
