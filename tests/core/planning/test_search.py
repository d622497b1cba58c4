"""Planners: every plan is feasible by an independent check, and the closed form behaves."""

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
