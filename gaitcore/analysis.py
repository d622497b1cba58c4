"""Analysis at scale: bifurcations of the passive gait, basins of attraction, shape sweeps.

- :func:`bifurcation_diagram` walks the passive walker down a range of slopes by
  continuation (each slope starts from the previous slope's final state), discards a
  transient and keeps the distinct step periods and inter-leg angles of the last steps:
  period 1 → period 2 → … → chaos [GTE98].
- The first period doubling two independent ways: where the diagram's period-1 branch
  splits (:func:`doubling_from_diagram`), and where a real eigenvalue of the return map
  of :func:`~gaitcore.limit_cycle.find_limit_cycle` crosses −1 along the period-1 branch
  (:func:`doubling_from_eigenvalues`).
- :func:`basin_of_attraction` on a 2-D slice ``(q̇1, q̇2)`` of the post-impact section,
  of the passive gait or of a controlled (VHC) one, with the batched simulator, in
  blocks spread over an executor by :func:`sweep`.
- :func:`shape_interval_widths`: the width of the admissible entry-speed interval of a
  Bézier primitive over a grid of its two shape offsets (:func:`build_library`).
"""

from __future__ import annotations

import concurrent.futures as cf
import functools
import math
from dataclasses import dataclass

import numpy as np
from scipy.optimize import brentq

from gaitcore.batch import simulate_batch
from gaitcore.controller import ConstraintController
from gaitcore.limit_cycle import LimitCycle, find_limit_cycle
from gaitcore.model import CompassGait
from gaitcore.primitives import LibrarySpec, build_library
from gaitcore.simulate import Status, simulate
from gaitcore.sweep import Progress, SweepResult, sweep
from gaitcore.terrain import Slope


# -- (a) the bifurcation diagram ------------------------------------------------------
@dataclass(frozen=True, eq=False)
class BifurcationDiagram:
    """Distinct step periods and inter-leg angles of the attractor at each slope.

    Attributes:
        slopes: (S,) slope angles [rad], in the order walked.
        periods, angles: per slope, the sorted distinct values of the last ``record``
            step periods [s] and inter-leg angles at impact ``−π − q2⁻`` [rad]
            (values closer than ``tol`` are one); empty where the walker failed.
        branches: (S,) number of distinct periods (0 where the walker failed).
        status: (S,) how the walk at each slope ended (:class:`Status` values).
        tol: the distinctness tolerance [s] and [rad].
    """

    slopes: np.ndarray
    periods: tuple[np.ndarray, ...]
    angles: tuple[np.ndarray, ...]
    branches: np.ndarray
    status: np.ndarray
    tol: float


def distinct(values: np.ndarray, tol: float) -> np.ndarray:
    """Sorted cluster means of ``values``, a new cluster wherever a gap exceeds ``tol``."""
    v = np.sort(np.asarray(values, dtype=float))
    if v.size == 0:
        return v
    cuts = np.flatnonzero(np.diff(v) > tol) + 1
    return np.array([c.mean() for c in np.split(v, cuts)])


def bifurcation_diagram(model: CompassGait, slopes: np.ndarray, q0: np.ndarray,
                        dq0: np.ndarray, *, transient: int = 200, record: int = 32,
                        tol: float = 1e-6, rtol: float = 1e-11, atol: float = 1e-12,
                        progress: Progress | None = None) -> BifurcationDiagram:
    """Walk each slope from the previous slope's final state (continuation).

    Args:
        slopes: slope angles [rad] in walking order, each in (0, π/4).
        q0, dq0: post-impact start for the first slope (seed coordinates).
        transient: steps discarded at each slope, ≥ 1; record: steps kept, ≥ 2.
        tol: distinctness tolerance; must exceed the transient's leftover.
    """
    slopes = np.asarray(slopes, dtype=float)
    if slopes.ndim != 1 or slopes.size < 1 or np.any(~np.isfinite(slopes)) or np.any(
            (slopes <= 0) | (slopes >= math.pi / 4)):
        raise ValueError("slopes must be a non-empty 1-D array of angles in (0, π/4) rad")
    if transient < 1 or record < 2:
        raise ValueError(f"transient must be ≥ 1 and record ≥ 2, got {transient}, {record}")
    q, dq = np.asarray(q0, dtype=float), np.asarray(dq0, dtype=float)
    periods, angles, status = [], [], []
    for i, gamma in enumerate(slopes):
        sim = simulate(model, q, dq, terrain=Slope(float(gamma)), steps=transient + record,
                       rtol=rtol, atol=atol, sample_dt=None)
        status.append(sim.status.value)
        if sim.ok:
            last = sim.steps[-record:]
            periods.append(distinct([s.duration for s in last], tol))
            angles.append(distinct([-math.pi - s.q_pre[1] for s in last], tol))
            q, dq = sim.q_final, sim.dq_final
        else:  # keep the last good state for the next slope
            periods.append(np.empty(0))
            angles.append(np.empty(0))
        if progress is not None:
            progress(i + 1, slopes.size)
    return BifurcationDiagram(slopes=slopes, periods=tuple(periods), angles=tuple(angles),
                              branches=np.array([p.size for p in periods]),
                              status=np.array(status), tol=tol)


# -- (b) the first period doubling, two ways --------------------------------------------
@dataclass(frozen=True)
class PeriodDoubling:
    """Where the period-1 gait loses stability through a flip.

    Attributes:
        slope: the estimate [rad]; bracket: the two slopes known to enclose it.
        method: ``"diagram"`` or ``"eigenvalue"``; message: how it was found.
    """

    slope: float
    bracket: tuple[float, float]
    method: str
    message: str


def doubling_from_diagram(diagram: BifurcationDiagram, fit_points: int = 4
                          ) -> PeriodDoubling | None:
    """The first split of the period-1 branch of an increasing-slope diagram.

    The split lies between the last one-branch slope and the first two-branch slope.
    Inside that bracket: at a supercritical flip the squared separation of the two
    period-2 branches grows linearly with ``γ − γ_c``, so a line through the first
    ``fit_points`` two-branch slopes, extrapolated to zero, estimates ``γ_c``.
    """
    s, n = diagram.slopes, diagram.branches
    two = np.flatnonzero(n == 2)
    if two.size == 0 or two[0] == 0 or n[two[0] - 1] != 1:
        return None
    first = int(two[0])
    run = first + np.flatnonzero(np.cumprod(n[first:] == 2))[:fit_points]
    bracket = (float(s[first - 1]), float(s[first]))
    if run.size < 2:
        return PeriodDoubling(0.5 * sum(bracket), bracket, "diagram",
                              "midpoint of the bracket (one two-branch slope to fit)")
    sep2 = np.array([np.ptp(diagram.periods[i]) ** 2 for i in run])
    slope_fit, intercept = np.polyfit(s[run], sep2, 1)
    est = float(-intercept / slope_fit)
    return PeriodDoubling(est, bracket, "diagram",
                          f"zero of the squared period-2 separation fitted on {run.size} "
                          f"slopes in [{s[run[0]]:.5f}, {s[run[-1]]:.5f}]")


@dataclass(frozen=True, eq=False)
class PeriodOneBranch:
    """:func:`find_limit_cycle` continued along slopes (NaN where it did not converge)."""

    slopes: np.ndarray
    cycles: tuple[LimitCycle, ...]
    periods: np.ndarray
    angles: np.ndarray
    flip_eigenvalue: np.ndarray  # the most negative real eigenvalue (NaN if none is real)


def _flip_eigenvalue(cycle: LimitCycle) -> float:
    eig = cycle.eigenvalues
    real = eig.real[np.abs(eig.imag) <= 1e-9 * np.maximum(1.0, np.abs(eig))]
    return float(real.min()) if real.size else math.nan


def period_one_branch(model: CompassGait, slopes: np.ndarray, q: np.ndarray,
                      dq: np.ndarray) -> PeriodOneBranch:
    """Fixed points of the return map at each slope, each from the previous one."""
    cycles, q, dq = [], np.asarray(q, float), np.asarray(dq, float)
    for gamma in np.asarray(slopes, dtype=float):
        cycle = find_limit_cycle(model, q, dq, terrain=Slope(float(gamma)))
        cycles.append(cycle)
        if cycle.converged:
            q, dq = cycle.q, cycle.dq
    ok = [c.converged for c in cycles]
    return PeriodOneBranch(
        slopes=np.asarray(slopes, dtype=float), cycles=tuple(cycles),
        periods=np.array([c.period if k else math.nan for c, k in zip(cycles, ok, strict=True)]),
        angles=np.array([-math.pi - _pre_impact_q2(model, c) if k else math.nan
                         for c, k in zip(cycles, ok, strict=True)]),
        flip_eigenvalue=np.array([_flip_eigenvalue(c) if k else math.nan
                                  for c, k in zip(cycles, ok, strict=True)]))


def _pre_impact_q2(model: CompassGait, cycle: LimitCycle) -> float:
    # Relabelling is an involution on q: q2⁺ = −2π − q2⁻.
    return -2.0 * math.pi - float(cycle.q[1])


def doubling_from_eigenvalues(model: CompassGait, lo: float, hi: float, q: np.ndarray,
                              dq: np.ndarray, *, scan: int = 8, xtol: float = 1e-7
                              ) -> PeriodDoubling | None:
    """Where a real eigenvalue of the period-1 return map crosses −1 on ``[lo, hi]``.

    Continues the fixed point over ``scan`` slopes, then refines the first crossing by
    Brent's method on ``λ_min(γ) + 1`` to ``xtol`` [rad]. The eigenvalues come from
    find_limit_cycle's central differences (error ~1e-8), which bounds the accuracy.
    """
    grid = np.linspace(lo, hi, scan)
    branch = period_one_branch(model, grid, q, dq)
    f = branch.flip_eigenvalue + 1.0
    cross = np.flatnonzero((f[:-1] > 0) & (f[1:] <= 0))
    if cross.size == 0:
        return None
    i = int(cross[0])
    start = branch.cycles[i]

    def g(gamma: float) -> float:
        cycle = find_limit_cycle(model, start.q, start.dq, terrain=Slope(gamma))
        if not cycle.converged:
            raise ValueError(f"the period-1 gait was lost at slope {gamma}: {cycle.message}")
        return _flip_eigenvalue(cycle) + 1.0

    est = brentq(g, float(grid[i]), float(grid[i + 1]), xtol=xtol)
    return PeriodDoubling(float(est), (float(grid[i]), float(grid[i + 1])), "eigenvalue",
                          f"λ = −1 by Brent's method to {xtol:g} rad")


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
                 dq2: np.ndarray, z_star: np.ndarray, steps: int, dt: float | None,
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
                         terrain=Slope(angle), steps=steps, dt=dt, controller=controller)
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
                        tol: float = 1e-3, dt: float | None = None, rows_per_task: int = 10,
                        executor: cf.Executor | None = None, workers: int | None = None,
                        progress: Progress | None = None,
                        controller: ConstraintController | None = None) -> Basin:
    """Walk every ``(q̇1, q̇2)`` of the slice through ``q1 = q1*`` for ``steps`` steps.

    The rows are dealt out in turn to blocks of ``rows_per_task`` (one
    :func:`simulate_batch` each, RK4 step ``dt``, default the batch's); with
    ``workers=1`` and no executor the blocks run in this process, otherwise through
    :func:`sweep`. Large blocks pay off: a batch costs a fixed overhead per RK4 step,
    and the walkers that keep walking set how long it runs. A state *converges* when it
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
                           dq2=dq2, z_star=z_star, steps=steps, dt=dt, law=_law(controller))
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
    converged = (status == Status.STEPS_DONE.value) & (distance < tol)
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


# -- (d) interval widths over Bézier shapes ----------------------------------------------
def _shape_interval(offset1: float, offset2: float, *, model: CompassGait,
                    spec: LibrarySpec) -> dict[str, float]:
    spec = LibrarySpec(**{**spec.__dict__, "shapes": ((offset1, offset2),)})
    lib = build_library(model, spec, workers=1)
    k = 0  # one configuration, one shape: the single primitive (a → a)
    feasible = bool(lib.feasible[k])
    lo, hi = (float(lib.z_lo[k]), float(lib.z_hi[k])) if feasible else (math.nan, math.nan)
    return {"feasible": feasible, "z_lo": lo, "z_hi": hi,
            "width": hi - lo if feasible else 0.0}


def shape_interval_widths(model: CompassGait, offsets1: np.ndarray, offsets2: np.ndarray, *,
                          step_length: float = 0.3, height_change: float = 0.0,
                          slope_end: float = -1.5, u_max: float | None = None,
                          mu: float | None = None, executor: cf.Executor | None = None,
                          workers: int | None = None) -> SweepResult:
    """Admissible entry-speed interval ``[Z_lo, Z_hi]`` and its width [rad²/s²] of the
    periodic primitive ``(c → c)``, ``c = (step_length, height_change)``, for every pair
    of offsets of the two inner Bézier coefficients [rad] (:class:`LibrarySpec`)."""
    spec = LibrarySpec(step_lengths=(step_length,), height_changes=(height_change,),
                       slope_end=slope_end, u_max=u_max, mu=mu)
    fn = functools.partial(_shape_interval, model=model, spec=spec)
    return sweep(fn, {"offset1": np.asarray(offsets1, float),
                      "offset2": np.asarray(offsets2, float)},
                 executor=executor, workers=workers)


__all__ = ["Basin", "BifurcationDiagram", "PeriodDoubling", "PeriodOneBranch",
           "basin_of_attraction", "bifurcation_diagram", "distinct", "doubling_from_diagram",
           "doubling_from_eigenvalues", "period_one_branch", "shape_interval_widths"]
