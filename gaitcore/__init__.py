"""gaitcore: the compute core of the gait explorer (numpy, scipy and numba).

The public API is what this module re-exports; see the README for a tour.
"""

from gaitcore.analysis.basin import Basin, basin_of_attraction
from gaitcore.analysis.bifurcation import (
    BifurcationDiagram,
    PeriodDoubling,
    PeriodOneBranch,
    bifurcation_diagram,
    doubling_from_diagram,
    doubling_from_eigenvalues,
    period_one_branch,
)
from gaitcore.analysis.shapes import shape_interval_widths
from gaitcore.analysis.sweep import SweepResult, SweepStatus, expand_grid, sweep
from gaitcore.hybrid.batch import BatchSimulation, simulate_batch
from gaitcore.hybrid.contact import ResolvedReaction, resolved_ground_reaction
from gaitcore.hybrid.controllers import JointPD
from gaitcore.hybrid.impact import Impact, impact_map, impact_matrix, relabel
from gaitcore.hybrid.limit_cycle import CycleStatus, LimitCycle, find_limit_cycle
from gaitcore.hybrid.simulate import GuardRule, Simulation, StepRecord, WalkStatus, simulate
from gaitcore.hybrid.warmup import warm_up
from gaitcore.model.compass import B, CompassGait, from_drake, seed_to_world, to_drake
from gaitcore.model.drawing import WalkerDrawing, walker_drawing
from gaitcore.model.presets import WALKERS, walker_preset
from gaitcore.model.urdf import load_urdf
from gaitcore.model.urdf_export import to_urdf
from gaitcore.model.walker import KernelData, Link, Walker, as_walker
from gaitcore.planning.execute import ExecutedStep, Execution, ExecutionStatus, execute
from gaitcore.planning.intervals import IntervalIndex, StepMap, sequence_interval
from gaitcore.planning.library import LibrarySpec, PrimitiveLibrary, build_library
from gaitcore.planning.search import (
    COSTS,
    PLANNERS,
    FootholdRules,
    Goal,
    Plan,
    PlanStart,
    PlanStatus,
    plan,
    viable_speeds,
)
from gaitcore.planning.viability import ViabilityMap, viability_map
from gaitcore.planning.walker_library import GaitLibrarySpec, build_walker_library
from gaitcore.terrain.generators import generate_terrain, random_blocks, random_stones, stairs
from gaitcore.terrain.profiles import (
    Blocks,
    Flat,
    Polyline,
    Slope,
    SteppingStones,
    Terrain,
    terrain_from_dict,
)
from gaitcore.vhc.constraints import (
    BezierConstraint,
    Constraint,
    LinearConstraint,
    feet_configuration,
    step_constraint,
    step_on_terrain,
)
from gaitcore.vhc.controller import ConstraintController
from gaitcore.vhc.gaits import GAIT_NAMES, HZDGait, hzd_gait, on_constraint_state
from gaitcore.vhc.impact_factor import (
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
from gaitcore.vhc.zero_dynamics import (
    AdmissibleInterval,
    Limit,
    SingularConstraintError,
    ZeroDynamics,
    admissible_interval,
    feasible_band,
    zero_dynamics,
)

__version__ = "0.1.0"

from gaitcore.vhc.hzd import HybridZeroDynamics, hybrid_zero_dynamics
from gaitcore.vhc.hzd_controller import HZDController
from gaitcore.vhc.hzd_interval import HZDInterval, hzd_admissible_interval, hzd_feasible_band
from gaitcore.vhc.invariance import (
    hzd_fixed_point,
    hzd_impact_factor,
    invariance_defect,
    make_invariant,
)
from gaitcore.vhc.optimize import (
    GaitLimits,
    OptimalGait,
    OptimizeStatus,
    optimize_gait,
)
from gaitcore.vhc.outputs import VirtualConstraint, from_compass_constraint

__all__ = [
    "COSTS",
    "GAIT_NAMES",
    "PLANNERS",
    "WALKERS",
    "AdmissibleInterval",
    "B",
    "Basin",
    "BatchSimulation",
    "BezierConstraint",
    "BifurcationDiagram",
    "Blocks",
    "CompassGait",
    "Constraint",
    "ConstraintController",
    "CycleStatus",
    "ExecutedStep",
    "Execution",
    "ExecutionStatus",
    "Flat",
    "FootholdRules",
    "GaitLibrarySpec",
    "GaitLimits",
    "GaitStatus",
    "Goal",
    "GuardRule",
    "HZDController",
    "HZDGait",
    "HZDInterval",
    "HybridZeroDynamics",
    "Impact",
    "ImpactFactor",
    "IntervalIndex",
    "JointPD",
    "KernelData",
    "LibrarySpec",
    "Limit",
    "LimitCycle",
    "LinearConstraint",
    "Link",
    "OptimalGait",
    "OptimizeStatus",
    "PeriodDoubling",
    "PeriodOneBranch",
    "Plan",
    "PlanStart",
    "PlanStatus",
    "Polyline",
    "PrimitiveLibrary",
    "ResolvedReaction",
    "RestrictedFixedPoint",
    "Simulation",
    "SingularConstraintError",
    "Slope",
    "StepMap",
    "StepPrediction",
    "StepRecord",
    "SteppingStones",
    "SweepResult",
    "SweepStatus",
    "Terrain",
    "ViabilityMap",
    "VirtualConstraint",
    "WalkStatus",
    "Walker",
    "WalkerDrawing",
    "ZeroDynamics",
    "admissible_interval",
    "as_walker",
    "basin_of_attraction",
    "bifurcation_diagram",
    "build_library",
    "build_walker_library",
    "doubling_from_diagram",
    "doubling_from_eigenvalues",
    "execute",
    "expand_grid",
    "feasible_band",
    "feet_configuration",
    "find_limit_cycle",
    "fixed_point",
    "from_compass_constraint",
    "from_drake",
    "generate_terrain",
    "hybrid_zero_dynamics",
    "hzd_admissible_interval",
    "hzd_feasible_band",
    "hzd_fixed_point",
    "hzd_gait",
    "hzd_impact_factor",
    "impact_factor",
    "impact_map",
    "impact_matrix",
    "invariance_defect",
    "load_urdf",
    "make_impact_invariant",
    "make_invariant",
    "on_constraint_state",
    "optimize_gait",
    "period_one_branch",
    "plan",
    "predict_steps",
    "random_blocks",
    "random_stones",
    "relabel",
    "resolved_ground_reaction",
    "restricted_map",
    "seed_to_world",
    "sequence_interval",
    "shape_interval_widths",
    "simulate",
    "simulate_batch",
    "stairs",
    "step_constraint",
    "step_on_terrain",
    "sweep",
    "terrain_from_dict",
    "to_drake",
    "to_urdf",
    "viability_map",
    "viable_speeds",
    "walker_drawing",
    "walker_preset",
    "warm_up",
    "zero_dynamics",
]
