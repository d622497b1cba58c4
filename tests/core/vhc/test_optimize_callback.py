"""optimize_gait's callback: it sees every SLSQP iteration, changes nothing, and stops."""

from __future__ import annotations

import numpy as np
import pytest

from gaitcore import GaitLimits, OptimizeStatus, optimize_gait, walker_preset

LIMITS = GaitLimits(mu=0.6, min_clearance=None)
CASE = dict(speed=0.3, step_length=0.3, limits=LIMITS)


@pytest.fixture(scope="module")
def plain():
    return optimize_gait(walker_preset("goswami"), **CASE)


def test_the_callback_counts_iterations_and_changes_nothing(plain):
    """With a callback that only listens, the optimum is the same numbers (bitwise: the
    callback takes no part in the search); it was called once per iteration, 1, 2, …"""
    seen: list[int] = []
    gait = optimize_gait(walker_preset("goswami"), callback=seen.append, **CASE)
    assert plain.ok and gait.ok
    assert gait.cost == plain.cost and gait.z_star == plain.z_star
    assert np.array_equal(gait.constraint.coefficients, plain.constraint.coefficients)
    assert seen == list(range(1, len(seen) + 1))
    assert len(seen) >= gait.iterations >= 1


def test_returning_false_stops_with_a_status():
    seen: list[int] = []

    def stop_at_first(k: int) -> bool:
        seen.append(k)
        return False

    gait = optimize_gait(walker_preset("goswami"), callback=stop_at_first, **CASE)
    assert gait.status is OptimizeStatus.STOPPED and seen == [1]
    assert gait.reason.startswith("stopped on request after 1 iterations")
