"""Terrain-aware viable sets: equal to exhaustive search, and what they let planners do."""

import math
import types

import numpy as np
import pytest

from gaitcore import Blocks, SteppingStones, random_blocks
from gaitcore.planning import search as search_module
from gaitcore.planning import viability as viability_module
from gaitcore.planning.execute import execute
from gaitcore.planning.footholds import FootholdRules, Footholds
from gaitcore.planning.library import LibrarySpec, build_library
from gaitcore.planning.search import Goal, PlanStart, PlanStatus, plan
from gaitcore.planning.viability import MAX_INTERVALS, viability_map
from tests.planning_fixtures import PLANNING_MODEL, start_speed

SMALL = LibrarySpec(step_lengths=(0.25, 0.35), height_changes=(-0.025, 0.0, 0.025),
                    shapes=((-0.6, -0.45), (-1.5, -1.2)), grid=201)
RULES = FootholdRules()
#: A deterministic node budget, never a wall-clock limit; reaching it fails the test.
BUDGET = dict(max_nodes=200_000, time_limit=None)


@pytest.fixture(scope="module")
def small():
    return build_library(PLANNING_MODEL, SMALL, workers=2)


def reachable(lib, footholds, terrain, x, a, z, target, depth=0):
    """Exhaustive depth-first search: is there any valid sequence from (x, a, z) to x ≥
    target? The same step rules as the planner, none of the viability machinery."""
    if x >= target - 1e-9:
        return True
    h = float(terrain.height(x))
    ks = np.flatnonzero((lib.start == a) & lib.feasible)
    ks = ks[(lib.z_lo[ks] <= z) & (z <= lib.z_hi[ks])]
    if ks.size == 0:
        return False
    ends = lib.end[ks]
    x_new = x + lib.configurations[ends, 0]
    ok = footholds.valid(ks, x, h, x_new, h + lib.configurations[ends, 1])
    for k, c, xn in zip(ks[ok], ends[ok], x_new[ok], strict=True):
        z_next = lib.delta[c] ** 2 * (lib.gamma_f[k] * z + lib.psi_f[k])
        if reachable(lib, footholds, terrain, float(xn), int(c), z_next, target, depth + 1):
            return True
    return False


@pytest.mark.parametrize("seed", [0, 3, 7])
def test_viable_sets_equal_exhaustive_search(small, seed):
    terrain = random_blocks(seed=seed, length=1.6, block_length=(0.4, 0.8),
                            height_change=(-0.025, 0.025), height_step=0.025, max_height=0.025)
    target = 1.4
    vmap = viability_map(small, terrain, -0.5, target, RULES)
    assert vmap.exact
    footholds = Footholds(small, terrain, RULES)
    rng = np.random.default_rng(seed)
    checked = positives = 0
    for x in vmap.positions[vmap.positions < 0.3]:
        for a in range(len(small.configurations)):
            v = vmap.intervals(float(x), a)
            # Speeds on both sides of every edge of the set, and random ones.
            zs = list(rng.uniform(0.05, 6.0, 6))
            for lo, hi in v:
                zs += [lo * (1 + 1e-6), lo * (1 - 1e-6)] + ([hi * (1 - 1e-6), hi * (1 + 1e-6)]
                                                             if math.isfinite(hi) else [])
            for z in zs:
                want = reachable(small, footholds, terrain, float(x), a, float(z), target)
                got = bool(vmap.contains(float(x), a, float(z)))
                checked += 1
                positives += want
                assert want == got, f"x = {x}, configuration {a}, z = {z}: {got} vs {want}"
    assert checked > 200 and 0 < positives < checked, (checked, positives)


def test_sets_are_sorted_disjoint_and_bounded(small):
    terrain = random_blocks(seed=2, length=3.0, height_change=(-0.025, 0.025),
                            height_step=0.025, max_height=0.025)
    vmap = viability_map(small, terrain, -0.9, 3.0, RULES)
    assert vmap.sets.shape[2] == MAX_INTERVALS
    for i in range(vmap.positions.size):
        for a in range(len(small.configurations)):
            v = vmap.intervals(float(vmap.positions[i]), a)
            assert np.all(v[:, 0] <= v[:, 1])
            assert np.all(v[1:, 0] > v[:-1, 1]), "intervals must be disjoint and sorted"
    assert not vmap.contains(-0.9 + 0.01, 0, 1.0), "off the lattice"
    assert vmap.contains(3.2, 0, 1e-3), "at or beyond the target every speed will do"


def test_an_empty_start_set_is_a_proof_that_exhaustive_search_confirms(small):
    # A 10 cm wall: no primitive climbs it, so nothing gets past it.
    terrain = Blocks(np.array([-3.0, 0.5, 5.0]), np.array([0.0, 0.1]))
    start = PlanStart(-0.5, small.configuration_of(0.25, 0.0), start_speed(small, 0.25))
    p = plan(small, terrain, start, Goal(x=1.5), planner="best_first_viability", **BUDGET)
    assert p.status is PlanStatus.NO_PLAN and p.nodes_expanded == 0
    assert "no plan exists in this library" in p.message
    g = plan(small, terrain, start, Goal(x=1.5), planner="greedy", **BUDGET)
    assert g.status is PlanStatus.NO_PLAN, "exhaustive search must agree"


def test_viability_planner_succeeds_whenever_the_start_is_viable(small):
    for seed in range(6):
        terrain = random_blocks(seed=seed, length=4.0, height_change=(-0.025, 0.025),
                                height_step=0.025, max_height=0.025)
        start = PlanStart(-0.9, small.configuration_of(0.25, 0.0), start_speed(small, 0.25))
        vmap = viability_map(small, terrain, start.x, 3.0, RULES)
        p = plan(small, terrain, start, Goal(x=3.0), planner="best_first_viability",
                 **BUDGET)
        viable = bool(vmap.contains(start.x, start.configuration, start.z))
        assert p.status in (PlanStatus.SUCCESS, PlanStatus.NO_PLAN), p.message
        assert p.ok == viable, p.message
        if p.ok:  # every node of the plan stays viable: no dead end was entered
            a = p.footholds[1:, 0]
            ends = small.end[p.primitives]
            assert vmap.contains(a, ends, np.append(p.z_plus[1:], 1.0)).all()


def test_steps_goal_uses_a_necessary_target(small):
    terrain = random_blocks(seed=4, length=6.0, height_change=(-0.025, 0.025),
                            height_step=0.025, max_height=0.025)
    start = PlanStart(-0.9, small.configuration_of(0.25, 0.0), start_speed(small, 0.25))
    p = plan(small, terrain, start, Goal(steps=8), planner="best_first_viability", **BUDGET)
    g = plan(small, terrain, start, Goal(steps=8), planner="greedy", **BUDGET)
    for r in (p, g):
        assert r.status in (PlanStatus.SUCCESS, PlanStatus.NO_PLAN), r.message
    assert p.ok == g.ok
    if p.ok:
        assert p.steps == 8


def test_bad_input_is_a_clear_error(small):
    terrain = random_blocks(seed=0, length=2.0)
    with pytest.raises(ValueError, match="finite"):
        viability_map(small, terrain, math.nan, 1.0)
    odd = build_library(PLANNING_MODEL, LibrarySpec(
        step_lengths=(0.2 + 1e-4, 0.3 + 3e-5, 0.41 + 7e-6), height_changes=(0.0,),
        shapes=((-0.6, -0.45),), grid=101), workers=1)
    with pytest.raises(ValueError, match="lattice"):
        viability_map(odd, terrain, 0.0, 900.0)


# -- landing from above: the per-configuration end slope -------------------------------
def test_every_primitive_comes_down_onto_its_foothold(small):
    """With ``touchdown_descent`` the swing foot lands with downward speed at least that
    fraction of its forward speed, for steps up as for steps down; where the end slope
    had to be raised from ``slope_end`` for it, exactly that fraction (tolerance:
    roundoff). Steps up need it: ``slope_end`` alone brings the foot up into them."""
    lib, r = small, SMALL.touchdown_descent
    raised = 0
    for k in np.flatnonzero(lib.feasible):
        c = lib.constraint(int(k))
        q = c.configuration(np.array([c.thetaf]))[0]
        slope = float(np.ravel(c.dphi(np.array([c.thetaf])))[0])
        v = lib.model.jacobians(q)["swing_foot"] @ np.array([1.0, slope])
        assert v[0] > 0 and v[1] / v[0] <= -r + 1e-9
        if abs(slope - SMALL.slope_end) > 1e-9:
            raised += 1
            assert slope > SMALL.slope_end
            assert v[1] / v[0] == pytest.approx(-r, abs=1e-9)
        plain = lib.model.jacobians(q)["swing_foot"] @ np.array([1.0, SMALL.slope_end])
        if lib.configurations[lib.end[k], 1] > 0:
            assert plain[1] / plain[0] > -r, "slope_end alone lands flat or rising on a step up"
    assert raised > 0


def test_a_step_up_is_planned_and_walked_in_the_full_simulation(small):
    terrain = Blocks(np.array([-3.0, 0.4, 5.0]), np.array([0.0, 0.025]))
    start = PlanStart(-0.9, small.configuration_of(0.25, 0.0), start_speed(small, 0.25))
    run = execute(small, terrain, start, Goal(x=1.5), planner="best_first_viability",
                  sample_dt=None)
    assert run.status.value == "success", run.message
    assert np.any(np.diff(run.footholds[:, 1]) > 0.02), "the walk must climb the block"
    for s in run.steps:
        assert s.simulated_theta_dot == pytest.approx(s.predicted_theta_dot, rel=1e-6)


def test_the_map_keeps_to_the_planning_time_limit(small, monkeypatch):
    """The wall clock is replaced by one that advances 1 s per reading, so the 0.5 s
    limit is passed at the first check whatever the machine's speed."""
    readings = iter(range(10**6))
    clock = types.SimpleNamespace(perf_counter=lambda: float(next(readings)))
    monkeypatch.setattr(search_module, "time", clock)
    monkeypatch.setattr(viability_module, "time", clock)
    terrain = random_blocks(seed=5, length=30.0, height_change=(-0.025, 0.025),
                            height_step=0.025, max_height=0.025)
    start = PlanStart(-0.9, small.configuration_of(0.25, 0.0), start_speed(small, 0.25))
    p = plan(small, terrain, start, Goal(x=25.0), planner="best_first_viability",
             time_limit=0.5)
    assert p.status is PlanStatus.TIME_LIMIT and "time_limit" in p.message
    with pytest.raises(TimeoutError, match="deadline"):
        viability_map(small, terrain, -0.9, 25.0, deadline=0.0)


def test_the_flat_swing_shortcut_equals_the_full_clearance_check(small):
    """Over one block the clearance of a primitive is a property of the primitive alone;
    the shortcut must agree with the path check everywhere on block courses."""
    ks = np.flatnonzero(small.feasible)
    checked = 0
    for seed in (0, 1):
        terrain = random_blocks(seed=seed, length=4.0, height_change=(-0.05, 0.05),
                                height_step=0.025, max_height=0.05)
        fast, full = Footholds(small, terrain, RULES), Footholds(small, terrain, RULES)
        full.piecewise_flat = False
        for x in np.arange(-1.0, 4.0, 0.0125):
            h = float(terrain.height(x))
            h_new = h + small.configurations[small.end[ks], 1]
            keep = np.abs(h_new - h) < 1e-9       # the others cannot land without an edge
            a = fast._clearance(ks, x, h, h_new)[keep]
            b = full._clearance(ks, x, h, h_new)[keep]
            np.testing.assert_array_equal(a, b, err_msg=f"x = {x}")
            checked += keep.sum()
    assert checked > 10_000


@pytest.mark.parametrize("seed", [0, 1, 2, 3])
def test_the_compiled_map_equals_the_numpy_map_exactly(small, planning_library, seed):
    """The compiled swing checks and interval union make the same map, bit for bit, as
    the numpy reference on random ±5 cm block courses and stepping stones (every set,
    every move list, the exactness flag)."""
    rng = np.random.default_rng(seed)
    terrains = [random_blocks(seed=seed, length=5.0, block_length=(0.3, 1.0),
                              height_change=(-0.05, 0.05), height_step=0.025,
                              max_height=0.05)]
    lengths, gaps = rng.uniform(0.3, 0.8, 12), rng.uniform(0.05, 0.2, 12)
    starts = -3.0 + np.concatenate([[0.0], np.cumsum(lengths + gaps)[:-1]])
    terrains.append(SteppingStones(starts, starts + lengths,
                                   rng.choice([-0.025, 0.0, 0.025], 12)))
    for lib in (small, planning_library):
        for terrain in terrains:
            fast = viability_map(lib, terrain, -0.9, 3.5, RULES)
            slow = viability_map(lib, terrain, -0.9, 3.5, RULES, compiled=False)
            np.testing.assert_array_equal(fast.sets, slow.sets)
            assert fast.exact == slow.exact
            for a, b in zip(fast.moves, slow.moves, strict=True):
                assert (a is None and b is None) or np.array_equal(a, b)
            assert np.isfinite(fast.sets).any(), "some foothold must be viable"


def test_lookup_agrees_with_index_on_and_off_the_lattice(small):
    """``lookup`` (the planner's batched half of ``contains``) finds the lattice foothold
    ``index`` finds, within the 1 µm quantum, and no other: offsets of half a quantum
    stay on it, of two quanta fall off (each is either clearly in or clearly out)."""
    terrain = random_blocks(seed=3, length=6.0, height_change=(-0.025, 0.025),
                            height_step=0.025, max_height=0.025)
    vmap = viability_map(small, terrain, 0.0, 2.0)
    for offset in (0.0, 0.5e-6, -0.5e-6, 2e-6, -2e-6):
        x = vmap.positions + offset
        i, on, beyond = vmap.lookup(x)
        for xk, ik, onk, bk in zip(x, i, on, beyond, strict=True):
            at = vmap.index(float(xk))
            assert onk == (at is not None) == (abs(offset) < 1e-6)
            assert not onk or ik == at
            assert bk == (xk >= vmap.target - 1e-9)
