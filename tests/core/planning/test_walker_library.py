"""Motion-primitive libraries for a general walker (five-link RABBIT): impact invariance,
closed forms against a direct analysis, persistence with the walker, and plans verified
by re-evaluating the closed form from scratch.

The library is small (two step lengths, three height changes, three shapes, one with a
torso lean, and the step-down posture that holds the hip back: 108 primitives) and its
two optimal gaits take a minute or two, so the module is slow.
"""

import numpy as np
import pytest

from gaitcore import CompassGait, Flat
from gaitcore.model.presets import walker_preset
from gaitcore.planning.execute import execute
from gaitcore.planning.library import PrimitiveLibrary
from gaitcore.planning.search import PLANNERS, Goal, PlanStart, plan
from gaitcore.planning.walker_library import (
    GaitLibrarySpec,
    _posture,
    build_walker_library,
    flat_start,
)
from gaitcore.vhc.hzd import hybrid_zero_dynamics
from gaitcore.vhc.hzd_interval import hzd_admissible_interval
from gaitcore.vhc.invariance import hzd_impact_factor
from gaitcore.vhc.optimize import GaitLimits

pytestmark = pytest.mark.slow

WALKER = walker_preset("rabbit")
SPEC = GaitLibrarySpec(step_lengths=(0.3, 0.35), height_changes=(-0.025, 0.0, 0.025),
                       shapes=(1.0, 1.5, (1.0, 0.15)), hip_drop=1.0, grid=301,
                       torque_limit=150.0,
                       limits=GaitLimits(mu=0.6, min_clearance=0.1, torque_limits=150.0))
BUDGET = dict(max_nodes=50_000, time_limit=None)


@pytest.fixture(scope="module")
def library():
    return build_walker_library(WALKER, SPEC, workers=2)


def test_every_pair_is_there_and_most_are_feasible(library):
    n = len(SPEC.configurations)
    assert len(library) == n * n * len(SPEC.shapes)
    assert library.feasible.mean() > 0.5
    assert library.torque_z.shape[2] == len(WALKER.actuated)


def test_primitives_start_after_their_predecessors_and_land_on_their_footholds(library):
    """Configuration continuity: (a → b) ends with the swing foot at b's displacement,
    and starts at the relabelled end of every primitive that lands in a."""
    for k in range(0, len(library), 5):
        c = library.constraint(k)
        foot = WALKER.points_world(c.end, ("swing_foot",))[0]
        np.testing.assert_allclose(foot, library.configurations[library.end[k]], atol=1e-9)
        before = library.constraint(int(np.flatnonzero(library.end == library.start[k])[0]))
        q_plus, _ = WALKER.relabel(before.end, np.zeros(WALKER.n))
        np.testing.assert_allclose(c.start, q_plus, atol=1e-9)


def test_every_compatible_pair_is_impact_invariant_with_the_stored_delta(library):
    """δ from the impact map and the next constraint (an independent computation) is
    the stored per-configuration δ, and the post-impact velocity is on the manifold."""
    rng = np.random.default_rng(7)
    for k in rng.choice(len(library), 10, replace=False):
        b = library.end[k]
        for j in library.successors(b)[::4]:
            f = hzd_impact_factor(WALKER, library.constraint(int(k)), library.constraint(int(j)))
            assert f.configuration_gap < 1e-9
            assert f.invariance_defect < 1e-8
            assert abs(f.delta - library.delta[b]) < 1e-10


def test_stored_closed_forms_equal_a_direct_analysis(library):
    for k in np.flatnonzero(library.feasible)[::6]:
        zd = hybrid_zero_dynamics(WALKER, library.constraint(int(k)), num=SPEC.grid)
        iv = hzd_admissible_interval(zd, torque_limits=np.full(4, 150.0),
                                     min_normal_force=0.0, mu=SPEC.mu)
        assert library.gamma_f[k] == pytest.approx(zd.Gamma_f, rel=1e-12)
        assert library.psi_f[k] == pytest.approx(zd.Psi_f, rel=1e-12, abs=1e-14)
        assert (library.z_lo[k], library.z_hi[k]) == pytest.approx((iv.z_lo, iv.z_hi),
                                                                   rel=1e-12)
        # The 61-point Simpson table against the full-grid step time (table resolution).
        z0 = 0.5 * (iv.z_lo + iv.z_hi)
        assert library.step_time(int(k), z0) == pytest.approx(float(zd.step_time(z0)),
                                                              rel=1e-3)


def test_a_lean_moves_only_the_hips_inner_columns_by_the_lean(library):
    """Shape (1.0, 0.15) is shape 1.0 with the stance hip's inner columns moved by +0.15
    rad and the swing hip's by −0.15: the same start, end and end slopes (so the same
    impact invariance), the torso leaned forward in between."""
    plain, leaned = SPEC.shapes.index(1.0), SPEC.shapes.index((1.0, 0.15))
    m = SPEC.degree
    pairs = 0
    for k in np.flatnonzero(library.shape == leaned):
        j = np.flatnonzero((library.start == library.start[k]) & (library.end == library.end[k])
                           & (library.shape == plain))[0]
        a, b = library.coefficients[k], library.coefficients[j]
        if not (np.isfinite(a).all() and np.isfinite(b).all()):
            continue
        want = np.zeros_like(a)
        want[1, 2:m - 1], want[2, 2:m - 1] = 0.15, -0.15
        np.testing.assert_allclose(a - b, want, atol=1e-12)
        pairs += 1
    assert pairs >= 0.8 * len(SPEC.configurations) ** 2


def test_every_feasible_primitive_turns_the_stance_link_forward(library):
    """On a grid five times finer than the library's: ``dq₁/dθ > 0`` all along every
    feasible primitive, so a walker that keeps its phase advancing never rotates its
    stance leg backwards (the simulator's walked-backwards event)."""
    for k in np.flatnonzero(library.feasible):
        c = library.constraint(int(k))
        rate = c.tangent(np.linspace(c.theta_plus, c.theta_minus, 1501))[:, 0]
        assert rate.min() > 0.0, f"primitive {k}: the stance link turns back"


def test_the_step_down_posture_keeps_the_hip_back(library):
    """With ``hip_drop = 1`` the pre-impact hip of a step 2.5 cm down is drawn to the flat
    posture's hip lowered by the drop: it moves forward less than half as far as with the
    least change of every joint (which pitches the walker forward to reach down), and the
    swing foot is on the foothold exactly in both."""
    flat = library.configuration_of(0.3, 0.0)
    k = int(np.flatnonzero((library.start == flat) & (library.end == flat)
                           & library.feasible)[0])
    vc = library.constraint(k)
    hip0 = WALKER.points_world(np.asarray(vc.end), ("hip",))[0]
    low = {d: _posture(WALKER, vc, 0.3, -0.025, hip_drop=d) for d in (0.0, 1.0)}
    pts = {d: WALKER.points_world(p.q, ("hip", "swing_foot")) for d, p in low.items()}
    assert abs(pts[1.0][0, 0] - hip0[0]) < 0.5 * abs(pts[0.0][0, 0] - hip0[0])
    assert pts[1.0][0, 1] < hip0[1]
    for d in low:
        np.testing.assert_allclose(pts[d][1], [0.3, -0.025], atol=1e-9)


def verify(library, terrain, start, p):
    """The plan re-evaluated from scratch: each primitive's zero dynamics and interval
    computed anew on a finer grid, δ from the impact map of each consecutive pair, the
    footholds from the walker's own kinematics."""
    z, x, h = start.z, start.x, float(terrain.height(start.x))
    ks = p.primitives
    assert ks[0] in library.successors(start.configuration)
    for i, k in enumerate(ks):
        c = library.constraint(int(k))
        zd = hybrid_zero_dynamics(WALKER, c, num=1001)
        iv = hzd_admissible_interval(zd, torque_limits=np.full(4, 150.0),
                                     min_normal_force=0.0, mu=SPEC.mu)
        # Grid 1001 against the library's 301: the interval edges move by ~1e-6.
        assert iv.z_lo - 1e-5 <= z <= iv.z_hi + 1e-5, f"step {i}: Z⁺ = {z} outside"
        assert z == pytest.approx(p.z_plus[i], rel=1e-9)
        foot = WALKER.points_world(c.end, ("swing_foot",))[0]
        x, h = x + foot[0], h + foot[1]
        np.testing.assert_allclose(p.footholds[i + 1], [x, h], atol=1e-9)
        assert abs(terrain.height(x) - h) < 1e-9
        z_minus = float(zd.end_speed_squared(z))
        assert z_minus == pytest.approx(p.z_minus[i], rel=1e-9)
        after = library.constraint(int(ks[i + 1])) if i + 1 < ks.size else c
        z = hzd_impact_factor(WALKER, c, after).delta ** 2 * z_minus


@pytest.mark.parametrize("planner", PLANNERS)
def test_every_planner_plans_for_the_five_link_walker_and_each_plan_verifies(library,
                                                                             planner):
    c, z = flat_start(library, 0.3)
    start = PlanStart(0.0, c, z)
    for terrain, goal in ((Flat(), Goal(steps=12)), (Flat(), Goal(x=3.0))):
        p = plan(library, terrain, start, goal, planner=planner, **BUDGET)
        assert p.ok, f"{planner}: {p.message}"
        verify(library, terrain, start, p)


def test_a_library_saves_with_its_walker_and_refuses_another(library, tmp_path):
    path = library.save(tmp_path / "rabbit.npz")
    back = PrimitiveLibrary.load(path, walker=WALKER)
    assert back.walker.name == "rabbit" and back.spec == library.spec
    for name in PrimitiveLibrary._ARRAYS:
        np.testing.assert_array_equal(getattr(back, name), getattr(library, name))
    np.testing.assert_array_equal(back.outputs, library.outputs)
    k = int(np.flatnonzero(library.feasible)[0])
    np.testing.assert_array_equal(back.constraint(k).coefficients,
                                  library.constraint(k).coefficients)
    for other in (walker_preset("three_link"), CompassGait.heavy_hip()):
        with pytest.raises(ValueError, match=r"made for walker 'rabbit'.*not for walker"):
            PrimitiveLibrary.load(path, walker=other)
        with pytest.raises(ValueError, match="rabbit"):
            library.check_walker(other)
    library.check_walker(walker_preset("rabbit"))  # an equal walker is accepted


def test_bad_walker_library_input_raises():
    with pytest.raises(ValueError, match="strictly increasing"):
        GaitLibrarySpec(step_lengths=(0.4, 0.3))
    with pytest.raises(ValueError, match="grid"):
        GaitLibrarySpec(grid=3)
    with pytest.raises(ValueError, match="Walker"):
        build_walker_library(CompassGait.heavy_hip(), SPEC)
    with pytest.raises(ValueError, match="one per step length"):
        build_walker_library(WALKER, SPEC, gaits=[])


def test_plans_are_walked_by_the_five_link_walker_in_the_full_simulation(library, tmp_path):
    """Receding-horizon execution with the HZD controller: every step lands on its
    planned foothold and the closed form predicts θ̇⁻ = c q̇⁻ at every impact to 1e-6 (in
    fact ~1e-10: the controller starts on the manifold and every pair is
    impact-invariant, so the state stays on it to the integrator's accuracy)."""
    c, z = flat_start(library, 0.3)
    run = execute(library, Flat(), PlanStart(0.0, c, z), Goal(steps=5),
                  planner="best_first_viability", sample_dt=None, walker=WALKER)
    assert run.ok, run.message
    assert len(run.steps) == 5 and run.max_speed_error < 1e-6
    np.testing.assert_allclose([s.foothold for s in run.steps],
                               [s.planned_foothold for s in run.steps], atol=1e-6)
    with pytest.raises(ValueError, match="made for walker 'rabbit'"):
        execute(library, Flat(), PlanStart(0.0, c, z), Goal(steps=1),
                walker=walker_preset("three_link"))
