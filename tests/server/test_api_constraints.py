"""POST /api/constraints/evaluate and /api/zero-dynamics against direct gaitcore calls,
and the closed form against the simulator behind POST /api/simulate."""


import numpy as np
import pytest

pytest.importorskip("fastapi")

from gaitcore import (
    BezierConstraint,
    CompassGait,
    Slope,
    admissible_interval,
    fixed_point,
    hzd_gait,
    impact_factor,
    step_constraint,
    zero_dynamics,
)

GOSWAMI = CompassGait.goswami()
FLAT = {"kind": "gait", "name": "flat"}
QUINTIC = {"kind": "bezier", "theta0": 1.34, "thetaf": 1.80,
           "coefficients": [-3.60, -3.45, -3.52, -3.68, -3.67, -3.60]}



def post(client, path, body, status=200):
    r = client.post(path, json=body)
    assert r.status_code == status, r.text
    return r.json()


# -- /api/constraints/evaluate ---------------------------------------------------------------
def test_bezier_evaluation_is_gaitcores(client):
    body = post(client, "/api/constraints/evaluate", {"constraint": QUINTIC, "num": 57})
    c = BezierConstraint(coefficients=QUINTIC["coefficients"], theta0=1.34, thetaf=1.80)
    theta = np.linspace(1.34, 1.80, 57)
    assert body["theta"] == theta.tolist()
    assert body["phi"] == c.phi(theta).tolist()
    assert body["dphi"] == c.dphi(theta).tolist()
    assert body["ddphi"] == c.ddphi(theta).tolist()
    points = GOSWAMI.points(c.configuration(theta), (0.0, 0.0))
    assert body["swing_foot"] == points["swing_foot"].tolist()
    assert body["hip"] == points["hip"].tolist()
    assert body["constraint"] == {**QUINTIC, "slope": None, "offset": None}


def test_a_step_lands_the_swing_foot_where_asked(client):
    # Independent of how step_constraint builds its end configuration: the kinematics of
    # Φ(θf) put the swing foot step_length ahead, height_change up (1e-12 m, round-off).
    spec = {"kind": "step", "step_length": 0.32, "height_change": 0.03,
            "previous_step_length": 0.25, "previous_height_change": -0.01,
            "slope_start": 0.2, "slope_end": 1.1, "shape_points": [-3.5, -3.6, -3.65]}
    body = post(client, "/api/constraints/evaluate", {"constraint": spec, "num": 11})
    c = step_constraint(GOSWAMI, 0.32, 0.03, previous_step_length=0.25,
                        previous_height_change=-0.01, slope_start=0.2, slope_end=1.1,
                        shape_points=[-3.5, -3.6, -3.65])
    assert body["constraint"]["kind"] == "bezier"
    assert body["constraint"]["coefficients"] == c.coefficients.tolist()  # degree 6
    assert body["swing_foot"][-1] == pytest.approx([0.32, 0.03], abs=1e-12)
    # ... and at θ0 the trailing foot is where the previous step left it.
    assert body["swing_foot"][0] == pytest.approx([-0.25, 0.01], abs=1e-12)
    assert body["dphi"][0] == pytest.approx(0.2, rel=1e-12)


def test_the_seed_linear_constraint_keeps_the_swing_foot_level(client):
    # q2 = −2 q1 with equal legs: swing-foot height l sin q1 − l sin q1 = 0 (docs/theory.md §7.1).
    body = post(client, "/api/constraints/evaluate",
                {"constraint": {"kind": "linear"}, "theta_start": 1.2, "theta_end": 1.9})
    assert body["theta"][0] == 1.2 and body["theta"][-1] == 1.9 and len(body["theta"]) == 201
    assert np.max(np.abs(np.array(body["swing_foot"])[:, 1])) < 1e-12
    assert set(body["dphi"]) == {-2.0} and set(body["ddphi"]) == {0.0}


def test_a_named_gait_is_its_curve_and_flat_outside_its_step(client):
    c = hzd_gait("flat").constraint
    body = post(client, "/api/constraints/evaluate",
                {"constraint": FLAT, "theta_start": c.theta0 - 0.1, "theta_end": c.thetaf + 0.1})
    assert body["constraint"]["coefficients"] == c.coefficients.tolist()
    assert body["phi"][0] == c.coefficients[0] and body["phi"][-1] == c.coefficients[-1]
    assert body["dphi"][0] == 0.0 and body["ddphi"][-1] == 0.0


@pytest.mark.parametrize(("body", "text"), [
    ({"constraint": {**QUINTIC, "thetaf": 1.0}}, "thetaf − theta0 must be ≥ 0.001"),
    ({"constraint": {**QUINTIC, "coefficients": [1.0, 2.0]}}, "at least 3 items"),
    ({"constraint": QUINTIC, "num": 10_002}, "less than or equal to 10001"),
    ({"constraint": QUINTIC, "theta_start": 1.5, "theta_end": 1.4},
     "theta_start must be < theta_end"),
    ({"constraint": QUINTIC, "theta_start": 1.9}, "theta_start < theta_end, got [1.9, 1.8]"),
    ({"constraint": {"kind": "step", "step_length": 2.5}}, "beyond the reach of two legs"),
    ({"constraint": {"kind": "gait", "name": "moonwalk"}}, "'flat' or 'slope'"),
    ({"constraint": {"kind": "spline"}}, "'bezier', 'linear', 'step', 'gait'"),
])
def test_bad_constraints_are_422_with_a_sentence(client, body, text):
    message = post(client, "/api/constraints/evaluate", body, 422)["message"]
    assert text in message, message


# -- /api/zero-dynamics ------------------------------------------------------------------------
def test_zero_dynamics_are_gaitcores(client):
    limits = {"u_max": 40.0, "min_normal_force": 0.0, "mu": 0.6}
    body = post(client, "/api/zero-dynamics", {"constraint": FLAT, **limits,
                                                "step_time_z0": [0.5, 0.01]})
    c = hzd_gait("flat").constraint
    zd = zero_dynamics(GOSWAMI, c, num=501)
    assert body["num"] == 501 and body["theta"] == zd.theta.tolist()
    for name in ("alpha", "beta", "gamma", "Gamma", "Psi", "torque_z", "torque_0"):
        assert body[name] == getattr(zd, name).tolist(), name
    fn, ft = zd.reaction(zd.speed_squared(0.7))
    z = zd.speed_squared(0.7)
    np.testing.assert_allclose(np.array(body["normal_force_z"]) * z + body["normal_force_0"],
                               fn, rtol=1e-12)
    np.testing.assert_allclose(np.array(body["tangential_force_z"]) * z
                               + body["tangential_force_0"], ft, rtol=1e-12, atol=1e-12)
    assert body["Gamma_f"] == zd.Gamma_f and body["Psi_f"] == zd.Psi_f
    assert body["min_entry_speed"] == zd.min_entry_speed
    interval = admissible_interval(zd, **limits)
    assert body["admissible"] == {
        "z_lo": interval.z_lo, "z_hi": interval.z_hi, "lower_limit": interval.lower_limit,
        "upper_limit": interval.upper_limit, "theta_lo": interval.theta_lo,
        "theta_hi": interval.theta_hi, "feasible": True, "message": interval.message}
    factor = impact_factor(GOSWAMI, c, c)
    fp = fixed_point(zd, factor)
    assert body["impact"]["delta"] == factor.delta
    assert body["impact"]["invariance_defect"] < 1e-12  # the gait is impact-invariant
    assert body["fixed_point"]["status"] == "stable"
    assert body["fixed_point"]["z_star"] == fp.z_star
    assert body["fixed_point"]["period"] == fp.period
    # T(0.01) stalls (below the minimum entry speed): null, not infinity.
    assert body["step_times"] == [{"z0": 0.5, "T": float(zd.step_time(0.5))},
                                  {"z0": 0.01, "T": None}]


def test_a_torque_limit_binds_at_the_reported_speed_and_phase(client):
    # At Z0 = z_hi the torque reaches u_max exactly at θ_hi, and nowhere exceeds it.
    body = post(client, "/api/zero-dynamics", {"constraint": FLAT, "u_max": 30.0, "num": 301,
                                                "max_points": 301})
    a = body["admissible"]
    assert a["upper_limit"] == "torque" and a["feasible"]
    z = np.array(body["Gamma"]) * a["z_hi"] + np.array(body["Psi"])
    u = np.array(body["torque_z"]) * z + np.array(body["torque_0"])
    assert np.max(np.abs(u)) == pytest.approx(30.0, rel=1e-12)
    assert body["theta"][int(np.argmax(np.abs(u)))] == a["theta_hi"]


def test_the_fixed_point_is_the_simulated_gait(client):
    # Closed form (quadrature, no ODE) against the hybrid simulation started on the
    # constraint at Z*: each step lasts the predicted period and re-enters at θ̇⁺ (1e-6).
    zd = post(client, "/api/zero-dynamics", {"constraint": FLAT, "num": 2001})
    fp = zd["fixed_point"]
    sim = post(client, "/api/simulate", {
        "start": {"on_constraint": True, "z0": fp["z_star"]}, "steps": 3, "sample_dt": None,
        "controller": {"kind": "vhc", "constraint": FLAT, "kp": 2500.0, "kd": 100.0}})
    assert sim["status"] == "steps_done", sim["message"]
    for step in sim["steps"]:
        assert step["duration"] == pytest.approx(fp["period"], rel=1e-6)
        assert step["dq_post"][0] == pytest.approx(fp["theta_dot_plus"], rel=1e-6)
        assert step["dq_pre"][0] == pytest.approx(fp["theta_dot_minus"], rel=1e-6)


def test_a_large_grid_is_computed_in_full_and_sent_downsampled(client):
    body = post(client, "/api/zero-dynamics", {"constraint": FLAT, "num": 4001,
                                                "max_points": 101, "portrait_z0": [0.1, 0.4]})
    zd = zero_dynamics(GOSWAMI, hzd_gait("flat").constraint, num=4001)
    theta = np.array(body["theta"])
    assert 90 <= theta.size <= 101 and theta[0] == zd.theta[0] and theta[-1] == zd.theta[-1]
    idx = np.searchsorted(zd.theta, theta)
    assert np.array_equal(zd.theta[idx], theta)  # points of the full grid
    assert body["Psi"] == zd.Psi[idx].tolist()
    assert body["Psi_f"] == zd.Psi_f and body["min_entry_speed"] == zd.min_entry_speed
    low, high = body["portrait"]
    assert low["z0"] == 0.1 and not low["completes"]  # below the minimum entry speed…
    assert high["completes"] and min(high["Z"]) > 0.0  # …and above it
    assert high["Z"] == pytest.approx((zd.Gamma[idx] * 0.4 + zd.Psi[idx]).tolist(), rel=1e-15)


def test_slope_normal_and_next_constraint(client):
    gait = hzd_gait("slope")
    base = {"constraint": {"kind": "gait", "name": "slope"}, "num": 201, "min_normal_force": 0}
    by_angle = post(client, "/api/zero-dynamics", {**base, "slope": 0.03})
    normal = Slope(0.03).normal(0.0)
    by_vector = post(client, "/api/zero-dynamics", {**base, "normal": (3 * normal).tolist()})
    assert by_angle["normal"] == pytest.approx(normal.tolist(), abs=1e-15)
    assert by_vector["normal_force_0"] == pytest.approx(by_angle["normal_force_0"], rel=1e-13)
    zd = gait.zero_dynamics(201)
    assert by_angle["admissible"]["z_lo"] == admissible_interval(zd, min_normal_force=0).z_lo
    # Into a different next step: δ and the gap are gaitcore's.
    step = {"kind": "step", "step_length": 0.3, "slope_start": 0.0, "slope_end": 1.0}
    body = post(client, "/api/zero-dynamics", {**base, "next_constraint": step})
    factor = impact_factor(gait.model, gait.constraint, step_constraint(
        gait.model, 0.3, slope_start=0.0, slope_end=1.0))
    assert body["impact"]["delta"] == factor.delta
    assert body["impact"]["configuration_gap"] == factor.configuration_gap > 1e-3
    assert body["next_constraint"]["coefficients"][0] != body["constraint"]["coefficients"][0]


def test_a_singular_constraint_is_422_naming_theta(client):
    # α = M11 + M12 φ' vanishes at φ' ≈ 10 for the Goswami walker (test_zero_dynamics).
    c = BezierConstraint.from_configurations((1.3, -3.2), (1.8, -3.5), 25.0, -1.0)
    spec = {"kind": "bezier", "coefficients": c.coefficients.tolist(), "theta0": 1.3,
            "thetaf": 1.8}
    message = post(client, "/api/zero-dynamics", {"constraint": spec}, 422)["message"]
    assert "singular constraint" in message and "θ = 1." in message, message


@pytest.mark.parametrize(("extra", "text"), [
    ({"slope": 0.1, "normal": [0.0, 1.0]}, "slope or as normal, not both"),
    ({"normal": [0.0, -1.0]}, "normal must point up"),
    ({"num": 6}, "greater than or equal to 7"),
    ({"max_points": 5000}, "less than or equal to 2001"),
    ({"portrait_z0": [1.0] * 33}, "at most 32 items"),
    ({"u_max": 0.0}, "greater than 0"),
    ({"mu": -0.1}, "greater than or equal to 0"),
])
def test_bad_zero_dynamics_requests_are_422(client, extra, text):
    message = post(client, "/api/zero-dynamics", {"constraint": FLAT, **extra}, 422)["message"]
    assert text in message, message


# -- what the designer draws, from gaitcore ---------------------------------------------
def test_the_band_return_map_and_iterates_are_gaitcores(client):
    from gaitcore import feasible_band, predict_steps, restricted_map

    limits = {"u_max": 40.0, "min_normal_force": 0.0, "mu": 0.6}
    body = post(client, "/api/zero-dynamics", {"constraint": FLAT, **limits, "num": 401,
                                               "max_points": 401, "portrait_z0": [0.8, 1.5],
                                               "iterate_steps": 12})
    gait = hzd_gait("flat")
    zd = zero_dynamics(GOSWAMI, gait.constraint, num=401)
    delta = impact_factor(GOSWAMI, gait.constraint, gait.constraint).delta
    lo, hi = feasible_band(zd, **limits)
    assert body["feasible_band"]["z_lo"] == lo.tolist()
    assert body["feasible_band"]["z_hi"] == [v if np.isfinite(v) else None for v in hi]
    fn, ft = zd.reaction(1.0)  # the forces the band is cut from: gaitcore's frame
    np.testing.assert_array_equal(np.add(body["normal_force_z"], body["normal_force_0"]), fn)
    np.testing.assert_array_equal(np.add(body["tangential_force_z"],
                                         body["tangential_force_0"]), ft)
    rmap = body["return_map"]
    assert rmap["z_next"] == restricted_map(rmap["z"], delta, zd.Gamma_f, zd.Psi_f).tolist()
    z_star = body["fixed_point"]["z_star"]
    assert z_star in rmap["z"]  # the default graph passes through Z* ...
    i = rmap["z"].index(z_star)
    assert abs(rmap["z_next"][i] - z_star) <= 1e-12 * z_star  # ... a fixed point (rounding)
    for z0, it in zip([0.8, 1.5], body["step_iterates"], strict=True):
        ref = predict_steps([(zd, delta)] * 12, z0)
        assert it["z0"] == z0 and it["z_plus"] == ref.z_plus.tolist()
        assert it["completed"] == 12
        # A stable gait (δ²Γ < 1): the iterates contract towards Z* by the multiplier.
        m = body["fixed_point"]["multiplier"]
        np.testing.assert_allclose(it["z_plus"][-1] - z_star, m**12 * (z0 - z_star),
                                   rtol=1e-9, atol=1e-12)


def test_a_return_map_on_asked_speeds(client):
    body = post(client, "/api/zero-dynamics", {"constraint": FLAT, "return_map_z": [2.0, 0.5],
                                               "iterate_steps": 0, "portrait_z0": [1.0]})
    assert body["return_map"]["z"] == [0.5, 2.0]
    assert body["step_iterates"][0]["z_plus"] == [1.0]
