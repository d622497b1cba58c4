"""RABBIT's optimal gait, optimised once per test session (tests only)."""

from __future__ import annotations

import functools
from typing import Any

from gaitcore import GaitLimits, OptimalGait, optimize_gait, walker_preset
from server.api.schemas.gaits import OptimizeResult

#: RABBIT's gait as tests/core/vhc/test_hzd_walk.py optimises it.
RABBIT_LIMITS = GaitLimits(mu=0.6, min_clearance=0.1, torque_limits=150.0)


@functools.lru_cache(maxsize=1)
def rabbit_gait() -> tuple[OptimalGait, dict[str, Any]]:
    """The core's gait and the ``constraint`` object of its POST /api/gaits/optimize
    result (the JSON a client posts back)."""
    rabbit = walker_preset("rabbit")
    gait = optimize_gait(rabbit, speed=0.75, limits=RABBIT_LIMITS)
    assert gait.ok, gait.reason
    body = OptimizeResult.from_core(gait, rabbit.name, "torque²", "x", None)
    assert body.constraint is not None
    return gait, body.constraint.model_dump(mode="json")
