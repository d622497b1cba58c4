"""The compass gait's ground reaction from its closed form
(:func:`~gaitcore.hybrid.compass_kernel.ground_reactions`) against the general model
kernel's ``stance_forces`` (the path every walker took before), and against the rate of
change of the walker's total momentum along a simulated swing.
"""

from __future__ import annotations

import numpy as np
import pytest

from gaitcore import CompassGait, JointPD, Slope, from_drake, hzd_gait, simulate
from gaitcore.hybrid.walk_data import general, ground_reactions
from gaitcore.model.kernels import stance_forces

MODELS = {"seed": CompassGait.seed(), "goswami": CompassGait.goswami(),
          "heavy hip": CompassGait.heavy_hip(),
          "odd": CompassGait(leg_mass=3.0, leg_length=0.8, leg_com_from_foot=0.3,
                             leg_inertia=0.1, hip_mass=2.5, gravity=1.62)}
#: Both sides solve the same 2×2 system of (1.9) and sum the same terms in other orders:
#: they differ by rounding, a few ulps of the force scale (the weight, or the force when
#: a fast state makes it larger) times the mass matrix's bounded condition number
#: (about 1e-15 seen). A wrong sign, term or mass shows at 1e-3 or more.
RTOL = 1e-12


def _general(model: CompassGait, qs, dqs, u) -> np.ndarray:
    """The general walker's kernel, the model frame mirrored (the previous path)."""
    w = general(model)
    d = w.kernel_data()
    with np.errstate(all="ignore"):
        f = stance_forces(d.parent, d.geom, w.gravity, w.B, np.ascontiguousarray(qs),
                          np.ascontiguousarray(dqs), np.ascontiguousarray(u, dtype=float))
    f[:, 0] *= -1.0
    return f


def _assert_close(model: CompassGait, got: np.ndarray, want: np.ndarray) -> None:
    scale = np.maximum(model.total_mass * model.gravity, np.abs(want).max(axis=1))
    err = np.abs(got - want).max(axis=1) / scale
    assert got.shape == want.shape and err.max() < RTOL, err.max()


@pytest.mark.parametrize("name", list(MODELS))
def test_closed_form_is_the_general_kernel_at_random_states(name):
    """Any angles, fast velocities and large torques; both signs of the mirrored x."""
    model = MODELS[name]
    rng = np.random.default_rng(7)
    qs = rng.uniform(-2.0 * np.pi, 2.0 * np.pi, (4000, 2))
    dqs = rng.uniform(-12.0, 12.0, (4000, 2))
    u = rng.uniform(-80.0, 80.0, (4000, 1))
    got, want = ground_reactions(model, qs, dqs, u), _general(model, qs, dqs, u)
    _assert_close(model, got, want)
    assert (got[:, 0] > 1.0).any() and (got[:, 0] < -1.0).any()


def _walk(name: str) -> tuple[CompassGait, object]:
    """``(model, simulation)``: the HTTP API's passive walk, a hip PD law, a constraint
    controller."""
    slope, start = Slope(0.0525), from_drake([0.0, 0.0, 0.4, -2.0])
    goswami = CompassGait.goswami()
    if name == "passive":
        return goswami, simulate(goswami, *start, terrain=slope, steps=10)
    if name == "hip pd":
        return goswami, simulate(goswami, *start, terrain=slope, steps=3,
                                 controller=JointPD(target=-2.4, kp=2.0, kd=0.2))
    gait = hzd_gait("flat")
    return gait.model, simulate(gait.model, *gait.initial_state(),
                                controller=gait.controller(), steps=4)


@pytest.mark.parametrize("name", ["passive", "hip pd", "vhc"])
def test_closed_form_is_the_general_kernel_on_walks(name):
    """A walk's ground reaction field is the previous path's on its own samples."""
    model, sim = _walk(name)
    assert isinstance(model, CompassGait) and sim.t.size > 50
    if name != "passive":
        assert np.abs(sim.torques).max() > 0.1  # the torque term is exercised
    _assert_close(model, sim.ground_reaction, _general(model, sim.q, sim.dq, sim.torques))


def test_force_is_the_rate_of_change_of_momentum():
    """``dp/dt = F − m_tot g ŷ`` along a swing under hip torque, ``p = Σ mᵢ vᵢ`` from the
    model's own Jacobians; second-order differences of 1 ms samples of an integration
    at tolerance 1e-10 agree to a few 1e-6 of the weight (1e-1 with x unmirrored)."""
    model = CompassGait.goswami()
    sim = simulate(model, *from_drake([0.0, 0.0, 0.4, -2.0]), terrain=Slope(0.0525), steps=1,
                   sample_dt=1e-3, controller=JointPD(target=-2.4, kp=20.0, kd=2.0))
    swing = sim.step == 0
    t, qs, dqs = sim.t[swing], sim.q[swing], sim.dq[swing]
    assert t.size > 150 and np.abs(sim.torques[swing]).max() > 1.0
    v = model.velocities(qs, dqs)
    masses = {"stance_com": model.leg_mass, "hip": model.hip_mass,
              "swing_com": model.leg_mass}
    p = sum(m * v[k] for k, m in masses.items())
    dp = np.gradient(p, t, axis=0, edge_order=2)[2:-2]
    f = sim.ground_reaction[swing][2:-2] - [0.0, model.total_mass * model.gravity]
    weight = model.total_mass * model.gravity
    assert np.abs(dp - f).max() < 1e-4 * weight
    assert np.abs(f).max() > 0.05 * weight  # the check is not of two zeros


def test_non_finite_states_give_nan():
    model = CompassGait.seed()
    qs = np.array([[np.nan, 1.0], [np.inf, 0.0], [1.0, -2.0], [1.0, -2.0]])
    dqs = np.array([[0.0, 0.0], [0.0, 0.0], [-np.inf, 0.0], [0.0, 0.0]])
    u = np.array([[0.0], [0.0], [0.0], [np.nan]])
    f = ground_reactions(model, qs, dqs, u)
    assert f.shape == (4, 2) and np.isnan(f).all()
    assert ground_reactions(model, np.zeros((0, 2)), np.zeros((0, 2)),
                            np.zeros((0, 1))).shape == (0, 2)
