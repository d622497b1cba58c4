"""POST /api/zero-dynamics returns a general walker's pointwise feasible band: gaitcore's
``hzd_feasible_band`` under the request's limits (``u_max`` on every motor, the normal
force, friction), on the response grid; and, for the compass gait written as the two-link
walker's outputs, the compass gait's own band from its independent closed form."""

import numpy as np
import pytest

pytest.importorskip("fastapi")

from gaitcore import (
    from_compass_constraint,
    hybrid_zero_dynamics,
    hzd_feasible_band,
    hzd_gait,
    walker_preset,
)
from gaitcore.vhc.gait_design import constraint_from_design, initial_design
from server.api.schemas.constraint import outputs_dict


def post(client, body):
    r = client.post("/api/zero-dynamics", json=body)
    assert r.status_code == 200, r.text
    return r.json()


def nulls(values: np.ndarray) -> list[float | None]:
    """An array as JSON carries it: infinite values as null."""
    return [float(v) if np.isfinite(v) else None for v in values]


@pytest.fixture(scope="module")
def rabbit():
    walker = walker_preset("rabbit")
    x, c = initial_design(walker, 0.3, 5)
    return walker, constraint_from_design(walker, x, c, 5)


@pytest.mark.parametrize("limits", [
    {"u_max": 60.0, "min_normal_force": 50.0, "mu": 0.3},
    {},  # the walker's own torque limits, the normal force and friction not checked
])
def test_a_general_walkers_band_is_gaitcores(client, rabbit, limits):
    walker, vc = rabbit
    body = post(client, {"model": "rabbit", "constraint": outputs_dict(vc), "num": 301,
                         "max_points": 301, **limits})
    zd = hybrid_zero_dynamics(walker, vc, num=301)
    torque = None if "u_max" not in limits else np.full(4, limits["u_max"])
    lo, hi = hzd_feasible_band(zd, torque_limits=torque,
                               min_normal_force=limits.get("min_normal_force"), mu=limits.get("mu"))
    # The same function on the same inputs: equal bits.
    assert body["feasible_band"]["z_lo"] == nulls(lo)
    assert body["feasible_band"]["z_hi"] == nulls(hi)
    assert len(body["feasible_band"]["z_lo"]) == len(body["theta"])
    # The admissible interval's ends are the band's: a curve from inside it stays inside.
    adm = body["admissible"]
    assert adm["feasible"]
    z0 = 1.5 * adm["z_lo"] if adm["z_hi"] is None else 0.5 * (adm["z_lo"] + adm["z_hi"])
    curve = zd.speed_squared(z0)
    assert np.all((curve >= lo) & (curve <= hi))


def test_the_compass_gait_as_outputs_has_the_compass_gaits_band(client):
    """The 'flat' gait two ways (its own closed form, and the two-link walker's outputs by
    the general kernel) under the same limits: bands within 1e-6 relative (sixth-order
    quadrature on 2001 points on both sides; the torque and force coefficients agree to
    about 1e-10, and an edge −q_0/q_Z divides two of them)."""
    vc = from_compass_constraint(hzd_gait("flat").constraint)
    common = {"model": "goswami", "num": 2001, "mu": 0.6, "min_normal_force": 5.0,
              "u_max": 40.0}
    compass = post(client, {**common, "constraint": {"kind": "gait", "name": "flat"}})
    general = post(client, {**common, "constraint": outputs_dict(vc)})
    assert general["theta"] == pytest.approx(compass["theta"], rel=1e-12)
    for edge in ("z_lo", "z_hi"):
        a = np.array(compass["feasible_band"][edge], dtype=float)
        b = np.array(general["feasible_band"][edge], dtype=float)
        assert np.array_equal(np.isnan(a), np.isnan(b)), edge  # nulls where the other's
        np.testing.assert_allclose(b[~np.isnan(b)], a[~np.isnan(a)], rtol=1e-6, atol=1e-9)
    assert any(v is not None for v in general["feasible_band"]["z_hi"])  # the limits bind
