"""Basins of attraction of a limit cycle on a 2-D slice (q̇1, q̇2) of the post-impact
section, passive or VHC-controlled, with the batched simulator in blocks over an executor."""

from __future__ import annotations

import concurrent.futures as cf
import functools
from dataclasses import dataclass

import numpy as np

from gaitcore.analysis.sweep import Progress, sweep
from gaitcore.hybrid.batch import simulate_batch
from gaitcore.hybrid.limit_cycle import LimitCycle
from gaitcore.hybrid.simulate import WalkStatus
from gaitcore.model.compass import CompassGait
from gaitcore.terrain.profiles import Slope
from gaitcore.vhc.controller import ConstraintController


# -- (c) basins of attraction -------------------------------------------------------------
@dataclass(frozen=True, eq=False)
class Basin:
    """Which post-impact states ``(q1*, q̇1, q̇2)`` reach the cycle within ``steps``.

    Attributes:
        dq1, dq2: the slice's axes [rad/s]; converged: (n1, n2) bool.
        status: (n1, n2) how each run ended; steps_taken: (n1, n2).
        distance: (n1, n2) ``|z_K − z*|`` after the last step (NaN if it failed).
        cycle: the limit cycle; steps, tol: the test.
    """

    dq1: np.ndarray
    dq2: np.ndarray
    converged: np.ndarray
    status: np.ndarray
    steps_taken: np.ndarray
    distance: np.ndarray
    cycle: LimitCycle
    steps: int
    tol: float

    @property
    def fraction(self) -> float:
        return float(self.converged.mean())


def _basin_block(dq1: np.ndarray, *, model: CompassGait, angle: float, q1: float,
                 dq2: np.ndarray, z_star: np.ndarray, steps: int, rtol: float,
                 threads: int | None = None,
                 law: dict | None = None) -> dict:
    """One block of rows of the basin grid, walked as one batch.

    ``law`` is the controller as its parameters: a ConstraintController holds a closure
    over the model, which does not pickle, so each worker builds its own.
    """
    d1, d2 = np.meshgrid(dq1, dq2, indexing="ij")
    n = d1.size
    q = np.column_stack([np.full(n, q1), np.full(n, 2.0 * angle - 2.0 * q1)])
    controller = None if law is None else ConstraintController(model, **law)
    run = simulate_batch(model, q, np.column_stack([d1.ravel(), d2.ravel()]),
                         terrain=Slope(angle), steps=steps, rtol=rtol, controller=controller,
                         threads=threads)
    z = np.column_stack([run.q_final[:, 0], run.dq_final])
    dist = np.where(run.walking, np.linalg.norm(z - z_star, axis=1), np.nan)
    shape = d1.shape
    return {"status": run.status.reshape(shape), "steps": run.steps_taken.reshape(shape),
            "distance": dist.reshape(shape)}


def _law(controller: ConstraintController | None) -> dict | None:
    if controller is None:
        return None
    if not isinstance(controller, ConstraintController):
        raise ValueError("controller must be None (passive) or a ConstraintController, got "
                         f"{type(controller).__name__}")
    return {"constraints": controller.constraints, "kp": controller.kp, "kd": controller.kd,
            "u_max": controller.u_max, "cycle": controller.cycle}


def basin_of_attraction(model: CompassGait, cycle: LimitCycle, angle: float,
                        dq1: np.ndarray, dq2: np.ndarray, *, steps: int = 20,
                        tol: float = 1e-3, rtol: float = 1e-10, rows_per_task: int = 10,
                        executor: cf.Executor | None = None, workers: int | None = None,
                        progress: Progress | None = None,
                        controller: ConstraintController | None = None) -> Basin:
    """Walk every ``(q̇1, q̇2)`` of the slice through ``q1 = q1*`` for ``steps`` steps.

    The rows are dealt out in turn to blocks of ``rows_per_task`` (one
    :func:`simulate_batch` each on one core, integrator tolerance ``rtol``); with
    ``workers=1`` and no executor the blocks run in this process, otherwise through
    :func:`sweep`, a core per block. A state *converges* when it
    walks every step and ends within ``tol`` of ``z*``.

    With a ``controller`` (a :class:`ConstraintController`, e.g. ``HZDGait.controller()``)
    this is the basin of the controlled gait: ``cycle`` must then be its fixed point
    (:func:`find_limit_cycle` with the same controller), ``angle = 0`` on flat ground.
    """
    if not cycle.converged:
        raise ValueError(f"cycle must be a converged limit cycle, got: {cycle.message}")
    dq1, dq2 = np.asarray(dq1, dtype=float), np.asarray(dq2, dtype=float)
    if dq1.ndim != 1 or dq2.ndim != 1 or dq1.size < 1 or dq2.size < 1:
        raise ValueError("dq1 and dq2 must be non-empty 1-D arrays")
    if rows_per_task < 1:
        raise ValueError(f"rows_per_task must be ≥ 1, got {rows_per_task}")
    z_star = np.array([cycle.q[0], cycle.dq[0], cycle.dq[1]])
    fn = functools.partial(_basin_block, model=model, angle=float(angle), q1=float(cycle.q[0]),
                           dq2=dq2, z_star=z_star, steps=steps, rtol=rtol,
                           threads=1,
                           law=_law(controller))
    # Equal blocks (padded with the last row) so that sweep stacks them, the rows dealt
    # out in turn: neighbouring rows cost alike, so every block gets its share of the
    # slow ones (the walkers that keep walking) and the blocks finish together.
    n_blocks = -(-dq1.size // rows_per_task)
    padded = np.concatenate([dq1, np.full(n_blocks * rows_per_task - dq1.size, dq1[-1])])
    blocks = padded.reshape(rows_per_task, n_blocks).T
    stack = _walk_blocks(fn, blocks, executor, workers, progress)
    stack = {k: np.swapaxes(v.reshape(n_blocks, rows_per_task, dq2.size), 0, 1)
             .reshape(-1, dq2.size)[:dq1.size] for k, v in stack.items()}
    status = stack["status"].astype(str)
    distance = stack["distance"].astype(float)
    converged = (status == WalkStatus.STEPS_DONE.value) & (distance < tol)
    return Basin(dq1=dq1, dq2=dq2, converged=converged, status=status,
                 steps_taken=stack["steps"].astype(int), distance=distance, cycle=cycle,
                 steps=steps, tol=tol)


def _walk_blocks(fn, blocks: np.ndarray, executor: cf.Executor | None, workers: int | None,
                 progress: Progress | None) -> dict[str, np.ndarray]:
    """``fn(dq1=block)`` for every block, in this process (``workers=1``, no executor)
    or through :func:`sweep`; each result array stacked along the blocks' rows."""
    if executor is None and workers == 1:
        parts = []
        for b in blocks:
            parts.append(fn(b))
            if progress is not None:
                progress(len(parts), len(blocks))
        return {k: np.concatenate([p[k] for p in parts]) for k in parts[0]}
    res = sweep(fn, [{"dq1": b} for b in blocks], executor=executor, workers=workers,
                retries=1, progress=progress, chunksize=1)
    if not res.ok.all():
        raise RuntimeError(f"basin blocks failed: {sorted(set(res.errors[~res.ok]))}")
    return {k: v.reshape(-1, v.shape[-1]) for k, v in res.values.items()}


