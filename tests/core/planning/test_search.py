"""Planners: every plan is feasible by an independent check, and the closed form behaves."""

import heapq
import math

import numpy as np
import pytest

from gaitcore import Blocks, Flat, SteppingStones, fixed_point, random_blocks
from gaitcore.planning.intervals import StepMap, forward_speeds
from gaitcore.planning.library import LibrarySpec, build_library
from gaitcore.planning.search import (
    PLANNERS,
    FootholdRules,
    Goal,
    PlanStart,
    PlanStatus,
    plan,
    viable_speeds,
)
from tests.planning_fixtures import PLANNING_MODEL, start_speed

RULES = FootholdRules()
#: A deterministic budget instead of a wall-clock limit: the busiest search here (plain
#: best-first over a 0.025 m step) expands ~19 000 nodes, so hitting it is a failure.
BUDGET = dict(max_nodes=50_000, time_limit=None)


@pytest.fixture(scope="module")
def library(planning_library):
    return planning_library


def check_plan(library, terrain, start, p, rules=RULES):
    """Independent of the planner: chain, intervals, speeds, footholds, clearance."""
    ks = p.primitives
    assert library.start[ks[0]] == start.configuration
    assert np.all(library.start[ks[1:]] == library.end[ks[:-1]]), "configurations must chain"
    assert np.all(library.feasible[ks])
    z = start.z
    x, h = start.x, float(terrain.height(start.x))
    risers = terrain.risers()
    for i, k in enumerate(ks):
        assert library.z_lo[k] <= z <= library.z_hi[k], f"step {i}: Z⁺ = {z} outside"
        assert z == pytest.approx(p.z_plus[i], rel=1e-12)
        dx, dh = library.configurations[library.end[k]]
        x_new, h_new = x + dx, h + dh
        assert p.footholds[i + 1] == pytest.approx([x_new, h_new], abs=1e-12)
        assert terrain.landable(x_new) and abs(terrain.height(x_new) - h_new) < 1e-9
        assert risers.size == 0 or np.min(np.abs(risers - x_new)) >= rules.edge_margin
        path = library.foot_path[k]
        ahead = path[:-1, 0] >= rules.min_step_length
        ground = terrain.contact_height(x + path[:-1, 0])
        assert np.all(h + path[:-1, 1][ahead] >= ground[ahead] - 1e-9), f"step {i} scuffs"
        z_minus = library.gamma_f[k] * z + library.psi_f[k]
        assert z_minus == pytest.approx(p.z_minus[i], rel=1e-12)
        z = library.delta[library.end[k]] ** 2 * z_minus
        x, h = x_new, h_new


@pytest.mark.parametrize("planner", PLANNERS)
@pytest.mark.parametrize("seed", [0, 1, 2])
def test_every_planner_returns_only_feasible_plans(library, planner, seed):
    terrain = random_blocks(seed=seed, length=5.0, height_change=(-0.025, 0.025),
                            height_step=0.025, max_height=0.025)
    start = PlanStart(-0.9, library.configuration_of(0.3, 0.0), start_speed(library, 0.3))
    p = plan(library, terrain, start, Goal(x=3.0), planner=planner, **BUDGET)
    assert p.status is PlanStatus.SUCCESS, p.message  # these courses are all walkable
    check_plan(library, terrain, start, p)
    assert p.footholds[-1, 0] >= 3.0 - 1e-9 and p.nodes_expanded >= p.steps
    assert p.total_time == pytest.approx(sum(p.step_times))


@pytest.mark.parametrize("planner", [pytest.param(p, marks=pytest.mark.slow)
                                     if p == "best_first" else p for p in PLANNERS])
def test_planners_cross_flat_ground_and_a_single_step(library, planner):
    for terrain in (Flat(), Blocks([-5.0, 1.5, 20.0], [0.0, 0.025]),
                    Blocks([-5.0, 1.5, 20.0], [0.0, -0.025])):
        start = PlanStart(0.0, library.configuration_of(0.3, 0.0), start_speed(library, 0.3))
        p = plan(library, terrain, start, Goal(x=3.0), planner=planner, **BUDGET)
        assert p.ok, f"{planner} on {terrain.to_dict()}: {p.message}"
        check_plan(library, terrain, start, p)


def test_plan_entry_interval_is_exact_for_its_sequence(library):
    start = PlanStart(0.0, library.configuration_of(0.3, 0.0), start_speed(library, 0.3))
    p = plan(library, Blocks([-5.0, 1.5, 20.0], [0.0, 0.025]), start, Goal(x=3.0), **BUDGET)
    assert p.ok
    lo, hi = p.entry_interval
    assert lo <= start.z <= hi
    maps = [StepMap(library.z_lo[k], library.z_hi[k], library.gamma_f[k], library.psi_f[k],
                    library.delta[library.end[k]]) for k in p.primitives]
    for z0, inside in ((lo + 1e-9, True), (hi - 1e-9, True), (lo - 1e-6, False),
                       (hi + 1e-6, False)):
        zs = forward_speeds(maps, z0)[:-1]
        ok = all(m.z_lo <= z <= m.z_hi for m, z in zip(maps, zs, strict=True))
        assert ok == inside


def test_one_periodic_primitive_converges_to_the_restricted_fixed_point():
    """A library of one configuration and one shape on flat ground: the planned speeds
    follow Z⁺ ↦ δ²(Γ Z⁺ + Ψ) to its fixed point (docs/theory.md §10)."""
    spec = LibrarySpec(step_lengths=(0.3,), height_changes=(0.0,), shapes=((-0.6, -0.45),))
    lib = build_library(PLANNING_MODEL, spec, workers=1)
    from gaitcore import zero_dynamics
    zd = zero_dynamics(PLANNING_MODEL, lib.constraint(0), num=spec.grid)
    fp = fixed_point(zd, float(lib.delta[0]))
    assert fp.stable and lib.z_lo[0] < fp.z_star < lib.z_hi[0]
    z0 = 0.5 * (lib.z_lo[0] + fp.z_star) if fp.z_star > lib.z_lo[0] else fp.z_star
    p = plan(lib, Flat(), PlanStart(0.0, 0, z0), Goal(steps=250), **BUDGET)
    assert p.ok and p.steps == 250
    errors = np.abs(p.z_plus - fp.z_star)
    assert errors[-1] < 1e-6 * fp.z_star
    ratios = errors[1:20] / errors[:19]  # geometric convergence at the multiplier δ²Γ
    np.testing.assert_allclose(ratios, fp.multiplier, rtol=1e-9)


def test_viability_hull_is_a_necessary_condition(library):
    v = viable_speeds(library)
    for a in range(len(library.configurations)):
        lo, hi = v[a]
        for z in (lo - 1e-3, hi + 1e-3):
            if z <= 0:
                continue
            # Outside the hull no 12-step continuation exists even on permissive terrain:
            # the search space is exhausted (NO_PLAN), not the budget.
            p = plan(library, Flat(), PlanStart(0.0, a, z), Goal(steps=12), planner="greedy",
                     rules=FootholdRules(edge_margin=0.0, clearance=-1.0,
                                         height_tolerance=1.0), **BUDGET)
            assert p.status is PlanStatus.NO_PLAN, p.message


def test_stepping_stones_gaps_are_never_footholds(library):
    stones = SteppingStones([-3.0, 0.5, 1.2, 1.9], [0.3, 0.9, 1.6, 6.0], [0, 0, 0, 0])
    start = PlanStart(0.0, library.configuration_of(0.3, 0.0), start_speed(library, 0.3))
    p = plan(library, stones, start, Goal(x=2.5), planner="best_first_viability", **BUDGET)
    assert p.ok, p.message
    check_plan(library, stones, start, p)


def test_no_plan_is_a_status_with_a_message(library):
    wall = Blocks([-5.0, 0.5, 20.0], [0.0, 0.3])  # a 30 cm wall: no primitive climbs it
    start = PlanStart(0.0, library.configuration_of(0.3, 0.0), start_speed(library, 0.3))
    p = plan(library, wall, start, Goal(x=2.0), **BUDGET)
    assert p.status is PlanStatus.NO_PLAN and "no primitive sequence" in p.message
    assert p.steps == 0 and math.isnan(p.entry_interval[0])
    p = plan(library, Flat(), start, Goal(x=50.0), max_nodes=5, time_limit=None)
    assert p.status is PlanStatus.NODE_LIMIT and p.nodes_expanded == 5
    assert "max_nodes" in p.message


@pytest.mark.parametrize("kwargs,words", [
    (dict(planner="astar"), "planner must be one of"),
    (dict(cost="joules"), "cost must be one of"),
    (dict(goal=Goal()), "goal needs"),
    (dict(start=PlanStart(0.0, 999, 1.0)), "start.configuration"),
    (dict(start=PlanStart(0.0, 0, -1.0)), "start.z"),
    (dict(start=PlanStart(float("nan"), 0, 1.0)), "start.x"),
    (dict(max_nodes=0), "max_nodes"),
    (dict(time_limit=0.0), "time_limit"),
    (dict(time_limit=math.inf), "time_limit"),
    (dict(heuristic_weight=-1.0), "heuristic_weight"),
])
def test_bad_planning_input_raises(library, kwargs, words):
    args = dict(start=PlanStart(0.0, 0, 1.0), goal=Goal(x=1.0))
    args.update(kwargs)
    start, goal = args.pop("start"), args.pop("goal")
    with pytest.raises(ValueError, match=words):
        plan(library, Flat(), start, goal, **args)


@pytest.mark.parametrize("cost", ["time", "effort"])
def test_time_and_effort_costs_add_up(library, cost):
    start = PlanStart(0.0, library.configuration_of(0.3, 0.0), start_speed(library, 0.3))
    p = plan(library, Flat(), start, Goal(x=2.0), planner="best_first_energy", cost=cost,
             **BUDGET)
    assert p.ok
    f = library.step_time if cost == "time" else library.effort
    assert p.cost == pytest.approx(sum(f(int(k), z) for k, z in zip(p.primitives, p.z_plus,
                                                                    strict=True)))


def reference_best_first(library, terrain, start, goal, planner, weight=2.0, resolution=0.01):
    """The best-first search as first written, to hold the planner to: every child a
    node pushed on one heap, each child's heuristic, terrain ahead and viability looked
    up on its own. Returns the primitives of the plan and the nodes expanded."""
    from gaitcore.planning.search import _Search, _terrain_viability

    lib = library
    search = _Search(lib, terrain, RULES, "steps", goal)
    vmap = viable = None
    if planner == "best_first_viability":
        vmap = _terrain_viability(search, start, math.inf)
        viable = viable_speeds(lib)
        if not vmap.contains(start.x, start.configuration, start.z):
            return None, 0  # proved: no plan
    nodes = [(-1, -1, start.x, float(terrain.height(start.x)), start.configuration, start.z,
              0.0, 0)]
    heap, counter, expanded = [(0.0, 0, 0)], 0, 0
    best = {(round(start.x * 1e4), start.configuration, round(math.log(start.z) / resolution)):
            0.0}
    while heap:
        _, _, n = heapq.heappop(heap)
        _, _, x, h, c, z, g, depth = nodes[n]
        if search.reached(x, depth):
            ks = []
            while n > 0:
                ks.append(nodes[n][1])
                n = nodes[n][0]
            return ks[::-1], expanded
        expanded += 1
        i = None if vmap is None else vmap.index(x)
        if i is not None and vmap.moves[i] is not None:
            moves = vmap.moves[i]
            ks = moves[(lib.start[moves] == c) & (lib.z_lo[moves] <= z) & (z <= lib.z_hi[moves])]
        else:
            ks = lib.feasible_from(c, z)
            e = lib.end[ks]
            ks = ks[search.footholds.valid(ks, x, h, x + search.lengths[e], h + search.heights[e])]
        ends = lib.end[ks]
        xs, hs = x + search.lengths[ends], h + search.heights[ends]
        zm = lib.gamma_f[ks] * z + lib.psi_f[ks]
        zs = lib.delta[ends] ** 2 * zm
        keep = np.ones(ks.size, dtype=bool)
        steps_left = np.full(ks.size, np.inf)
        if goal.x is not None:
            steps_left = np.ceil(np.maximum(0.0, goal.x - xs) / search.l_max - 1e-9)
        if goal.steps is not None:
            steps_left = np.minimum(steps_left, max(0, goal.steps - depth - 1))
        left = steps_left * search.step_cost
        if planner == "best_first":
            hh = np.zeros(ks.size)
        elif planner == "best_first_energy":
            e_now = lib.kinetic_f[ks] * zm + lib.potential_f[ks] + search.weight * h
            e_nom = search.e_nominal + search.weight * h
            hh = left + search.step_cost * np.abs(e_now - e_nom) / search.k_scale
        else:
            lo, hi = viable[ends, 0], viable[ends, 1]
            width = np.where(np.isfinite(hi - lo) & (hi > lo), hi - lo, 1.0)
            margin = np.clip(np.minimum(zs - lo, hi - zs) / width, 0.0, 0.5)
            climb = np.max(terrain.height(xs[:, None] + search.ahead[None, :]), axis=1) - hs
            short = np.maximum(0.0, search.weight * climb - lib.kinetic_f[ks] * zm)
            hh = left + search.step_cost * ((1.0 - 2.0 * margin) + short / search.k_scale)
            keep = vmap.contains(xs, ends, zs)
        for j in np.flatnonzero(keep):
            key = (round(xs[j] * 1e4), int(ends[j]), round(math.log(zs[j]) / resolution))
            if best.get(key, math.inf) <= g + 1.0:
                continue
            best[key] = g + 1.0
            nodes.append((n, int(ks[j]), float(xs[j]), float(hs[j]), int(ends[j]),
                          float(zs[j]), g + 1.0, depth + 1))
            counter += 1
            heapq.heappush(heap, (float(g + 1.0 + weight * hh[j]),
                                  -(depth + 1) * 1_000_000 + counter, len(nodes) - 1))
    return None, expanded


@pytest.mark.parametrize("planner", [p for p in PLANNERS if p != "greedy"])
@pytest.mark.parametrize("seed", [0, 1, 2, 3])
def test_best_first_plans_are_those_of_the_search_as_first_written(library, planner, seed):
    """Batches of sorted children, the map's moves by configuration and the terrain
    looked up per distinct foothold change how the search runs, not what it finds: the
    same primitives and the same number of expansions as one heap of every child,
    each child's heuristic computed on its own (equal floats, so exact equality). Plain
    best-first, without a heuristic, is held to a short goal: it expands thousands."""
    terrain = random_blocks(seed=seed, length=6.0, height_change=(-0.025, 0.025),
                            height_step=0.025, max_height=0.05)
    start = PlanStart(-0.9, library.configuration_of(0.3, 0.0), start_speed(library, 0.3))
    goals = (Goal(steps=5),) if planner == "best_first" else (Goal(x=3.0), Goal(steps=10))
    for goal in goals:
        p = plan(library, terrain, start, goal, planner=planner, **BUDGET)
        ks, expanded = reference_best_first(library, terrain, start, goal, planner)
        assert p.ok == (ks is not None), p.message
        assert p.nodes_expanded == expanded
        if p.ok:
            assert p.primitives.tolist() == ks
            check_plan(library, terrain, start, p)
