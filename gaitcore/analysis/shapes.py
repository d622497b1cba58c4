"""Interval widths over Bézier shapes: the admissible entry-speed interval of a primitive
over a grid of its two shape offsets."""

from __future__ import annotations

import concurrent.futures as cf
import functools
import math

import numpy as np

from gaitcore.analysis.sweep import SweepResult, sweep
from gaitcore.model.compass import CompassGait
from gaitcore.planning.library import LibrarySpec, build_library


# -- (d) interval widths over Bézier shapes ----------------------------------------------
def _shape_interval(offset1: float, offset2: float, *, model: CompassGait,
                    spec: LibrarySpec) -> dict[str, float | np.ndarray]:
    spec = LibrarySpec(**{**spec.__dict__, "shapes": ((offset1, offset2),)})
    lib = build_library(model, spec, workers=1)
    k = 0  # one configuration, one shape: the single primitive (a → a)
    feasible = bool(lib.feasible[k])
    lo, hi = (float(lib.z_lo[k]), float(lib.z_hi[k])) if feasible else (math.nan, math.nan)
    # The primitive's curve (NaN where it could not be designed): what the cell analysed.
    return {"feasible": feasible, "z_lo": lo, "z_hi": hi,
            "width": hi - lo if feasible else 0.0, "theta0": float(lib.theta0[k]),
            "thetaf": float(lib.thetaf[k]), "coefficients": np.array(lib.coefficients[k])}


def shape_interval_widths(model: CompassGait, offsets1: np.ndarray, offsets2: np.ndarray, *,
                          step_length: float = 0.3, height_change: float = 0.0,
                          slope_end: float = -1.5, u_max: float | None = None,
                          mu: float | None = None, executor: cf.Executor | None = None,
                          workers: int | None = None) -> SweepResult:
    """Admissible entry-speed interval ``[Z_lo, Z_hi]`` and its width [rad²/s²] of the
    periodic primitive ``(c → c)``, ``c = (step_length, height_change)``, for every pair
    of offsets of the two inner Bézier coefficients [rad] (:class:`LibrarySpec`), and
    the primitive's Bézier curve: ``theta0``, ``thetaf`` [rad] and ``coefficients``
    ``(..., n+1)`` [rad] (NaN where the shape could not be designed)."""
    spec = LibrarySpec(step_lengths=(step_length,), height_changes=(height_change,),
                       slope_end=slope_end, u_max=u_max, mu=mu)
    fn = functools.partial(_shape_interval, model=model, spec=spec)
    return sweep(fn, {"offset1": np.asarray(offsets1, float),
                      "offset2": np.asarray(offsets2, float)},
                 executor=executor, workers=workers)

