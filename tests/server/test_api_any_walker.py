"""Every endpoint that takes a model, for every walker: the general walkers (RABBIT, the
three-link walker, a URDF document) through POST /api/dynamics, /api/constraints/evaluate
and /api/zero-dynamics against direct gaitcore calls; the compass-only searches (limit
cycle, bifurcation, basin, shape sweep) a 422 saying why and what to use instead."""

import math
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("fastapi")

from gaitcore import (
    CompassGait,
    from_compass_constraint,
    hybrid_zero_dynamics,
    hzd_admissible_interval,
    hzd_fixed_point,
    hzd_gait,
    hzd_impact_factor,
    load_urdf,
    walker_preset,
)
from gaitcore.model.presets import rabbit_urdf_path
from gaitcore.vhc.gait_design import constraint_from_design, initial_design
from server.api.schemas.constraint import outputs_dict

URDF = {"kind": "urdf", "urdf": Path(rabbit_urdf_path()).read_text(encoding="utf-8")}
#: The walkers of each test, with their gaitcore instance.
WALKERS = {"rabbit": ("rabbit", lambda: walker_preset("rabbit")),
           "three_link": ("three_link", lambda: walker_preset("three_link")),
           "urdf": (URDF, lambda: load_urdf(URDF["urdf"].encode("utf-8")))}
STEP = 0.3


def post(client, path, body, status=200):
    r = client.post(path, json=body)
    assert r.status_code == status, r.text
    return r.json()


@pytest.fixture(scope="module")
def designs():
    """Each walker's initial design (gaitcore.vhc.gait_design), solved once."""
    out = {}
    for key, (_, make) in WALKERS.items():
        walker = make()
        x, c = initial_design(walker, STEP, 5)
        out[key] = (walker, constraint_from_design(walker, x, c, 5))
    return out


# -- dynamics ---------------------------------------------------------------------------
@pytest.mark.parametrize("key", list(WALKERS))
def test_dynamics_of_a_general_walker_are_gaitcores(client, key):
    spec, make = WALKERS[key]
    walker = make()
    rng = np.random.default_rng(3)
    q = rng.uniform(-1.0, 1.0, walker.n)
    q[0] += math.pi / 2
    dq = rng.uniform(-2.0, 2.0, walker.n)
    u = rng.uniform(-20.0, 20.0, len(walker.actuated))
    body = post(client, "/api/dynamics", {"model": spec, "u": u.tolist(), "stance_foot": [0.5, 0.1],
                                          "state": {"q": q.tolist(), "dq": dq.tolist()}})
    m = np.array(body["mass_matrix"])
    assert m.tolist() == walker.mass_matrix(q).tolist()
    assert body["accelerations"] == walker.accelerations(q, dq, u).tolist()
    assert body["B"] == walker.B.tolist()
    assert body["motors"] == [walker.links[i].joint_name or walker.links[i].name
                              for i in walker.actuated]
    assert body["points"]["hip"] == walker.points_of(q, (0.5, 0.1))["hip"].tolist()
    # The equations hold: M q̈ + h = B u, to round-off of M's solve (relative 1e-9).
    residual = m @ np.array(body["accelerations"]) + np.array(body["bias"]) - walker.B @ u
    assert np.abs(residual).max() <= 1e-9 * max(1.0, np.abs(walker.B @ u).max())
    # h = C q̇ + G: the response's parts add up (Christoffel C, separate kernels).
    h = np.array(body["coriolis"]) @ dq + np.array(body["gravity_vector"])
    assert np.allclose(h, body["bias"], rtol=1e-10, atol=1e-9)
    assert body["energy"] == pytest.approx(body["kinetic_energy"] + body["potential_energy"],
                                           rel=1e-14, abs=1e-12)


def test_one_torque_number_drives_every_motor(client):
    walker = walker_preset("three_link")
    q, dq = [1.8, 0.3, -3.2], [0.4, -0.1, 0.2]
    body = post(client, "/api/dynamics", {"model": "three_link", "u": 2.5,
                                          "state": {"q": q, "dq": dq}})
    assert body["u"] == [2.5, 2.5]
    assert body["accelerations"] == walker.accelerations(np.array(q), np.array(dq),
                                                         np.array([2.5, 2.5])).tolist()


@pytest.mark.parametrize(("body", "field", "text"), [
    ({"model": "rabbit", "state": {"convention": "drake", "x": [0, 0, 0, 0]}},
     "body.state.drake", "Drake's angles are the compass gait's"),
    ({"model": "rabbit", "state": {"q": [1.5, 0, 0], "dq": [0, 0, 0]}}, "body.state.seed.q",
     "n = 5 coordinates, got 3"),
    ({"model": "rabbit", "u": [1.0, 2.0], "state": {"q": [1.5, 0, -3.1, 3.1, 0],
                                                    "dq": [0] * 5}},
     "body.u", "one per motor (4: left_knee, left_hip, right_hip, right_knee), got 2"),
    ({"model": "goswami", "u": [1.0], "state": {"q": [1.5, -3.0], "dq": [0, 0]}}, "body.u",
     "one motor, the hip"),
    ({"model": "goswami", "state": {"q": [1.5, -3.0, 0.0], "dq": [0, 0, 0]}},
     "body.state.seed.q", "compass gait's 2 coordinates"),
    ({"model": {"kind": "urdf", "urdf": "<robot name='x'><link name='a'/></robot>"},
      "state": {"q": [1.5], "dq": [0]}}, "body.model", "a walker needs at least one joint"),
])
def test_bad_general_dynamics_are_422_naming_the_field(client, body, field, text):
    r = client.post("/api/dynamics", json=body)
    assert r.status_code == 422, r.text
    message = r.json()["message"]
    assert field in message and text in message, message


# -- constraints and zero dynamics ------------------------------------------------------
@pytest.mark.parametrize("key", list(WALKERS))
def test_the_initial_design_is_gaitcores_and_puts_the_foot_down_at_the_strike(client, designs,
                                                                               key):
    walker, vc = designs[key]
    out = post(client, "/api/constraints/evaluate",
               {"model": WALKERS[key][0], "constraint": {"kind": "initial", "step_length": STEP},
                "num": 41})
    assert out["constraint"] == outputs_dict(vc)
    theta = np.linspace(vc.theta_plus, vc.theta_minus, 41)
    h, _, ddh = vc.desired(theta)
    assert out["theta"] == theta.tolist()
    assert [o["h"] for o in out["outputs"]] == h.T.tolist()
    assert [o["ddh"] for o in out["outputs"]] == ddh.T.tolist()
    assert [o["name"] for o in out["outputs"]] == [walker.links[i].joint_name
                                                   for i in walker.actuated]
    assert out["q"] == vc.configuration(theta).tolist()
    # The design's contract, checked in the world: the swing foot lands STEP ahead on the
    # ground. It is a least-squares compromise with staying near standing (weights 10 and
    # 0.1, gaitcore.vhc.gait_design.feet_apart), about 1e-4 m off: 1 mm bounds it.
    assert out["swing_foot"][-1] == pytest.approx([STEP, 0.0], abs=1e-3)
    assert out["swing_foot"][-1] != pytest.approx(out["swing_foot"][0], abs=0.1)


@pytest.mark.parametrize("key", list(WALKERS))
def test_zero_dynamics_of_a_general_walker_are_gaitcores(client, designs, key):
    walker, vc = designs[key]
    spec = outputs_dict(vc)
    body = post(client, "/api/zero-dynamics",
                {"model": WALKERS[key][0], "constraint": spec, "num": 301, "max_points": 301,
                 "mu": 0.6, "min_normal_force": 0.0, "u_max": 80.0, "portrait_z0": [0.5, 1.0],
                 "return_map_z": [0.2, 0.4]})
    zd = hybrid_zero_dynamics(walker, vc, num=301)
    iv = hzd_admissible_interval(zd, torque_limits=np.full(len(walker.actuated), 80.0),
                                 min_normal_force=0.0, mu=0.6)
    factor = hzd_impact_factor(walker, vc)
    fp = hzd_fixed_point(zd, factor)
    assert body["alpha"] == zd.alpha.tolist() and body["Gamma"] == zd.Gamma.tolist()
    assert [t["z"] for t in body["torques"]] == zd.torque_z.T.tolist()
    assert body["outputs"] == [walker.links[i].joint_name for i in walker.actuated]
    adm = body["admissible"]
    assert (adm["z_lo"], adm["lower_limit"], adm["upper_limit"]) == (
        iv.z_lo, iv.lower_limit, iv.upper_limit)
    assert adm["z_hi"] == (iv.z_hi if math.isfinite(iv.z_hi) else None)
    assert body["impact"]["delta"] == factor.delta
    assert body["impact"]["post_velocity"] == factor.post_velocity.tolist()
    assert body["fixed_point"]["status"] == fp.status.value
    # The restricted map at the points asked: Z⁺ ↦ δ²(Γ Z⁺ + Ψ) (docs/theory.md §10.3).
    d2 = factor.delta ** 2
    assert body["return_map"]["z_next"] == pytest.approx(
        [d2 * (zd.Gamma_f * z + zd.Psi_f) for z in (0.2, 0.4)], rel=1e-14)
    # An impact-invariant design: the strike lands on the manifold (defect at round-off).
    assert body["impact"]["invariance_defect"] < 1e-9
    assert body["impact"]["configuration_gap"] < 1e-9
    assert [c["completes"] for c in body["portrait"]] == [
        bool(np.all(zd.speed_squared(z) > 0)) for z in (0.5, 1.0)]


def test_the_compass_gait_as_outputs_agrees_with_its_closed_form(client):
    """The 'flat' gait two ways: the compass gait's q2 = φ(q1) (its own closed form,
    gaitcore.zero_dynamics) and the same curve as the two-link walker's outputs
    (gaitcore.hybrid_zero_dynamics, the general kernel): independent computations of Γ,
    δ, Z* and the interval. Both use sixth-order quadrature on 2001 points, so they agree
    to ~1e-10 relative; 1e-8 leaves room for the two impact maps' round-off."""
    vc = from_compass_constraint(hzd_gait("flat").constraint)
    common = {"model": "goswami", "num": 2001, "mu": 0.6, "min_normal_force": 0.0,
              "u_max": 40.0}
    compass = post(client, "/api/zero-dynamics", {**common, "constraint": {"kind": "gait",
                                                                           "name": "flat"}})
    general = post(client, "/api/zero-dynamics", {**common, "constraint": outputs_dict(vc)})
    for key in ("Gamma_f", "Psi_f"):
        assert general[key] == pytest.approx(compass[key], rel=1e-8), key
    # The compass gait's least entry speed is the maximum of −Ψ/Γ on the interpolant, the
    # general walker's on the grid: O(h²) apart, 2e-7 relative at 2001 points.
    assert general["min_entry_speed"] == pytest.approx(compass["min_entry_speed"], rel=1e-5)
    assert general["impact"]["delta"] == pytest.approx(compass["impact"]["delta"], rel=1e-8)
    assert general["fixed_point"]["z_star"] == pytest.approx(compass["fixed_point"]["z_star"],
                                                             rel=1e-8)
    for end in ("z_lo", "z_hi"):
        assert general["admissible"][end] == pytest.approx(compass["admissible"][end], rel=1e-6)
    assert general["admissible"]["upper_limit"].split(":")[0] == compass["admissible"][
        "upper_limit"]
    assert general["outputs"] == ["hip"]


def test_a_found_gait_posts_back_as_outputs(client):
    """The optimiser's constraint fields with kind 'outputs' are the request's."""
    walker = walker_preset("three_link")
    x, c = initial_design(walker, STEP, 4)
    vc = constraint_from_design(walker, x, c, 4)
    fields = {k: v for k, v in outputs_dict(vc).items() if k != "kind"}
    body = post(client, "/api/zero-dynamics", {"model": "three_link",
                                               "constraint": {"kind": "outputs", **fields}})
    assert body["constraint"] == {"kind": "outputs", **fields}


@pytest.mark.parametrize(("body", "field", "text"), [
    ({"model": "rabbit", "constraint": {"kind": "gait", "name": "flat"}},
     "body.constraint.gait", "send kind 'outputs'"),
    ({"model": "three_link", "constraint": {"kind": "initial"},
      "next_constraint": {"kind": "gait", "name": "flat"}},
     "body.next_constraint.gait", "of the same family"),
    ({"model": "three_link", "constraint": {
        "kind": "outputs", "H0": [[0, 1, 0, 0, 0]], "c": [1, 0, 0, 0, 0], "theta_plus": 1.4,
        "theta_minus": 1.8, "degree": 3, "coefficients": [[0, 0, 0, 0]]}},
     "body.constraint.outputs.H0", "H0 must be 2 × 3"),
    ({"model": "three_link", "constraint": {
        "kind": "outputs", "H0": [[0, 1, 0], [0, 0, 1]], "c": [1, 0, 0], "theta_plus": 1.8,
        "theta_minus": 1.4, "degree": 3, "coefficients": [[0, 0, 0, 0], [0, 0, 0, 0]]}},
     "body.constraint", "theta_plus must be < theta_minus"),
    ({"model": "three_link", "constraint": {
        "kind": "outputs", "H0": [[0, 1, 0], [0, 1, 0]], "c": [1, 0, 0], "theta_plus": 1.4,
        "theta_minus": 1.8, "degree": 3, "coefficients": [[0, 0, 0, 0], [0, 0, 0, 0]]}},
     "body.constraint", "must be invertible"),
    ({"model": {"kind": "links", "links": [
        {"name": "stance", "parent": -1, "com": [0.5, 0], "mass": 20, "inertia": 0.5},
        {"name": "swing", "parent": 0, "com": [0.5, 0], "mass": 5, "inertia": 0.4,
         "joint": [1, 0], "actuated": True}],
      "points": {"hip": {"link": 0, "x": 1, "y": 0}, "swing_foot": {"link": 1, "x": 1, "y": 0}}},
      "constraint": {"kind": "initial"}}, "body", "mirror"),
])
def test_bad_walker_constraints_are_422_saying_why(client, body, field, text):
    paths = ["/api/zero-dynamics"] + ([] if "next_constraint" in body else
                                      ["/api/constraints/evaluate"])
    for path in paths:
        r = client.post(path, json=body)
        assert r.status_code == 422, r.text
        message = r.json()["message"]
        assert field in message and text in message, message


# -- the compass gait's searches ------------------------------------------------------------
GUESS = {"convention": "drake", "x": [-0.22, 0.32, 1.09, 0.38]}


@pytest.mark.parametrize(("path", "body", "text"), [
    ("/api/limit-cycle", {"guess": GUESS}, "POST /api/gaits/optimize"),
    ("/api/jobs/limit-cycle", {"guess": GUESS}, "POST /api/zero-dynamics"),
    ("/api/analysis/bifurcation", {}, "no passive gait"),
    ("/api/analysis/basin", {}, "step_iterates"),
    ("/api/analysis/shape-sweep", {}, "one Bézier per motor"),
])
@pytest.mark.parametrize("model", ["rabbit", "three_link", URDF])
def test_compass_only_searches_are_422_saying_what_to_use(client, path, body, text, model):
    r = client.post(path, json={**body, "model": model})
    assert r.status_code == 422, r.text
    message = r.json()["message"]
    assert message.startswith("body.model: ") and "needs the compass gait" in message
    assert text in message, message


def test_compass_parameters_as_a_walker_spec_keep_the_compass_answer(client):
    params = CompassGait.goswami().to_dict()
    with_kind = post(client, "/api/dynamics", {"model": {"kind": "compass", **params},
                                               "state": {"q": [1.8, -3.6], "dq": [0.5, -1.0]}})
    without = post(client, "/api/dynamics", {"model": params,
                                             "state": {"q": [1.8, -3.6], "dq": [0.5, -1.0]}})
    assert with_kind == without and with_kind["model"] == params


@pytest.mark.parametrize("path", ["/api/limit-cycle", "/api/jobs/limit-cycle"])
def test_the_compass_search_takes_only_the_compass_controllers(client, path):
    """The search runs the compass gait's hip: passive or 'vhc' (a 'joint_pd' controller
    without a target once reached an assertion, a 500)."""
    r = client.post(path, json={"guess": GUESS, "controller": {"kind": "joint_pd"}})
    assert r.status_code == 422, r.text
    assert "body.controller" in r.json()["message"]
