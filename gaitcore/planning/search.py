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
from gaitcore.planning.viability import MAX_INTERVALS, ViabilityMap, in_sets, viability_map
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
        # The distinct step lengths, and each configuration's among them.
        self.spot_lengths, self.spot_of = np.unique(self.lengths, return_inverse=True)
        self.step_cost = 1.0 if cost == "steps" else self._typical_cost()
        self.proof: str | None = None  # why no plan can exist, when that is proved
        self._nominal()

    # -- expansion ---------------------------------------------------------------------
    def children(self, x: float, h: float, config: int, z: float):
        """Feasible primitives from a node, foothold and swing checked: ``(k, x', h', z⁺',
        z⁻)`` arrays, ``k`` ascending, or None."""
        lib = self.lib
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

    def map_moves(self, vmap: ViabilityMap, i: int, config: int) -> np.ndarray:
        """The map's moves from its foothold ``i`` that start in ``config`` (the foothold
        checks were done when the map was built) and what expanding a node needs of
        them, one column per move: rows ``k``, end configuration, spot (an index into
        :attr:`spot_lengths`), ``Z_lo``, ``Z_hi``, the rows of :meth:`columns`, whether
        the landing is at the target, and the lows, then the highs, of the viable set of
        the lattice foothold it lands on (the one the recursion used; ``MAX_INTERVALS``
        rows each). Kept in the map's memo: the replans of one walk expand the same
        footholds again."""
        key = ("moves", i, int(config))
        got = vmap.memo.get(key)
        if got is None:
            lib = self.lib
            moves = vmap.moves[i]
            assert moves is not None  # the caller expands only footholds before the target
            ks = moves[lib.start[moves] == config]
            ends = lib.end[ks]
            spot = self.spot_of[ends]
            j, on, beyond = vmap.lookup(vmap.positions[i] + self.spot_lengths)
            assert on[spot].all()  # the recursion kept only moves that land on the lattice
            landing = vmap.sets[j[spot], ends]                    # (k, M, 2)
            got = np.vstack([ks, ends, spot, lib.z_lo[ks], lib.z_hi[ks],
                             self.columns()[:, ks], beyond[spot], landing[:, :, 0].T,
                             landing[:, :, 1].T])
            if len(vmap.memo) >= _MEMO_SIZE:
                vmap.memo.clear()
            vmap.memo[key] = got
        return got

    def columns(self) -> np.ndarray:
        """Per primitive, rows: step length and height change of its end configuration,
        ``Γ_f``, ``Ψ_f``, ``δ²`` into the end configuration, the kinetic-energy factor,
        and the end configuration's viable hull ``lo, hi`` and its width (1 where it is
        empty or unbounded). A property of the library alone, gathered once."""
        lib = self.lib
        if "columns" not in lib._cache:
            viable = _library_viable(lib)
            lo, hi = viable[lib.end, 0], viable[lib.end, 1]
            width = np.where(np.isfinite(hi - lo) & (hi > lo), hi - lo, 1.0)
            lib._cache["columns"] = np.array([
                self.lengths[lib.end], self.heights[lib.end], lib.gamma_f, lib.psi_f,
                lib.delta[lib.end] ** 2, lib.kinetic_f, lo, hi, width])
        return lib._cache["columns"]

    def highest_ahead(self, x: np.ndarray) -> np.ndarray:
        """The highest ground over :attr:`ahead` from each foothold ``x``."""
        return np.max(self.terrain.height(x[:, None] + self.ahead[None, :]), axis=1)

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

    def remaining(self, x: np.ndarray, depth: int) -> np.ndarray | float:
        """Lower estimate of the steps still needed, times a typical step cost (one
        number for all ``x`` when the goal is a number of steps alone)."""
        g = self.goal
        if g.x is None:  # the same for every x
            assert g.steps is not None  # a goal has one or the other (checked in plan)
            return float(max(0, g.steps - depth)) * self.step_cost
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
    """Best-first on ``f = g + h`` with ``h`` chosen by ``planner``.

    The children of one expansion are kept as a batch sorted by their heap key, and the
    heap holds the head of each batch: popping a head pushes the next of its batch. The
    minimum of the heads is the minimum of all children, so nodes come out in the order
    a heap of every child would give them (the keys are distinct), and a tree node is
    made only for a child that is popped."""
    vmap = None
    if planner == "best_first_viability":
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
    heap: list[tuple[float, int, int, int, int]] = [(0.0, 0, 0, -1, 0)]
    batches: list[_Batch] = []
    best_g = {_key(tree.x[0], tree.config[0], tree.z[0], z_resolution): 0.0}
    expanded, counter = 0, 0
    while heap:
        _, _, _, b, p = heapq.heappop(heap)
        i = 0
        if b >= 0:
            batch = batches[b]
            if p + 1 < len(batch.f):
                heapq.heappush(heap, batch.head(b, p + 1))
            i = batch.node(tree, p)
        stop = _stop(search, tree, i, expanded, max_nodes, deadline)
        if stop is not None:
            return (i if stop is PlanStatus.SUCCESS else None), expanded, stop
        expanded += 1
        ch = _scored_children(search, tree, i, planner, vmap, weight)
        if ch is None:
            continue
        ends, xs, zs, g = ch[1], ch[2], ch[4], ch[6]
        kept = _new_best(best_g, xs, ends, zs, g, z_resolution)
        if not kept:
            continue
        batch = _Batch.of(i, tree.depth[i] + 1, counter, kept, ch)
        counter += len(kept)
        batches.append(batch)
        heapq.heappush(heap, batch.head(len(batches) - 1, 0))
    return None, expanded, PlanStatus.NO_PLAN


def _scored_children(search: _Search, tree: _Tree, i: int, planner: str,
                     vmap: ViabilityMap | None, weight: float):
    """The children of node ``i`` that the planner keeps, with their priorities:
    ``(k, end, x, h, z⁺, z⁻, g, f)`` arrays in ascending ``k``, or None."""
    lib = search.lib
    x, z, depth = tree.x[i], tree.z[i], tree.depth[i] + 1
    at = None if vmap is None else vmap.index(x)
    if at is not None and vmap is not None and vmap.moves[at] is not None:
        return _viable_children(search, tree, i, vmap, at, weight)
    ch = search.children(x, tree.h[i], tree.config[i], z)
    if ch is None:
        return None
    ks, xs, hs, zs, zm = ch
    ends = lib.end[ks]
    g = tree.g[i] + search.step_costs(ks, z)
    if planner == "best_first":
        h = np.zeros(ks.size)
    elif planner == "best_first_energy":
        # Energy just before landing, against the nominal gait's at the same height.
        e_nom = search.e_nominal + search.weight * tree.h[i]
        h = search.remaining(xs, depth) + search.step_cost * np.abs(
            search.energy(ks, zm, tree.h[i]) - e_nom) / search.k_scale
    else:
        # Off the map's lattice (or past its target): the same heuristic and pruning,
        # on children checked here.
        assert vmap is not None  # set by the caller for this planner
        top = search.highest_ahead(xs)
        _, _, _, _, _, kin, lo, hi, width = search.columns()[:, ks]
        h = _viability(search, lo, hi, width, kin, xs, hs, zs, zm, depth, top)
        keep = vmap.contains(xs, ends, zs)
        ks, ends, xs, hs, zs, zm, g, h = (v[keep] for v in (ks, ends, xs, hs, zs, zm, g, h))
    return ks, ends, xs, hs, zs, zm, g, g + weight * h


def _viable_children(search: _Search, tree: _Tree, i: int, vmap: ViabilityMap, at: int,
                     weight: float):
    """:func:`_scored_children` of the viability planner on the map's foothold ``at``:
    the map's moves cut to the speed. The terrain's viable sets replace the library's
    hull as the pruning rule: they are exact up to the goal, where the hull would still
    ask for a future."""
    x, h, z, depth = tree.x[i], tree.h[i], tree.z[i], tree.depth[i] + 1
    t = search.map_moves(vmap, at, tree.config[i])
    (ks, ends, spot, z_lo, z_hi, length, height, gamma, psi, d2, kin, lo, hi, width,
     beyond) = range(15)
    zm = t[gamma] * z + t[psi]    # the step map: StepMap.pre_impact, then δ²
    zs = t[d2] * zm
    # ViabilityMap.contains on the landings, whose lattice footholds are known.
    m = MAX_INTERVALS
    inside = in_sets(t[beyond + 1:beyond + 1 + m].T, t[beyond + 1 + m:].T, zs)
    keep = (inside | (t[beyond] > 0)) & (t[z_lo] <= z) & (z <= t[z_hi])
    if not keep.all():
        t, zm, zs = t[:, keep], zm[keep], zs[keep]
    if zs.size == 0:
        return None
    xs, hs = x + t[length], h + t[height]
    g = tree.g[i] + search.step_costs(t[ks], z)
    top = search.highest_ahead(x + search.spot_lengths)[t[spot].astype(np.intp)]
    f = g + weight * _viability(search, t[lo], t[hi], t[width], t[kin], xs, hs, zs, zm,
                                depth, top)
    return t[ks], t[ends], xs, hs, zs, zm, g, f


def _new_best(best_g: dict, xs: np.ndarray, ends: np.ndarray, zs: np.ndarray, g: np.ndarray,
              z_resolution: float) -> list[int]:
    """Indices of the children whose cost beats every earlier node merged with them
    (:func:`_key`), in order, recording their costs."""
    kept = []
    inf, log = math.inf, math.log
    for j, (x, c, z, cost) in enumerate(zip(xs.tolist(), ends.tolist(), zs.tolist(),
                                            g.tolist(), strict=True)):
        key = (round(x * 1e4), c, round(log(z) / z_resolution))  # _key, unrolled
        if best_g.get(key, inf) <= cost:
            continue
        best_g[key] = cost
        kept.append(j)
    return kept


@dataclass(frozen=True, eq=False)
class _Batch:
    """The children of one expansion that entered the open list, sorted by heap key
    ``(f, tie, counter)``; ``rows`` index the arrays of :func:`_scored_children`."""

    parent: int
    depth: int
    rows: list[int]
    f: list[float]
    tie: list[int]
    counter: list[int]
    children: tuple

    @classmethod
    def of(cls, parent: int, depth: int, counter: int, kept: list[int], children: tuple
           ) -> _Batch:
        f = children[7].tolist()
        order = sorted(range(len(kept)), key=lambda r: f[kept[r]])  # stable: ties in f
        count = [counter + 1 + r for r in order]   # the counters a push per child gives
        return cls(parent, depth, [kept[r] for r in order], [f[kept[r]] for r in order],
                   [c - depth * 1_000_000 for c in count], count, children)

    def head(self, batch: int, p: int) -> tuple[float, int, int, int, int]:
        return self.f[p], self.tie[p], self.counter[p], batch, p

    def node(self, tree: _Tree, p: int) -> int:
        ks, ends, xs, hs, zs, zm, g, _ = self.children
        r = self.rows[p]
        return tree.add(self.parent, int(ks[r]), float(xs[r]), float(hs[r]), int(ends[r]),
                        float(zs[r]), float(zm[r]), float(g[r]), self.depth)


def _viability(search: _Search, lo: np.ndarray, hi: np.ndarray, width: np.ndarray,
               kinetic_f: np.ndarray, xs: np.ndarray, hs: np.ndarray, zs: np.ndarray,
               zm: np.ndarray, depth: int, top: np.ndarray) -> np.ndarray:
    """The improved heuristic: prefer speeds in the middle of the end configuration's
    viable hull ``[lo, hi]`` (of ``width``), and charge for energy the terrain ahead
    will demand (``top``: the highest ground over :attr:`_Search.ahead` from each
    landing ``xs``)."""
    margin = np.minimum(np.maximum(np.minimum(zs - lo, hi - zs) / width, 0.0), 0.5)
    kinetic = kinetic_f * zm
    short = np.maximum(0.0, search.weight * (top - hs) - kinetic) / search.k_scale
    return search.remaining(xs, depth) + search.step_cost * ((1.0 - 2.0 * margin) + short)


def _library_viable(lib: PrimitiveLibrary) -> np.ndarray:
    """:func:`viable_speeds` of the library, computed once."""
    if lib._cache.get("viable") is None:
        lib._cache["viable"] = viable_speeds(lib)
    return lib._cache["viable"]


#: Entries a map's memo may hold; past it, it starts again empty.
_MEMO_SIZE = 200_000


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
    times = lib.step_times(ks, entry) if ks.size else np.empty(0)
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
