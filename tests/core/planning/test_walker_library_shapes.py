"""The general walker's primitive shaping for rough ground: degree elevation, outputs
that leave and reach the impacts without curvature, and the stance link kept turning
forward (the simulator's walked-backwards event), each against an independent
computation; and their specification's validation and round trip.

The constraints are the optimiser's generic starting design for RABBIT (impact-invariant
by construction, no search), so the module is fast.
"""

import numpy as np
import pytest

from gaitcore.model.presets import walker_preset
from gaitcore.planning.walker_library import (
    GaitLibrarySpec,
    _forward_direction,
    _Posture,
    _smooth_ends,
    elevated,
    stance_link_forward,
)
from gaitcore.vhc.gait_design import constraint_from_design, initial_design
from gaitcore.vhc.invariance import strike

WALKER = walker_preset("rabbit")


@pytest.fixture(scope="module")
def gait():
    x, c = initial_design(WALKER, 0.3, 5)
    return constraint_from_design(WALKER, x, c, 5)


def _grid(vc, n=2001):
    return np.linspace(vc.theta_plus, vc.theta_minus, n)


def test_elevation_keeps_the_curve_and_its_derivatives(gait):
    """A Bézier curve raised from degree 5 to 9 is the same curve: ``Φ, Φ', Φ''`` agree
    to rounding (1e-12 on angles of order 1)."""
    up = elevated(gait, 9)
    assert up.degree == 9 and elevated(gait, 5) is gait
    th = _grid(gait)
    for a, b in zip(up.curve(th), gait.curve(th), strict=True):
        np.testing.assert_allclose(a, b, atol=1e-12)
    with pytest.raises(ValueError, match="cannot lower"):
        elevated(up, 5)


def test_smooth_ends_leave_and_reach_the_impacts_without_curvature(gait):
    """``d²h_d/dθ² = 0`` at both ends (the closed form of the Bézier second derivative,
    evaluated by the constraint itself), with the end values and slopes unchanged: the
    impact into and out of the step is the same, so impact invariance is kept."""
    up = elevated(gait, 9)
    smooth = _smooth_ends(up, ("start", "end"))
    ends = np.array([up.theta_plus, up.theta_minus])
    h0, dh0, ddh0 = up.desired(ends)
    h1, dh1, ddh1 = smooth.desired(ends)
    np.testing.assert_allclose(ddh1, 0.0, atol=1e-9)
    assert np.abs(ddh0).max() > 1e-3  # the raw design does bend there
    np.testing.assert_allclose(h1, h0, atol=1e-14)
    np.testing.assert_allclose(dh1, dh0, atol=1e-12)


def test_stance_link_forward_reshapes_a_path_that_turns_back(gait):
    """A knee bump that makes the stance link turn back mid-step is undone by the least
    change of the inner columns: afterwards ``dq₀/dθ ≥ rate`` where the programme
    samples it (and within 10 % between), the impact's two columns and the end's two
    are untouched (the same ``q⁺, q̇⁺`` and ``q⁻, q̇⁻``), and only the stance link's
    share moves."""
    up = elevated(gait, 9)
    a = np.array(up.coefficients)
    a[0, 4:6] += 1.5  # the stance knee bends and straightens fast in mid-step
    bent = up.with_coefficients(a)
    assert bent.tangent(_grid(bent))[:, 0].min() < 0.0
    fixed = stance_link_forward(bent, 0.05)
    assert fixed is not None
    # At the programme's 201 samples the bound holds to rounding; between them the
    # slope may dip by O(h²) of its curvature: 10 % of the rate on a ten times finer grid.
    assert fixed.tangent(_grid(fixed, 201))[:, 0].min() >= 0.05 - 1e-9
    assert fixed.tangent(_grid(fixed))[:, 0].min() >= 0.9 * 0.05
    b = np.asarray(fixed.coefficients)
    np.testing.assert_array_equal(b[:, [0, 1, -2, -1]], a[:, [0, 1, -2, -1]])
    np.testing.assert_array_equal(b[1:], a[1:])  # RABBIT: q₀ = θ − q_knee / 2
    # Nothing to do for a path that already turns forward at the rate: unchanged.
    least = up.tangent(_grid(up))[:, 0].min()
    assert least > 0.0
    np.testing.assert_allclose(stance_link_forward(up, 0.5 * least).coefficients,
                               up.coefficients, atol=1e-9)


def test_stance_link_forward_says_none_when_no_inner_columns_can(gait):
    """The stance link's travel ``q₀⁻ − q₀⁺`` is fixed by the ends; asking for a rate
    above its mean over the step is impossible for any path: None, not a wrong curve."""
    up = elevated(gait, 9)
    q = up.curve(np.array([up.theta_plus, up.theta_minus]))[0]
    mean_rate = (q[1, 0] - q[0, 0]) / up.span
    assert mean_rate > 0.0
    assert stance_link_forward(up, 1.1 * mean_rate) is None
    assert stance_link_forward(up, 0.9 * mean_rate) is not None


def test_the_landing_direction_turns_the_stance_link_forward_and_keeps_c_v(gait):
    """``v₀ ≥ rate`` and ``c v = 1`` after the least change, and the impact of the new
    direction is still a valid one (the phase advances after it)."""
    v = gait.tangent(np.asarray(gait.theta_minus))
    v = v / float(gait.c @ v)
    back = v.copy()
    back[0] = -0.2
    back[1] += 2.0 * (v[0] + 0.2)  # c = [1, ½, 0, 0, 0]: the same c v
    assert float(gait.c @ back) == pytest.approx(1.0, abs=1e-12)
    p = _forward_direction(_Posture(q=np.asarray(gait.end), v=back, bend=np.zeros(1)),
                           np.asarray(gait.c), 0.05)
    assert p.v[0] == pytest.approx(0.05, abs=1e-12)
    assert float(gait.c @ p.v) == pytest.approx(1.0, abs=1e-12)
    assert float(gait.c @ strike(WALKER, p.q, p.v)[1]) > 0.0
    same = _forward_direction(_Posture(q=np.asarray(gait.end), v=v, bend=np.zeros(1)),
                              np.asarray(gait.c), min(0.05, 0.5 * v[0]))
    np.testing.assert_array_equal(same.v, v)


def test_the_rough_ground_choices_survive_the_round_trip_and_older_specs_read_the_same():
    spec = GaitLibrarySpec(stance_rate=0.05, elevation=4, smooth_ends=["start", "end"])
    assert spec.smooth_ends == ("start", "end") and spec.primitive_degree == 9
    assert GaitLibrarySpec.from_dict(spec.to_dict()) == spec
    # A default spec's plain data has none of the new keys: saved libraries and their
    # content hashes stay as they were.
    d = GaitLibrarySpec().to_dict()
    assert not {"stance_rate", "elevation", "smooth_ends"} & set(d)
    assert GaitLibrarySpec.from_dict(d) == GaitLibrarySpec()


@pytest.mark.parametrize(("kwargs", "words"), [
    ({"stance_rate": 0.0}, "stance_rate"),
    ({"stance_rate": 1.0}, "stance_rate"),
    ({"stance_rate": float("nan")}, "stance_rate"),
    ({"elevation": -1}, "elevation"),
    ({"elevation": 9}, "elevation"),
    ({"elevation": 1.5}, "elevation"),
    ({"smooth_ends": ("middle",)}, "smooth_ends"),
    ({"smooth_ends": ("start", "start")}, "smooth_ends"),
    ({"smooth_ends": "start"}, "smooth_ends"),
    ({"smooth_ends": ("start", "end")}, "elevation"),  # degree 5: no inner column left
])
def test_bad_rough_ground_choices_raise(kwargs, words):
    with pytest.raises(ValueError, match=words):
        GaitLibrarySpec(**kwargs)
