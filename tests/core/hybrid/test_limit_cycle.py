"""The passive limit cycle of the Goswami/Drake walker against docs/theory.md §14."""

import numpy as np
import pytest

from gaitcore import (
    Blocks,
    CompassGait,
    CycleStatus,
    Flat,
    Slope,
    find_limit_cycle,
    from_drake,
    simulate,
    to_drake,
)
from tests.reference import PASSIVE_FIXED_POINT, PASSIVE_PERIOD

MODEL = CompassGait.goswami()
SLOPE = Slope(0.0525)
FIXED_POINT = np.array(PASSIVE_FIXED_POINT)
EIGENVALUES = np.array([-0.202216 - 0.543415j, -0.202216 + 0.543415j, 0.131387])


@pytest.fixture(scope="module")
def cycle():
    return find_limit_cycle(MODEL, *from_drake([-0.2, 0.3, 1.0, 0.4]), terrain=SLOPE)


def test_passive_fixed_point_period_and_step_length_match_drake(cycle):
    assert cycle.converged and cycle.residual < 1e-10
    # Published to 8 decimals: 1e-6 is the tolerance, we land within ~4e-9.
    np.testing.assert_allclose(cycle.drake_state, FIXED_POINT, atol=1e-6)
    assert abs(cycle.period - PASSIVE_PERIOD) < 1e-6
    assert abs(cycle.step_length - 0.53591932) < 1e-6


def test_passive_return_map_eigenvalues_match_drake(cycle):
    # Published to 6 decimals; central differences at h = 1e-6 are good to ~1e-7.
    np.testing.assert_allclose(np.sort_complex(cycle.eigenvalues), np.sort_complex(EIGENVALUES),
                               atol=1e-4)
    assert cycle.stable


def test_walk_from_drakes_initial_condition_converges_to_the_cycle(cycle):
    sim = simulate(MODEL, *from_drake([0.0, 0.0, 0.4, -2.0]), terrain=SLOPE, steps=60,
                   sample_dt=None)
    assert sim.ok, sim.message
    # Contraction per step ≈ max|λ| = 0.58; after 60 steps the error is far below 1e-8.
    np.testing.assert_allclose(to_drake(sim.q_final, sim.dq_final), cycle.drake_state, atol=1e-8)


def test_fixed_point_is_a_fixed_point_of_the_simulator(cycle):
    sim = simulate(MODEL, cycle.q, cycle.dq, terrain=SLOPE, steps=1, rtol=1e-12, atol=1e-13)
    np.testing.assert_allclose(sim.q_final, cycle.q, atol=1e-9)
    np.testing.assert_allclose(sim.dq_final, cycle.dq, atol=1e-9)


def test_a_guess_that_falls_reports_failure_not_an_exception():
    result = find_limit_cycle(MODEL, *from_drake([-0.2, 0.2, 0.1, 0.0]), terrain=SLOPE)
    assert result.status is CycleStatus.STEP_FAILED and not result.converged
    assert "failed" in result.message and result.period is None


def test_flat_ground_has_no_passive_cycle():
    """On level ground the passive walker loses energy every step: no fixed point."""
    result = find_limit_cycle(MODEL, *from_drake(FIXED_POINT), terrain=Flat(), max_iterations=5)
    assert not result.converged and result.eigenvalues.size == 0


def test_limit_cycle_needs_periodic_terrain_and_sane_options():
    with pytest.raises(ValueError, match="periodic terrain"):
        find_limit_cycle(MODEL, *from_drake(FIXED_POINT), terrain=Blocks([0, 1], [0]))
    with pytest.raises(ValueError, match="max_iterations"):
        find_limit_cycle(MODEL, *from_drake(FIXED_POINT), terrain=SLOPE, max_iterations=0)
    with pytest.raises(ValueError, match="finite"):
        find_limit_cycle(MODEL, [np.nan, 0], [0, 0], terrain=SLOPE)


def test_an_on_step_hook_counts_return_map_evaluations_and_changes_nothing():
    """One call per evaluation of the return map (each a one-step walk), the same cycle."""
    from gaitcore import CompassGait, Slope, find_limit_cycle, from_drake

    model, guess = CompassGait.goswami(), from_drake([-0.2188, 0.3238, 1.0929, 0.3761])
    calls = []
    hooked = find_limit_cycle(model, *guess, terrain=Slope(0.0525),
                              on_step=lambda k, t, q, dq: calls.append(k))
    plain = find_limit_cycle(model, *guess, terrain=Slope(0.0525))
    assert hooked.converged and calls and set(calls) == {0}
    np.testing.assert_array_equal(hooked.dq, plain.dq)
    np.testing.assert_array_equal(hooked.eigenvalues, plain.eigenvalues)
