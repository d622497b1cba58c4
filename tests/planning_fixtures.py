"""Shared pieces of the planning tests."""

import numpy as np

from gaitcore import CompassGait

#: The walker the planning tests use (CompassGait.heavy_hip).
PLANNING_MODEL = CompassGait.heavy_hip()


def start_speed(library, step_length: float) -> float:
    """A brisk entry speed: the middle of the intersection of the flat periodic
    primitives' intervals at ``step_length`` (θ̇⁺² [rad²/s²])."""
    c = library.configuration_of(step_length, 0.0)
    k = np.flatnonzero((library.start == c) & (library.end == c) & library.feasible)
    return float(0.5 * (library.z_lo[k].max() + library.z_hi[k].min()))
