"""Receding-horizon execution: plan, walk one step in the full simulation, replan [MU13].

A plan is only a plan if the full hybrid simulation walks it (docs/theory.md §11.5). Each cycle
plans from the walker's measured state, walks the first primitive with the
constraint-enforcing controller (:class:`~gaitcore.vhc.controller.ConstraintController`)
through the impact map, measures where the foot landed and the speed after the impact,
and plans again. Optional disturbances: the simulated terrain's block heights differ from
the planner's by Gaussian noise, and every post-impact velocity is scaled by
``1 + N(0, σ)``.
"""

from __future__ import annotations

import dataclasses
import enum
import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from gaitcore.hybrid.impact import relabel
from gaitcore.hybrid.simulate import Simulation, WalkStatus, simulate
from gaitcore.model.compass import CompassGait
from gaitcore.model.walker import Walker
from gaitcore.planning.library import PrimitiveLibrary
from gaitcore.planning.search import FootholdRules, Goal, Plan, PlanStart, plan
from gaitcore.terrain.profiles import Blocks, SteppingStones, Terrain
from gaitcore.vhc.constraints import feet_configuration
from gaitcore.vhc.controller import ConstraintController
from gaitcore.vhc.hzd_controller import HZDController

MAX_EXECUTED_STEPS = 2_000
#: What every replanning is bounded by unless ``plan_options`` says otherwise: expanded
#: nodes (:func:`~gaitcore.planning.search.plan`'s ``max_nodes``, its default), never
#: the wall clock, so a run's outcome depends on its inputs alone, not on the machine's
#: speed or load.
PLAN_BUDGET: dict[str, object] = {"max_nodes": 200_000, "time_limit": None}


class ExecutionStatus(enum.StrEnum):
    SUCCESS = "success"
    PLANNING_FAILED = "planning_failed"   # no plan from the measured state
    WALK_FAILED = "walk_failed"           # the simulated walker did not complete a step
    STEP_LIMIT = "step_limit"


@dataclass(frozen=True)
class ExecutedStep:
    """One cycle: what the plan predicted for its first step and what the walker did."""

    index: int
    primitive: int
    predicted_theta_dot: float     # θ̇⁻ just before the impact, closed form [rad/s]
    simulated_theta_dot: float     # the same in the full simulation
    planned_foothold: np.ndarray   # (x, y) [m]
    foothold: np.ndarray           # where the foot landed
    plan_steps: int
    plan_nodes: int
    plan_wall_time: float

    @property
    def speed_error(self) -> float:
        """``|θ̇_sim − θ̇_pred| / θ̇_pred``."""
        return abs(self.simulated_theta_dot - self.predicted_theta_dot) / self.predicted_theta_dot


@dataclass(frozen=True, eq=False)
class Execution:
    """The outcome of :func:`execute`.

    ``simulation`` joins every walked step into one trajectory (samples, step records)
    for display; ``footholds`` are the footholds walked, from the start.
    """

    status: ExecutionStatus
    message: str
    steps: tuple[ExecutedStep, ...]
    simulation: Simulation
    footholds: np.ndarray
    terrain: Terrain

    @property
    def ok(self) -> bool:
        return self.status is ExecutionStatus.SUCCESS

    @property
    def max_speed_error(self) -> float:
        return max((s.speed_error for s in self.steps), default=0.0)


def start_state(library: PrimitiveLibrary, configuration: int, z: float
                ) -> tuple[np.ndarray, np.ndarray]:
    """The post-impact state of a walker that landed in ``configuration`` with
    ``θ̇⁺² = z``: on every successor's constraint, since they share start and slope."""
    ks = library.successors(configuration)
    feasible = ks[library.feasible[ks]]
    k = int(feasible[0] if feasible.size else ks[0])
    c = library.constraint(k)
    if library.outputs is not None:  # a general walker: the successors' common start
        return c.state(c.theta_plus, math.sqrt(z))
    q_before = feet_configuration(library.model, *library.configurations[configuration])
    q, _ = relabel(q_before, np.zeros(2))
    return q, c.tangent(c.theta0) * math.sqrt(z)


def _phase_rate(library: PrimitiveLibrary, dq: np.ndarray) -> float:
    """``θ̇``: ``q̇1`` of the compass gait, ``c q̇`` of a general walker's constraints."""
    return float(dq[0]) if library.phase is None else float(library.phase @ dq)


def perturbed(terrain: Terrain, sigma: float, rng: np.random.Generator) -> Terrain:
    """``terrain`` with every block or stone height moved by ``N(0, sigma)`` [m]."""
    if sigma == 0.0:
        return terrain
    if isinstance(terrain, Blocks):
        return Blocks(terrain.edges, terrain.heights + rng.normal(0.0, sigma, terrain.heights.size))
    if isinstance(terrain, SteppingStones):
        return SteppingStones(terrain.starts, terrain.ends,
                              terrain.heights + rng.normal(0.0, sigma, terrain.heights.size),
                              terrain.pit_depth)
    raise ValueError(f"terrain noise needs Blocks or SteppingStones, got {type(terrain).__name__}")


def execute(library: PrimitiveLibrary, terrain: Terrain, start: PlanStart, goal: Goal, *,
            planner: str = "greedy", cost: str = "steps", horizon: int | None = None,
            rules: FootholdRules = FootholdRules(), plan_options: dict | None = None,
            kp: float = 2500.0, kd: float = 100.0, rtol: float = 1e-10, atol: float = 1e-12,
            terrain_noise: float = 0.0, velocity_noise: float = 0.0, seed: int = 0,
            max_steps: int = 500, sample_dt: float | None = 0.01,
            progress: Callable[[int, float], None] | None = None,
            walker: CompassGait | Walker | None = None) -> Execution:
    """Walk from ``start`` to ``goal``, replanning after every step.

    Args:
        library, terrain, start, goal, planner, cost, rules: as for
            :func:`~gaitcore.planning.search.plan`; ``plan_options`` passes the rest on
            over :data:`PLAN_BUDGET` (a node budget and no wall-clock limit: give
            ``time_limit`` here to bound each replanning by wall seconds instead, which
            makes the outcome depend on the machine).
        horizon: plan this many steps ahead each cycle (None: all the way to the goal).
        kp, kd: the controller's gains on the constraint error.
        rtol, atol: simulation tolerances.
        terrain_noise: σ of the simulated block heights' error [m], ≥ 0.
        velocity_noise: σ of the relative error of each post-impact velocity, ≥ 0.
        seed: of the disturbances.
        max_steps: cycles at most, 1 … 2000.
        sample_dt: display sampling of the joined trajectory [s] (None: impacts only).
        progress: called as ``progress(steps_done, x)`` after every step.
        walker: the walker meant to walk (a CompassGait or Walker): a library made for
            another walker raises ValueError naming both.
    """
    if walker is not None:
        library.check_walker(walker)
    if not (isinstance(max_steps, int) and 1 <= max_steps <= MAX_EXECUTED_STEPS):
        raise ValueError(f"max_steps must be an integer in [1, {MAX_EXECUTED_STEPS}], "
                         f"got {max_steps!r}")
    for name, v in (("terrain_noise", terrain_noise), ("velocity_noise", velocity_noise)):
        if not (math.isfinite(v) and 0.0 <= v <= 1.0):
            raise ValueError(f"{name} must lie in [0, 1], got {v!r}")
    if horizon is not None and not (isinstance(horizon, int) and 1 <= horizon <= 10_000):
        raise ValueError(f"horizon must be an integer in [1, 10000] or None, got {horizon!r}")
    rng = np.random.default_rng(seed)
    world = perturbed(terrain, terrain_noise, rng)
    q, dq = start_state(library, start.configuration, start.z)
    x, config, z = start.x, start.configuration, start.z
    walked: list[ExecutedStep] = []
    sims: list[Simulation] = []
    status, message = ExecutionStatus.STEP_LIMIT, f"stopped after {max_steps} steps"
    options = PLAN_BUDGET | (plan_options or {})
    for k in range(max_steps):
        if _reached(goal, x, k):
            status, message = ExecutionStatus.SUCCESS, f"walked {k} steps to x = {x:.3f} m"
            break
        ahead = goal if horizon is None else Goal(x=goal.x, steps=horizon if goal.steps is None
                                                  else min(horizon, goal.steps - k))
        p = plan(library, terrain, PlanStart(x, config, z), ahead, planner=planner, cost=cost,
                 rules=rules, **options)
        if not p.ok:
            status = ExecutionStatus.PLANNING_FAILED
            message = f"step {k} at x = {x:.3f} m: {p.message}"
            break
        sim = _walk(library, world, p, q, dq, x, kp, kd, rtol, atol, sample_dt)
        sims.append(sim)
        if sim.status is not WalkStatus.STEPS_DONE:
            status = ExecutionStatus.WALK_FAILED
            message = f"step {k} at x = {x:.3f} m: the simulated walker failed: {sim.message}"
            break
        rec = sim.steps[0]
        walked.append(ExecutedStep(
            index=k, primitive=int(p.primitives[0]),
            predicted_theta_dot=math.sqrt(p.z_minus[0]),
            simulated_theta_dot=_phase_rate(library, rec.dq_pre),
            planned_foothold=p.footholds[1], foothold=rec.foothold, plan_steps=p.steps,
            plan_nodes=p.nodes_expanded, plan_wall_time=p.wall_time))
        q, dq = rec.q_post, rec.dq_post * (1.0 + rng.normal(0.0, velocity_noise))
        x = float(rec.foothold[0])
        config = _nearest(library, rec.step_dx, rec.step_dy)
        z = _phase_rate(library, dq) ** 2
        if progress is not None:
            progress(k + 1, x)
    first = [start.x, float(world.height(np.asarray(start.x)))]
    feet = np.array([first] + [list(s.foothold) for s in walked], dtype=float)
    return Execution(status=status, message=message, steps=tuple(walked),
                     simulation=_join(sims, status, message, q, dq), footholds=feet,
                     terrain=world)


def _reached(goal: Goal, x: float, k: int) -> bool:
    return (goal.x is not None and x >= goal.x - 1e-9) or (goal.steps is not None
                                                             and k >= goal.steps)


def _walk(library: PrimitiveLibrary, world: Terrain, p: Plan, q: np.ndarray, dq: np.ndarray,
          x: float, kp: float, kd: float, rtol: float, atol: float,
          sample_dt: float | None) -> Simulation:
    constraint = library.constraint(int(p.primitives[0]))
    controller: ConstraintController | HZDController
    if library.outputs is None:
        controller = ConstraintController(library.model, constraint, kp=kp, kd=kd)
    else:
        controller = HZDController(library.model, constraint, kp=kp, kd=kd)
    return simulate(library.model, q, dq, terrain=world, controller=controller, steps=1,
                    stance_foot_x=x, rtol=rtol, atol=atol, sample_dt=sample_dt)


def _nearest(library: PrimitiveLibrary, dx: float, dy: float) -> int:
    """The library configuration closest to the measured foot displacement (exact when the
    terrain is the planner's)."""
    d = np.hypot(library.configurations[:, 0] - dx, library.configurations[:, 1] - dy)
    return int(np.argmin(d))


def _join(sims: list[Simulation], status: ExecutionStatus, message: str, q: np.ndarray,
          dq: np.ndarray) -> Simulation:
    """One :class:`Simulation` from consecutive one-step runs (times and steps offset)."""
    t0, parts, records = 0.0, [], []
    for k, s in enumerate(sims):
        parts.append((s.t + t0, s.q, s.dq, s.torque, s.torques, s.energy, s.step + k,
                      s.stance_foot))
        for r in s.steps:
            records.append(dataclasses.replace(r, index=k, t_start=r.t_start + t0,
                                               t_impact=r.t_impact + t0))
        t0 += s.t_final
    if not parts:
        empty = np.empty((0, 2))
        parts = [(np.empty(0), empty, empty, np.empty(0), np.empty((0, 1)), np.empty(0),
                  np.empty(0, int), empty)]
    t, qs, dqs, u, us, e, step, feet = (np.concatenate(c) for c in zip(*parts, strict=True))
    sim_status = WalkStatus.STEPS_DONE if status is ExecutionStatus.SUCCESS else (
        sims[-1].status if sims else WalkStatus.STEPS_DONE)
    foot = sims[-1].stance_foot_final if sims else np.zeros(2)
    return Simulation(status=sim_status, message=message, steps=tuple(records), t=t, q=qs,
                      dq=dqs, torque=u, torques=us, energy=e, step=step, stance_foot=feet,
                      q_final=q, dq_final=dq, stance_foot_final=foot, t_final=t0)


__all__ = ["PLAN_BUDGET", "ExecutedStep", "Execution", "ExecutionStatus", "execute",
           "perturbed", "start_state"]
