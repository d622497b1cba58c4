"""The stabbing query and the backward recursion against brute force (issue: planning)."""

import math

import numpy as np
import pytest

from gaitcore.planning.intervals import IntervalIndex, StepMap, forward_speeds, sequence_interval

RNG = np.random.default_rng(1310_7062)


@pytest.mark.parametrize("n", [0, 1, 7, 100, 1000])
def test_stabbing_returns_exactly_the_brute_force_set(n):
    low = RNG.uniform(0.0, 10.0, n)
    high = low + RNG.exponential(1.0, n)
    if n > 5:  # some open-ended, empty and NaN intervals too
        high[:2] = math.inf
        low[2], high[2] = 5.0, 4.0
        low[3] = np.nan
    index = IntervalIndex(low, high)
    queries = np.concatenate([RNG.uniform(-1.0, 12.0, 300), low[:20], high[:20]])
    for z in queries:
        expected = np.flatnonzero((low <= z) & (z <= high))
        np.testing.assert_array_equal(index.stab(z), expected)


def test_index_rejects_mismatched_bounds():
    with pytest.raises(ValueError, match="one length"):
        IntervalIndex(np.zeros(3), np.zeros(4))


def random_sequence(n: int) -> list[StepMap]:
    steps = []
    for _ in range(n):
        lo = RNG.uniform(0.2, 1.0)
        steps.append(StepMap(z_lo=lo, z_hi=lo + RNG.uniform(0.5, 2.0),
                             big_gamma=RNG.uniform(0.7, 1.3), psi=RNG.uniform(-0.3, 0.5),
                             delta=RNG.uniform(0.8, 0.99)))
    return steps


@pytest.mark.parametrize("n", [1, 3, 8])
def test_backward_interval_equals_forward_brute_force(n):
    for _ in range(20):
        steps = random_sequence(n)
        lo, hi = sequence_interval(steps)
        grid = np.linspace(0.0, 4.0, 4001)
        ok = np.ones_like(grid, dtype=bool)
        z = grid.copy()
        for s in steps:
            ok &= (z >= s.z_lo) & (z <= s.z_hi)
            z = s(z)
        ok &= z >= 0.0
        if lo > hi:
            assert not ok.any()
            continue
        inside = (grid >= lo) & (grid <= hi)
        # Grid spacing 1e-3: only points within one spacing of the ends may disagree.
        edge = (np.abs(grid - lo) < 1e-3) | (np.abs(grid - hi) < 1e-3)
        np.testing.assert_array_equal(ok[~edge], inside[~edge])
        speeds = forward_speeds(steps, 0.5 * (lo + hi))
        for s, zk in zip(steps, speeds, strict=False):
            assert s.z_lo - 1e-12 <= zk <= s.z_hi + 1e-12


def test_backward_recursion_rejects_degenerate_steps():
    with pytest.raises(ValueError, match="Γ > 0"):
        sequence_interval([StepMap(0.0, 1.0, 0.0, 0.0, 0.9)])


def test_one_step_map_serves_single_steps_and_arrays_alike():
    """The array form (many primitives at once) equals the scalar form elementwise, its
    preimage inverts it, and its fixed point is one."""
    steps = random_sequence(30)
    fields = ("z_lo", "z_hi", "big_gamma", "psi", "delta")
    arrays = StepMap(*(np.array([getattr(s, f) for s in steps]) for f in fields))
    z = RNG.uniform(0.1, 3.0, 30)
    np.testing.assert_array_equal(arrays(z), [s(zk) for s, zk in zip(steps, z, strict=True)])
    np.testing.assert_allclose(arrays.preimage(arrays(z)), z, rtol=1e-13)
    np.testing.assert_allclose(arrays.pre_impact(z) * arrays.delta**2, arrays(z), rtol=1e-15)
    stable = arrays.multiplier() < 1
    periodic = StepMap(*(np.asarray(getattr(arrays, f))[stable] for f in fields))
    z_star = periodic.fixed_point()
    assert stable.sum() > 10
    np.testing.assert_allclose(periodic(z_star), z_star, rtol=1e-12)
