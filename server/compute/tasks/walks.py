"""The work that runs in worker processes: one gaitcore call, then conversion.

Each task takes plain, picklable arguments (gaitcore objects, a controller factory, a
start recipe) and a ``progress`` callback, and returns an :class:`server.api.convert.Output`
(stored for download), or JSON bytes for the constraint analyses (not stored). Progress
comes from the simulator's own per-step hook, :class:`_Reporting`'s ``on_step``, which
the simulator calls at the start of every step (and, through the return map, at every
return-map evaluation of a limit-cycle search); the controller itself stays data, so
the compiled engine runs it.
The planning tasks (libraries, plans, executions) are in :mod:`server.compute.tasks.planning`, the
analyses (bifurcation diagrams, basins, shape sweeps) in :mod:`server.compute.tasks.analysis`.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from typing import Any

import numpy as np

import gaitcore
from gaitcore import (
    CompassGait,
    Flat,
    HZDController,
    Terrain,
    Walker,
    find_limit_cycle,
    hzd_gait,
    simulate,
)
from server.api.convert import Output, limit_cycle_output, simulation_output, terrain_output
from server.compute.progress import PROGRESS_INTERVAL, Progress
from server.compute.tasks.analysis import TASKS as ANALYSIS_TASKS
from server.compute.tasks.constraints import run_constraint_evaluation, run_zero_dynamics
from server.compute.tasks.gaits import TASKS as GAIT_TASKS
from server.compute.tasks.planning import TASKS as PLANNING_TASKS

#: Periods walked from a limit cycle's fixed point so the 3D view can show it.
CYCLE_WALK_STEPS = 4



class _Reporting:
    """The simulator's ``on_step`` hook: reports each step start (throttled)."""

    def __init__(self, progress: Progress, total: int | None, unit: str):
        self.progress, self.total, self.unit = progress, total, unit
        self.count, self.last = 0, 0.0
        self.start = time.monotonic()

    def on_step(self, index: int, t: float, q: np.ndarray, dq: np.ndarray) -> None:
        self.count += 1
        if time.monotonic() - self.last >= PROGRESS_INTERVAL:
            self.report(index if self.unit == "steps" else self.count - 1, float(t))

    def until(self, cancel: Callable[[], bool] | None
              ) -> Callable[[int, float, np.ndarray, np.ndarray], bool]:
        """``on_step`` that also ends the walk (returns False) once ``cancel()`` is true:
        the simulator then keeps what was walked, with status ``stopped``."""

        def on_step(index: int, t: float, q: np.ndarray, dq: np.ndarray) -> bool:
            self.on_step(index, t, q, dq)
            return cancel is None or not cancel()

        return on_step

    def report(self, done: int, t: float | None) -> None:
        self.last = time.monotonic()
        self.progress({"unit": self.unit, "done": done, "total": self.total, "t": t,
                       "elapsed": self.last - self.start})


Model = CompassGait | Walker


def _controller(factory: Callable[[Model], Any] | None, model: Model) -> Any:
    return None if factory is None else factory(model)


#: An initial state ``(q0, dq0)``, or a recipe ``model -> (q0, dq0)`` made in the worker.
InitialState = (tuple[np.ndarray, np.ndarray]
                | Callable[[Model], tuple[np.ndarray, np.ndarray]])


def run_simulation(model: Model, start: InitialState, terrain: Terrain,
                   controller: Callable[[Model], Any] | None, options: dict[str, Any],
                   request: dict[str, Any] | None, result_id: str,
                   progress: Progress | None = None,
                   cancel: Callable[[], bool] | None = None) -> Output:
    """gaitcore.hybrid.simulate, reporting progress per step when ``progress`` is given.

    ``model`` is a compass gait or any walker; ``start`` is ``(q0, dq0)`` or a recipe
    ``model -> (q0, dq0)`` (:class:`server.compute.recipes.OnConstraintStart`);
    ``request`` is the HTTP request body, kept in the result so that it reproduces the
    run. An ``HZDController`` walks the walker it was built on (a compass gait's two-link
    walker: the same coordinates). Once ``cancel()`` is true the walk ends at the next
    step's start (status ``stopped``) and what was walked is the result.
    """
    q0, dq0 = start(model) if callable(start) else start
    report = None if progress is None else _Reporting(progress, options["steps"], "steps")
    on_step = (report.until(cancel) if report is not None
               else None if cancel is None else lambda *_: not cancel())
    law = _controller(controller, model)
    walked = law.walker if isinstance(law, HZDController) else model
    sim = simulate(walked, q0, dq0, terrain=terrain, controller=law, on_step=on_step,
                   **options)
    if report is not None:
        report.report(len(sim.steps), sim.t_final)
    return simulation_output(sim, model, terrain, result_id, request, law)


def run_limit_cycle(model: CompassGait, q_guess: np.ndarray, dq_guess: np.ndarray,
                    terrain: Terrain, controller: Callable[[CompassGait], Any] | None,
                    options: dict[str, Any], result_id: str,
                    progress: Progress | None = None) -> Output:
    """gaitcore.find_limit_cycle, reporting return-map evaluations when asked."""
    report = None if progress is None else _Reporting(progress, None, "evaluations")
    cycle = find_limit_cycle(model, q_guess, dq_guess, terrain=terrain,
                             controller=_controller(controller, model),
                             on_step=None if report is None else report.on_step, **options)
    if report is not None:
        report.report(report.count, None)
    walk = None
    if cycle.converged:  # a few periods from the fixed point, for the 3D view
        walk = simulate(model, cycle.q, cycle.dq, terrain=terrain,
                        controller=_controller(controller, model), steps=CYCLE_WALK_STEPS)
    return limit_cycle_output(cycle, model, terrain, result_id, walk)


def run_terrain(terrain: Terrain, x_min: float | None, x_max: float | None, samples: int,
                result_id: str, progress: Progress | None = None) -> Output:
    return terrain_output(terrain, x_min, x_max, samples, result_id)


def warm_up(progress: Progress | None = None) -> str:
    """Import and run the hot paths once, so a worker's first request is not slow."""
    gaitcore.warm_up()
    model = CompassGait.goswami()
    simulate(model, np.array([1.8, -3.6]), np.array([0.4, -2.4]), terrain=Flat(), steps=1,
             sample_dt=0.05)
    gait = hzd_gait("flat").constraint
    run_zero_dynamics(model, gait, gait, np.array([0.0, 1.0]), {"u_max": 50.0}, 101, 101,
                      [1.0], [1.0])
    return "ready"


#: Tasks that take ``cancel()`` and return their partial result once it is true
#: (:mod:`server.compute.workers`).
STOPPABLE = frozenset({"simulate", "basin", "shape_sweep"})

TASKS: dict[str, Callable[..., Any]] = {
    "simulate": run_simulation, "limit_cycle": run_limit_cycle, "terrain": run_terrain,
    "evaluate_constraint": run_constraint_evaluation, "zero_dynamics": run_zero_dynamics,
    "warm_up": warm_up, **PLANNING_TASKS, **ANALYSIS_TASKS, **GAIT_TASKS,
}
