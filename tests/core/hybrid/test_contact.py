"""The ground reaction resolved in the terrain's frame (gaitcore.resolved_ground_reaction)
against an independent computation: on level ground the frame is the world's, on a slope
it is the world's turned by the slope angle."""

import dataclasses
import math

import numpy as np
import pytest

from gaitcore import (
    CompassGait,
    Flat,
    Polyline,
    Slope,
    from_drake,
    resolved_ground_reaction,
    simulate,
)

MODEL = CompassGait.goswami()
#: Drake's passive fixed point on the 0.0525 rad slope (docs/theory.md §14).
CYCLE = from_drake([-0.21877462, 0.32377462, 1.09286681, 0.37613459])
ANGLE = 0.0525


@pytest.fixture(scope="module")
def walk():
    return simulate(MODEL, *CYCLE, terrain=Slope(ANGLE), steps=3, sample_dt=0.01)


def test_on_level_ground_the_normal_is_f_y_and_the_tangent_f_x(walk):
    r = resolved_ground_reaction(walk, Flat())
    f = walk.ground_reaction
    # The same numbers, each a dot product with (0, 1) or (1, 0): exact to rounding.
    np.testing.assert_allclose(r.normal, f[:, 1], rtol=0, atol=1e-12)
    np.testing.assert_allclose(r.tangential, f[:, 0], rtol=0, atol=1e-12)


def test_on_a_slope_the_force_is_turned_by_the_slope_angle(walk):
    r = resolved_ground_reaction(walk, Slope(ANGLE))
    fx, fy = walk.ground_reaction.T
    # The ground falls forward by the angle a: n = (sin a, cos a), t = (cos a, −sin a).
    s, c = math.sin(ANGLE), math.cos(ANGLE)
    np.testing.assert_allclose(r.normal, s * fx + c * fy, rtol=0, atol=1e-9)
    np.testing.assert_allclose(r.tangential, c * fx - s * fy, rtol=0, atol=1e-9)
    # A rotation keeps the force's magnitude.
    np.testing.assert_allclose(np.hypot(r.normal, r.tangential), np.hypot(fx, fy),
                               rtol=1e-12, atol=1e-9)


def test_a_walk_presses_on_the_ground_and_its_ratio_is_tangent_over_normal(walk):
    r = resolved_ground_reaction(walk, Slope(ANGLE))
    assert walk.ok and np.all(r.normal > 0.0), r.normal.min()
    np.testing.assert_allclose(r.ratio, np.abs(r.tangential) / r.normal, rtol=1e-14)
    # The passive gait needs friction, less than a rubber sole's on a 3° slope.
    assert 0.0 < np.nanmax(r.ratio) < 1.0


def test_the_frame_follows_each_sample_s_stance_foot(walk):
    # A polyline whose slope changes under the second stance foot.
    x2 = float(walk.steps[0].foothold[0])
    ground = Polyline([-5.0, x2 - 0.01, 5.0], [0.0, 0.0, -0.5])
    r = resolved_ground_reaction(walk, ground)
    first = walk.step == walk.step.min()
    np.testing.assert_allclose(r.normal[first], walk.ground_reaction[first, 1], atol=1e-12)
    later = walk.stance_foot[:, 0] > x2 - 0.005
    a = math.atan(0.5 / (5.0 - x2 + 0.01))
    fx, fy = walk.ground_reaction[later].T
    np.testing.assert_allclose(r.normal[later], math.sin(a) * fx + math.cos(a) * fy,
                               atol=1e-9)


def test_where_the_ground_would_pull_the_ratio_is_nan(walk):
    f = walk.ground_reaction.copy()
    f[::2, 1] = -1.0
    f[::2, 0] = 0.5
    r = resolved_ground_reaction(dataclasses.replace(walk, ground_reaction=f), Flat())
    assert np.all(np.isnan(r.ratio[::2])) and np.all(np.isfinite(r.ratio[1::2]))


def test_bad_input_is_a_value_error_naming_it(walk):
    with pytest.raises(ValueError, match="terrain"):
        resolved_ground_reaction(walk, "flat")
    with pytest.raises(ValueError, match="ground_reaction"):
        resolved_ground_reaction(dataclasses.replace(walk, ground_reaction=None), Flat())
