"""Footstep planning with motion primitives over uneven terrain [MU13; docs/theory.md §11].

A search node is a walker that has just landed: stance foot at ``x``, feet in library
configuration ``a``, entry speed ``Z⁺`` of the next step. Its children are the primitives
``(a → c)`` whose admissible interval contains ``Z⁺`` (a stabbing query), whose foothold
``x + L_c`` is landable with a margin from every edge and at the right height, and whose
swing foot clears the terrain. The child's speed is ``δ_c² (Γ Z⁺ + Ψ)``: no ODE is
integrated while planning.

Planners, selected by name (:data:`PLANNERS`), all return a :class:`Plan`:

- ``"greedy"`` — [MU13]'s depth-first search: take the child that makes the most
  progress, back-track from dead ends.
- ``"best_first"`` — best-first on the cost so far, no heuristic.
- ``"best_first_energy"`` — adds the simple energy heuristic: the steps still needed,
  plus how far the walker's energy is from the library's nominal gait at that height.
- ``"best_first_viability"`` — the improved heuristic: prunes every node whose speed
  lies outside its viable set on this terrain (:mod:`gaitcore.planning.viability`, the
  backward recursion over every sequence the terrain allows), prefers speeds in the
  middle of the library's viable speeds, and charges for the energy the terrain ahead
  will demand. An empty viable set at the start proves that no plan exists.

All four are described in docs/theory.md §11.4.

Cost (``cost=``): ``"steps"`` (1 a step), ``"time"`` (the step time ``T(Z⁺)``) or
``"effort"`` (``∫u² dt`` along the step). Best-first search merges nodes that land on
the same spot in the same configuration at speeds within ``z_resolution`` (relative).
"""

from __future__ import annotations

import enum
import heapq
import math
import time
from dataclasses import dataclass

import numpy as np

from gaitcore.planning.footholds import FootholdRules, Footholds
from gaitcore.planning.intervals import sequence_interval
from gaitcore.planning.library import PrimitiveLibrary
from gaitcore.planning.viability import ViabilityMap, viability_map
from gaitcore.terrain.profiles import Terrain

PLANNERS = ("greedy", "best_first", "best_first_energy", "best_first_viability")
COSTS = ("steps", "time", "effort")
MAX_NODES = 1_000_000


class PlanStatus(enum.StrEnum):
    SUCCESS = "success"
    NO_PLAN = "no_plan"          # the search space is exhausted
    NODE_LIMIT = "node_limit"
    TIME_LIMIT = "time_limit"


@dataclass(frozen=True)
class PlanStart:
    """Where planning starts: stance foot at world ``x`` [m], feet in library
    configuration ``configuration``, entry speed ``z`` = θ̇⁺² [rad²/s²] of the next step."""

    x: float
    configuration: int
    z: float


@dataclass(frozen=True)
class Goal:
    """Stop when the stance foot reaches ``x`` [m] or after ``steps`` steps (either may be
    None, not both)."""

    x: float | None = None
    steps: int | None = None


@dataclass(frozen=True, eq=False)
class Plan:
    """A primitive sequence and what the closed form predicts for it.

    ``footholds[0]`` is the starting stance foot, ``footholds[k+1]`` where step ``k``
    lands. ``z_plus[k]`` is the entry ``θ̇²`` of step ``k``, ``z_minus[k]`` the ``θ̇²``
    just before its impact; ``energy[k]`` the total energy then [J] (potential from
    y = 0). ``entry_interval`` is the exact interval of first-step entry speeds from
    which the whole sequence stays feasible (backward recursion).
    """

    status: PlanStatus
    message: str
    planner: str
    cost_kind: str
    primitives: np.ndarray
    footholds: np.ndarray
    z_plus: np.ndarray
    z_minus: np.ndarray
    energy: np.ndarray
    step_times: np.ndarray
    cost: float
    nodes_expanded: int
    wall_time: float
    entry_interval: tuple[float, float]

    @property
    def ok(self) -> bool:
        return self.status is PlanStatus.SUCCESS

    @property
    def total_time(self) -> float:
        return float(self.step_times.sum())

    @property
    def steps(self) -> int:
        return int(self.primitives.size)


class _Search:
    """Shared machinery: children of a node, costs, heuristics."""

    def __init__(self, library: PrimitiveLibrary, terrain: Terrain, rules: FootholdRules,
                 cost: str, goal: Goal):
        self.lib, self.terrain, self.rules, self.cost_kind, self.goal = (
            library, terrain, rules, cost, goal)
        self.lengths = library.configurations[:, 0]
        self.heights = library.configurations[:, 1]
        self.footholds = Footholds(library, terrain, rules)
        m = library.model
        self.weight = m.total_mass * m.gravity
        self.l_max = float(self.lengths.max())
        self.ahead = np.linspace(0.0, 2.0 * self.l_max, 9)  # the terrain looked ahead at
        self.step_cost = 1.0 if cost == "steps" else self._typical_cost()
        self.proof: str | None = None  # why no plan can exist, when that is proved
        self._nominal()

    # -- expansion ---------------------------------------------------------------------
    def children(self, x: float, h: float, config: int, z: float,
                 vmap: ViabilityMap | None = None):
        """Feasible primitives from a node: ``(k, x', h', z⁺', z⁻)`` arrays. With a
        viability map the foothold checks were done when it was built: its moves from
        ``x`` are cut to the configuration and the speed."""
        lib = self.lib
        i = None if vmap is None else vmap.index(x)
        moves = None if vmap is None or i is None else vmap.moves[i]
        if moves is not None:
            ks = moves[(lib.start[moves] == config) & (lib.z_lo[moves] <= z)
                       & (z <= lib.z_hi[moves])]
            if ks.size == 0:
                return None
            ends = lib.end[ks]
            x_new, h_new = x + self.lengths[ends], h + self.heights[ends]
        else:
            ks = lib.feasible_from(config, z)
            if ks.size == 0:
                return None
            ends = lib.end[ks]
            x_new = x + self.lengths[ends]
            h_new = h + self.heights[ends]
            ok = self.footholds.valid(ks, x, h, x_new, h_new)
            if not ok.any():
                return None
            ks, ends, x_new, h_new = ks[ok], ends[ok], x_new[ok], h_new[ok]
        step = lib.step_map(ks)
        return ks, x_new, h_new, step(z), step.pre_impact(z)

    # -- costs and heuristics ----------------------------------------------------------
    def step_costs(self, ks: np.ndarray, z: float) -> np.ndarray:
        if self.cost_kind == "steps":
            return np.ones(ks.size)
        f = self.lib.step_time if self.cost_kind == "time" else self.lib.effort
        return np.array([f(int(k), z) for k in ks])

    def _typical_cost(self) -> float:
        lib = self.lib
        f = lib.step_time if self.cost_kind == "time" else lib.effort
        ok = np.flatnonzero(lib.feasible & np.isfinite(lib.z_hi))
        vals = [f(int(k), 0.5 * (lib.z_lo[k] + lib.z_hi[k])) for k in ok[:: max(1, ok.size // 50)]]
        vals = [v for v in vals if math.isfinite(v)]
        return float(np.median(vals)) if vals else 1.0

    def _nominal(self) -> None:
        """The flat periodic primitive whose fixed point sits best inside its interval:
        the energy the simple heuristic steers towards."""
        lib = self.lib
        if "nominal" in lib._cache:  # a property of the library alone
            self.e_nominal, self.k_scale = lib._cache["nominal"]
            return
        best, self.e_nominal, self.k_scale = -math.inf, 0.0, 1.0
        for c in np.flatnonzero(np.abs(self.heights) < 1e-12):
            for k in np.flatnonzero((lib.start == c) & (lib.end == c) & lib.feasible):
                step = lib.step_map(int(k))
                if step.multiplier() >= 1:
                    continue
                z_star = float(step.fixed_point())
                d2 = step.delta**2
                width = lib.z_hi[k] - lib.z_lo[k]
                margin = min(z_star - lib.z_lo[k], lib.z_hi[k] - z_star) / width
                if margin > best:
                    z_minus = z_star / d2
                    best = margin
                    self.e_nominal = lib.kinetic_f[k] * z_minus + lib.potential_f[k]
                    self.k_scale = max(1e-9, lib.kinetic_f[k] * z_minus)
        lib._cache["nominal"] = (self.e_nominal, self.k_scale)

    def energy(self, ks: np.ndarray, z_minus: np.ndarray, h: float) -> np.ndarray:
        lib = self.lib
        return lib.kinetic_f[ks] * z_minus + lib.potential_f[ks] + self.weight * h

    def remaining(self, x: np.ndarray, depth: int) -> np.ndarray:
        """Lower estimate of the steps still needed, times a typical step cost."""
        g = self.goal
        steps = np.full(np.shape(x), np.inf)
        if g.x is not None:
            steps = np.ceil(np.maximum(0.0, g.x - x) / self.l_max - 1e-9)
        if g.steps is not None:
            steps = np.minimum(steps, max(0, g.steps - depth))
        return steps * self.step_cost

    def reached(self, x: float, depth: int) -> bool:
        g = self.goal
        return (g.x is not None and x >= g.x - 1e-9) or (g.steps is not None and depth >= g.steps)


def viable_speeds(library: PrimitiveLibrary, iterations: int = 12) -> np.ndarray:
    """For every configuration, the hull ``[lo, hi]`` of entry speeds from which some
    continuation of ``iterations`` steps stays feasible on terrain that allows every
    primitive — a necessary condition on any terrain, shape ``(C, 2)``.

    Backward recursion: ``V_a = hull ∪_c ([Z_lo, Z_hi]_{ac} ∩ f_{ac}⁻¹(V_c))`` with
    ``f_{ac}`` the step map (:class:`~gaitcore.planning.intervals.StepMap`), increasing
    and affine.
    """
    lib = library
    n = len(lib.configurations)
    v = np.tile([0.0, math.inf], (n, 1))
    ok = np.flatnonzero(lib.feasible)
    for _ in range(iterations):
        new = np.tile([math.inf, -math.inf], (n, 1))
        for k in ok:
            a, c = lib.start[k], lib.end[k]
            step = lib.step_map(int(k))
            lo = max(lib.z_lo[k], step.preimage(v[c, 0]))
            hi = lib.z_hi[k]
            if math.isfinite(v[c, 1]):
                hi = min(hi, step.preimage(v[c, 1]))
            if lo <= hi:
                new[a] = [min(new[a, 0], lo), max(new[a, 1], hi)]
        if np.array_equal(new, v):
            break
        v = new
    return v


# -- the planners ------------------------------------------------------------------------
@dataclass
class _Tree:
    """Search nodes in flat lists (index = node id); node 0 is the start."""

    parent: list[int]
    prim: list[int]
    x: list[float]
    h: list[float]
    config: list[int]
    z: list[float]
    z_minus: list[float]
    g: list[float]
    depth: list[int]

    def add(self, parent: int, prim: int, x: float, h: float, config: int, z: float,
            z_minus: float, g: float, depth: int) -> int:
        self.parent.append(parent)
        self.prim.append(prim)
        self.x.append(x)
        self.h.append(h)
        self.config.append(config)
        self.z.append(z)
        self.z_minus.append(z_minus)
        self.g.append(g)
        self.depth.append(depth)
        return len(self.parent) - 1


def plan(library: PrimitiveLibrary, terrain: Terrain, start: PlanStart, goal: Goal, *,
         planner: str = "greedy", cost: str = "steps", rules: FootholdRules = FootholdRules(),
         max_nodes: int = 200_000, time_limit: float | None = 5.0, z_resolution: float = 0.01,
         heuristic_weight: float = 2.0) -> Plan:
    """Plan footsteps from ``start`` to ``goal`` over ``terrain``.

    Args:
        library: the primitive library (its model is the walker).
        terrain: the ground; footholds must match the library's height changes.
        start: stance foot, configuration and entry speed.
        goal: an x to reach and/or a number of steps.
        planner: one of :data:`PLANNERS`. cost: one of :data:`COSTS`.
        rules: foothold validity.
        max_nodes: expansions at most, 1 … 1 000 000: the deterministic budget.
        time_limit: wall seconds, (0, 600], or None for no wall-clock limit (the result
            then depends on the inputs alone, as tests need).
        z_resolution: relative speed difference below which best-first search merges
            nodes at the same spot and configuration.
        heuristic_weight: ``w`` in ``f = g + w h`` for the heuristic planners (1 is A*;
            larger trades optimality for speed).
    """
    _check(library, start, goal, planner, cost, max_nodes, time_limit, z_resolution)
    if not (math.isfinite(heuristic_weight) and 0 < heuristic_weight <= 100):
        raise ValueError(f"heuristic_weight must lie in (0, 100], got {heuristic_weight!r}")
    t0 = time.perf_counter()
    search = _Search(library, terrain, rules, cost, goal)
    tree = _Tree([], [], [], [], [], [], [], [], [])
    tree.add(-1, -1, start.x, float(terrain.height(np.asarray(start.x))), start.configuration,
             start.z, math.nan, 0.0, 0)
    run = _greedy if planner == "greedy" else _best_first
    deadline = math.inf if time_limit is None else t0 + time_limit
    found, expanded, why = run(search, tree, planner, max_nodes, deadline, z_resolution,
                               heuristic_weight)
    return _result(search, tree, found, expanded, why, planner, time.perf_counter() - t0)


def _check(library, start, goal, planner, cost, max_nodes, time_limit, z_resolution) -> None:
    if planner not in PLANNERS:
        raise ValueError(f"planner must be one of {PLANNERS}, got {planner!r}")
    if cost not in COSTS:
        raise ValueError(f"cost must be one of {COSTS}, got {cost!r}")
    if goal.x is None and goal.steps is None:
        raise ValueError("goal needs an x to reach or a number of steps")
    if goal.x is not None and not math.isfinite(goal.x):
        raise ValueError(f"goal.x must be finite, got {goal.x!r}")
    if goal.steps is not None and not (isinstance(goal.steps, int) and 1 <= goal.steps <= 10_000):
        raise ValueError(f"goal.steps must be an integer in [1, 10000], got {goal.steps!r}")
    if not (isinstance(start.configuration, (int, np.integer))
            and 0 <= start.configuration < len(library.configurations)):
        raise ValueError(f"start.configuration must be an index in [0, "
                         f"{len(library.configurations) - 1}], got {start.configuration!r}")
    if not (math.isfinite(start.z) and start.z > 0):
        raise ValueError(f"start.z (entry θ̇²) must be a finite number > 0, got {start.z!r}")
    if not math.isfinite(start.x):
        raise ValueError(f"start.x must be finite, got {start.x!r}")
    if not (isinstance(max_nodes, int) and 1 <= max_nodes <= MAX_NODES):
        raise ValueError(f"max_nodes must be an integer in [1, {MAX_NODES}], got {max_nodes!r}")
    if time_limit is not None and not (math.isfinite(time_limit) and 0 < time_limit <= 600):
        raise ValueError(f"time_limit must lie in (0, 600] s or be None, got {time_limit!r}")
    if not (math.isfinite(z_resolution) and 0 < z_resolution <= 1):
        raise ValueError(f"z_resolution must lie in (0, 1], got {z_resolution!r}")


def _key(x: float, config: int, z: float, z_resolution: float) -> tuple[int, int, int]:
    return round(x * 1e4), int(config), round(math.log(z) / z_resolution)


def _stop(search: _Search, tree: _Tree, i: int, expanded: int, max_nodes: int,
          deadline: float) -> PlanStatus | None:
    """Why the search ends at node ``i`` (goal reached, a limit hit), or None to go on."""
    if search.reached(tree.x[i], tree.depth[i]):
        return PlanStatus.SUCCESS
    if expanded >= max_nodes:
        return PlanStatus.NODE_LIMIT
    if expanded % 64 == 0 and time.perf_counter() > deadline:
        return PlanStatus.TIME_LIMIT
    return None


def _terrain_viability(search: _Search, start: PlanStart, deadline: float) -> ViabilityMap:
    """The viable sets for this terrain and goal.

    With a goal x alone the map is exact. A step goal has no single x, so two bounds:
    the x that many steps reach at the longest (``x₀ + n L_max``; a walker that gets
    there has taken them all, from any node on the way, so this map is sufficient and a
    search inside it meets no dead end), used when the start is viable in it; else the x
    they reach at the shortest (``x₀ + n L_min``, necessary: every plan passes it), which
    still proves that no plan exists when the start is not viable in it either."""
    g = search.goal
    goal_x = math.inf if g.x is None else g.x
    if g.steps is None:
        return _cached_map(search, start, goal_x, deadline)
    lengths = search.lengths
    sufficient = _cached_map(search, start, min(goal_x, start.x + g.steps * lengths.max()),
                             deadline)
    if sufficient.contains(start.x, start.configuration, start.z):
        return sufficient
    return _cached_map(search, start, min(goal_x, start.x + g.steps * lengths.min()), deadline)


def _cached_map(search: _Search, start: PlanStart, target: float, deadline: float
                ) -> ViabilityMap:
    """A viability map, reused across the replans of one walk (same library, terrain
    object, rules and target, start on the same lattice); the last two are kept."""
    lib = search.lib
    kept = lib._cache.setdefault("terrain_viability", [])
    for terrain, rules, vmap in kept:
        if (terrain is search.terrain and rules == search.rules and vmap.target == target
                and vmap.index(start.x) is not None):
            return vmap
    vmap = viability_map(lib, search.terrain, start.x, target, search.rules,
                         deadline=deadline)
    kept.append((search.terrain, search.rules, vmap))
    del kept[:-2]
    return vmap


def _greedy(search: _Search, tree: _Tree, planner: str, max_nodes: int, deadline: float,
            z_resolution: float, weight: float) -> tuple[int | None, int, PlanStatus]:
    """[MU13]'s depth-first search: most progress first, back-track from dead ends."""
    stack, seen, expanded = [0], set(), 0
    while stack:
        i = stack.pop()
        stop = _stop(search, tree, i, expanded, max_nodes, deadline)
        if stop is not None:
            return (i if stop is PlanStatus.SUCCESS else None), expanded, stop
        expanded += 1
        ch = search.children(tree.x[i], tree.h[i], tree.config[i], tree.z[i])
        if ch is None:
            continue
        ks, xs, hs, zs, zm = ch
        costs = search.step_costs(ks, tree.z[i])
        for j in np.lexsort((zs, xs)):  # pushed last = popped first: the longest step
            key = _key(xs[j], search.lib.end[ks[j]], zs[j], z_resolution)
            if key in seen:
                continue
            seen.add(key)
            stack.append(tree.add(i, int(ks[j]), float(xs[j]), float(hs[j]),
                                  int(search.lib.end[ks[j]]), float(zs[j]), float(zm[j]),
                                  tree.g[i] + float(costs[j]), tree.depth[i] + 1))
    return None, expanded, PlanStatus.NO_PLAN


def _best_first(search: _Search, tree: _Tree, planner: str, max_nodes: int, deadline: float,
                z_resolution: float, weight: float) -> tuple[int | None, int, PlanStatus]:
    """Best-first on ``f = g + h`` with ``h`` chosen by ``planner``."""
    lib = search.lib
    viable = lib._cache.setdefault("viable", None)
    vmap = None
    if planner == "best_first_viability":
        if viable is None:
            viable = lib._cache["viable"] = viable_speeds(lib)
        try:
            vmap = _terrain_viability(search, PlanStart(tree.x[0], tree.config[0], tree.z[0]),
                                      deadline)
        except TimeoutError:
            return None, 0, PlanStatus.TIME_LIMIT
        if not vmap.contains(tree.x[0], tree.config[0], tree.z[0]):
            v = vmap.intervals(tree.x[0], tree.config[0])
            where = ("no entry speed" if v.size == 0 else "only entry speeds in " + ", ".join(
                f"[{lo:.4g}, {hi:.4g}]" for lo, hi in v))
            search.proof = (f"no plan exists in this library: on this terrain {where} "
                            f"lead from the start to the goal, not z = {tree.z[0]:.4g} "
                            f"(terrain-aware backward recursion)")
            return None, 0, PlanStatus.NO_PLAN
    heap = [(0.0, 0, 0)]
    best_g = {_key(tree.x[0], tree.config[0], tree.z[0], z_resolution): 0.0}
    expanded, counter = 0, 0
    while heap:
        _, _, i = heapq.heappop(heap)
        stop = _stop(search, tree, i, expanded, max_nodes, deadline)
        if stop is not None:
            return (i if stop is PlanStatus.SUCCESS else None), expanded, stop
        expanded += 1
        ch = search.children(tree.x[i], tree.h[i], tree.config[i], tree.z[i], vmap)
        if ch is None:
            continue
        ks, xs, hs, zs, zm = ch
        ends = lib.end[ks]
        g = tree.g[i] + search.step_costs(ks, tree.z[i])
        depth = tree.depth[i] + 1
        keep = np.ones(ks.size, dtype=bool)
        if planner == "best_first":
            h = np.zeros(ks.size)
        elif planner == "best_first_energy":
            # Energy just before landing, against the nominal gait's at the same height.
            e_nom = search.e_nominal + search.weight * tree.h[i]
            h = search.remaining(xs, depth) + search.step_cost * np.abs(
                search.energy(ks, zm, tree.h[i]) - e_nom) / search.k_scale
        else:
            # The terrain's viable sets replace the library's hull as the pruning rule:
            # they are exact up to the goal, where the hull would still ask for a future.
            assert vmap is not None and viable is not None  # set above for this planner
            h, _ = _viability(search, viable, ks, xs, hs, zs, zm, depth)
            keep = vmap.contains(xs, ends, zs)
        for j in np.flatnonzero(keep):
            key = _key(xs[j], ends[j], zs[j], z_resolution)
            if best_g.get(key, math.inf) <= g[j]:
                continue
            best_g[key] = float(g[j])
            n = tree.add(i, int(ks[j]), float(xs[j]), float(hs[j]), int(ends[j]),
                         float(zs[j]), float(zm[j]), float(g[j]), depth)
            counter += 1
            heapq.heappush(heap, (float(g[j] + weight * h[j]), -depth * 1_000_000 + counter, n))
    return None, expanded, PlanStatus.NO_PLAN


def _viability(search: _Search, viable: np.ndarray, ks, xs, hs, zs, zm, depth
               ) -> tuple[np.ndarray, np.ndarray]:
    """The improved heuristic: prune speeds outside the configuration's viable hull,
    prefer the middle of it, and charge for energy the terrain ahead will demand."""
    lib = search.lib
    lo, hi = viable[lib.end[ks], 0], viable[lib.end[ks], 1]
    keep = (zs >= lo) & (zs <= hi)
    width = np.where(np.isfinite(hi - lo) & (hi > lo), hi - lo, 1.0)
    margin = np.clip(np.minimum(zs - lo, hi - zs) / width, 0.0, 0.5)
    ahead = search.ahead
    climb = np.max(search.terrain.height(xs[:, None] + ahead[None, :]), axis=1) - hs
    kinetic = lib.kinetic_f[ks] * zm
    short = np.maximum(0.0, search.weight * climb - kinetic) / search.k_scale
    h = search.remaining(xs, depth) + search.step_cost * ((1.0 - 2.0 * margin) + short)
    return h, keep


def _result(search: _Search, tree: _Tree, found: int | None, expanded: int,
            why: PlanStatus, planner: str, wall: float) -> Plan:
    lib = search.lib
    path = []
    i = found if found is not None else 0
    while i > 0:
        path.append(i)
        i = tree.parent[i]
    path.reverse()
    ks = np.array([tree.prim[i] for i in path], dtype=int)
    entry = np.array([tree.z[tree.parent[i]] for i in path])
    feet = np.array([[tree.x[0], tree.h[0]]] + [[tree.x[i], tree.h[i]] for i in path])
    zm = np.array([tree.z_minus[i] for i in path])
    energy = (lib.kinetic_f[ks] * zm + lib.potential_f[ks]
              + search.weight * feet[:-1, 1]) if ks.size else np.empty(0)
    times = np.array([lib.step_time(int(k), float(z)) for k, z in zip(ks, entry, strict=True)])
    maps = [lib.step_map(int(k)) for k in ks]
    interval = sequence_interval(maps) if maps else (math.nan, math.nan)
    messages = {
        PlanStatus.SUCCESS: f"planned {ks.size} steps to x = {feet[-1, 0]:.3f} m",
        PlanStatus.NO_PLAN: "no primitive sequence reaches the goal from this start: every "
                            "branch ends where no primitive is feasible or no foothold valid",
        PlanStatus.NODE_LIMIT: f"gave up after expanding {expanded} nodes (max_nodes)",
        PlanStatus.TIME_LIMIT: f"gave up after {wall:.3f} s (time_limit)",
    }
    message = search.proof if search.proof is not None else messages[why]
    return Plan(status=why, message=message, planner=planner, cost_kind=search.cost_kind,
                primitives=ks, footholds=feet, z_plus=entry, z_minus=zm, energy=energy,
                step_times=times, cost=float(tree.g[path[-1]]) if path else 0.0,
                nodes_expanded=expanded, wall_time=wall, entry_interval=interval)
