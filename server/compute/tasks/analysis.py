"""Analysis work in worker processes: bifurcation diagrams, basins, shape sweeps.

Worker processes are daemons and may not start process pools of their own, so every
gaitcore call here runs in its worker: the basin's blocks with ``workers=1``, the shape
sweep on a one-thread executor. The parallelism is the job pool's (jobs side by side).
The shape sweep is run one row of offsets at a time, so that its progress counts rows
(gaitcore.shape_interval_widths takes no progress callback); each case is independent,
so the rows stacked are the whole grid's sweep.
"""

from __future__ import annotations

import concurrent.futures as cf
import math
from collections.abc import Callable
from typing import Any

import numpy as np

from gaitcore import (
    Basin,
    BifurcationDiagram,
    CompassGait,
    PeriodDoubling,
    Slope,
    SweepResult,
    SweepStatus,
    WalkStatus,
    basin_of_attraction,
    bifurcation_diagram,
    doubling_from_diagram,
    find_limit_cycle,
    shape_interval_widths,
)
from server.api.convert import Output
from server.api.schemas.analysis import BasinResult, BifurcationResult, ShapeSweepResult
from server.compute.progress import Progress, Reporter

#: The walk status of a basin's rows that a cancel left unwalked.
NOT_WALKED = "not_walked"
#: States walked in one batch of a basin: progress and a cancel's partial result move a
#: batch at a time. A batch costs a fixed overhead per integration step, so much smaller
#: batches run slowly. Measured against one batch for the whole grid (medians of 7): 128
#: states a batch cost 5 % more on a 21 × 21 grid (20 steps) and 7 % on 64 × 64 (24
#: steps), and report 3× as often as 400 states a batch.
BASIN_BLOCK_STATES = 128


def run_bifurcation(model: CompassGait, slopes: np.ndarray, q0: np.ndarray, dq0: np.ndarray,
                    settle: bool, options: dict[str, Any], result_id: str,
                    progress: Progress | None = None) -> Output:
    """gaitcore.bifurcation_diagram, from the limit cycle on the first slope when
    ``settle`` and it converges; progress counts slopes walked."""
    q, dq = np.asarray(q0, float), np.asarray(dq0, float)
    start = {"source": "given", "message": "from the state given"}
    if settle:
        cycle = find_limit_cycle(model, q, dq, terrain=Slope(float(slopes[0])))
        if cycle.converged:
            q, dq = cycle.q, cycle.dq
            start = {"source": "limit_cycle", "message": f"from the limit cycle on the first "
                                                         f"slope ({cycle.message})"}
        else:
            start["message"] = (f"from the state given: no limit cycle on the first slope "
                                f"({cycle.message})")
    report = Reporter(progress, "slopes", int(slopes.size))
    report(0)
    diagram = bifurcation_diagram(model, slopes, q, dq, progress=lambda done, _: report(done),
                                  **options)
    doubling = doubling_from_diagram(diagram) if np.all(np.diff(slopes) > 0) else None
    start.update(q=q.tolist(), dq=dq.tolist())
    return bifurcation_output(diagram, doubling, model, start,
                              {"transient": options["transient"], "record": options["record"]},
                              result_id)


def basin_chunks(n1: int, n2: int) -> list[np.ndarray]:
    """The grid's rows in batches of about :data:`BASIN_BLOCK_STATES` states, dealt out in
    turn (batch c holds rows c, c + k, c + 2k, …): neighbouring rows cost alike, so the
    batches take alike, and a cancelled basin's walked rows cover the whole slice."""
    k = max(1, min(n1, round(n1 * n2 / BASIN_BLOCK_STATES)))
    return [np.arange(c, n1, k) for c in range(k)]


def run_basin(model: CompassGait, angle: float, q_guess: np.ndarray, dq_guess: np.ndarray,
              offsets1: np.ndarray, offsets2: np.ndarray, options: dict[str, Any],
              result_id: str, progress: Progress | None = None,
              cancel: Callable[[], bool] | None = None) -> Output | None:
    """The limit cycle from the guess, then gaitcore.basin_of_attraction around it, a
    batch of rows (:func:`basin_chunks`) per call; progress counts the grid's states
    walked. No cycle is a ValueError (the job fails with the sentence). Once ``cancel()``
    is true the rows walked so far are the (partial) result; None if there are none."""
    cycle = find_limit_cycle(model, q_guess, dq_guess, terrain=Slope(angle))
    if not cycle.converged:
        raise ValueError(f"no limit cycle was found from the guess on the {angle:g} rad "
                         f"slope ({cycle.status.value}: {cycle.message}), so there is no "
                         "basin to map; try another guess or slope")
    n1, n2 = offsets1.size, offsets2.size
    report = Reporter(progress, "states", n1 * n2)
    report(0)
    dq1, dq2 = cycle.dq[0] + offsets1, cycle.dq[1] + offsets2
    grids = {"converged": np.zeros((n1, n2), bool),
             "status": np.full((n1, n2), NOT_WALKED, dtype=object),
             "steps_taken": np.zeros((n1, n2), int), "distance": np.full((n1, n2), np.nan)}
    walked = np.zeros(n1, bool)
    for rows in basin_chunks(n1, n2):
        if cancel is not None and cancel():
            break
        part = basin_of_attraction(model, cycle, angle, dq1[rows], dq2,
                                   rows_per_task=rows.size, workers=1, **options)
        for name, grid in grids.items():
            grid[rows] = getattr(part, name)
        walked[rows] = True
        report(int(walked.sum()) * n2)
    if not walked.any():
        return None
    grids["status"] = grids["status"].astype(str)
    basin = Basin(dq1=dq1, dq2=dq2, cycle=cycle, steps=options["steps"],
                  tol=options["tol"], **grids)
    return basin_output(basin, offsets1, offsets2, model, angle, result_id,
                        walked=None if walked.all() else walked)


def _stack_rows(rows: list[SweepResult], offsets1: np.ndarray, offsets2: np.ndarray
                ) -> SweepResult:
    """One-row sweeps (over offset1 = a single value) → the grid's sweep."""
    shape = (offsets1.size, offsets2.size)
    keys = ("feasible", "z_lo", "z_hi", "width", "theta0", "thetaf", "coefficients")
    tails = {k: next((r.values[k].shape[2:] for r in rows if k in r.values), ()) for k in keys}
    values = {k: np.concatenate([r.values.get(k, np.full((1, offsets2.size, *tails[k]), np.nan))
                                 for r in rows]).astype(float) for k in keys}
    ok = np.concatenate([r.ok for r in rows])
    errors = np.concatenate([r.errors for r in rows])
    status = (SweepStatus.CANCELLED if any(r.status == SweepStatus.CANCELLED for r in rows)
              else SweepStatus.COMPLETED)
    return SweepResult(status=status, message=f"{status.value}: {int(ok.sum())} of {ok.size} "
                                              f"cases returned a value",
                       names=("offset1", "offset2"),
                       axes={"offset1": offsets1, "offset2": offsets2},
                       params=np.concatenate([r.params for r in rows]).reshape(shape),
                       values=values, ok=ok, errors=errors,
                       attempts=np.concatenate([r.attempts for r in rows]))


def _not_run(offset: float, offsets2: np.ndarray) -> SweepResult:
    """A row a cancel left unanalysed: no values, every case ``"cancelled"``."""
    n = offsets2.size
    params = np.empty((1, n), dtype=object)
    params[0, :] = [{"offset1": float(offset), "offset2": float(b)} for b in offsets2]
    return SweepResult(status=SweepStatus.CANCELLED, message="cancelled",
                       names=("offset1", "offset2"), axes=None, params=params, values={},
                       ok=np.zeros((1, n), bool), errors=np.full((1, n), "cancelled", object),
                       attempts=np.zeros((1, n), int))


def run_shape_sweep(model: CompassGait, offsets1: np.ndarray, offsets2: np.ndarray,
                    options: dict[str, Any], result_id: str, progress: Progress | None = None,
                    cancel: Callable[[], bool] | None = None) -> Output | None:
    """gaitcore.shape_interval_widths over the grid, a row of offset1 at a time; progress
    counts shapes analysed. Once ``cancel()`` is true the rows analysed so far are the
    result (status cancelled, the other cases ``"cancelled"``); None if there are none."""
    report = Reporter(progress, "shapes", offsets1.size * offsets2.size)
    report(0)
    rows = []
    with cf.ThreadPoolExecutor(max_workers=1) as pool:
        for offset in offsets1:
            if cancel is not None and cancel():
                break
            rows.append(shape_interval_widths(model, np.array([offset]), offsets2,
                                              executor=pool, workers=1, **options))
            report(len(rows) * offsets2.size)
    if not rows:
        return None
    rows += [_not_run(o, offsets2) for o in offsets1[len(rows):]]
    return shape_sweep_output(_stack_rows(rows, offsets1, offsets2), model, options, result_id)


TASKS: dict[str, Callable[..., Any]] = {
    "bifurcation": run_bifurcation, "basin": run_basin, "shape_sweep": run_shape_sweep,
}


# -- stored results: the body (from_core), the table, the summary -------------------------
def _short(v: float) -> str:
    """A grid value for a sentence: linspace's 1e-16 residues shown as 0."""
    return f"{round(float(v), 12) + 0.0:.4g}"


# -- bifurcation diagram ----------------------------------------------------------------
BIFURCATION_COLUMNS = ("slope_index", "slope", "branches", "walked", "k", "period", "angle")


def bifurcation_output(diagram: BifurcationDiagram, doubling: PeriodDoubling | None,
                       model: CompassGait, start: dict[str, Any], options: dict[str, Any],
                       result_id: str) -> Output:
    """The diagram's JSON; CSV one row per slope and distinct value ``k`` (the k-th
    smallest period and the k-th smallest angle, NaN past the shorter list)."""
    walked = diagram.status == WalkStatus.STEPS_DONE.value
    counts = np.bincount(np.minimum(diagram.branches, 3), minlength=4)
    message = (f"walked {diagram.slopes.size} slopes: period 1 at {counts[1]}, period 2 at "
               f"{counts[2]}, more branches at {counts[3]}; the walker failed at "
               f"{int((~walked).sum())}")
    if doubling is not None:
        message += (f"; first period doubling near {doubling.slope:.5f} rad "
                    f"({doubling.message})")
    body = BifurcationResult.from_core(diagram, doubling, model, start, options, message,
                                       result_id)
    rows = []
    for i, (slope, p, a) in enumerate(zip(diagram.slopes, diagram.periods, diagram.angles,
                                          strict=True)):
        for k in range(max(1, p.size, a.size)):
            rows.append([i, slope, diagram.branches[i], walked[i], k,
                         p[k] if k < p.size else math.nan, a[k] if k < a.size else math.nan])
    table = np.array(rows, dtype=float).reshape(-1, len(BIFURCATION_COLUMNS))
    return Output("bifurcation", body.__pydantic_serializer__.to_json(body),
                  BIFURCATION_COLUMNS, table, {"status": "completed", "message": message})


# -- basin of attraction ----------------------------------------------------------------
BASIN_COLUMNS = ("i", "j", "dq1_offset", "dq2_offset", "dq1", "dq2", "converged", "walked",
                 "steps_taken", "distance")


def basin_output(basin: Basin, offsets1: np.ndarray, offsets2: np.ndarray, model: CompassGait,
                 angle: float, result_id: str, walked: np.ndarray | None = None) -> Output:
    """The basin's JSON (grids ``[i][j]``, i along q̇1); CSV one row per grid point walked.

    ``walked`` (per q̇1 row) marks a cancelled basin's partial result: status
    ``cancelled``, the other rows' walk status ``not_walked``, and counts of the walked."""
    cycle = basin.cycle
    n1, n2 = basin.converged.shape
    stable = "stable" if cycle.stable else "unstable"
    rows = np.ones(n1, bool) if walked is None else np.asarray(walked, bool)
    n_walked = int(rows.sum()) * n2
    fraction = float(basin.converged[rows].mean())
    message = (f"{int(basin.converged.sum())} of {n_walked} states "
               f"({100 * fraction:.1f} %) reach the {stable} cycle (period "
               f"{cycle.period:.5f} s) within {basin.steps} steps")
    status = "completed" if walked is None else "cancelled"
    if walked is not None:
        message = (f"partial: {n_walked} of {basin.converged.size} states walked before the "
                   f"cancel; {message}")
    body = BasinResult.from_core(basin, offsets1, offsets2, model, angle, status, message,
                                 rows, walked is not None, result_id)
    i, j = np.meshgrid(np.flatnonzero(rows), np.arange(n2), indexing="ij")
    table = np.column_stack([
        i.ravel(), j.ravel(), offsets1[i.ravel()], offsets2[j.ravel()], basin.dq1[i.ravel()],
        basin.dq2[j.ravel()], basin.converged[rows].ravel(),
        (basin.status == WalkStatus.STEPS_DONE.value)[rows].ravel(),
        basin.steps_taken[rows].ravel(), basin.distance[rows].ravel()]).astype(float)
    return Output("basin", body.__pydantic_serializer__.to_json(body), BASIN_COLUMNS, table,
                  {"status": status, "message": message, "partial": walked is not None})


# -- shape sweep ------------------------------------------------------------------------
SHAPE_COLUMNS = ("i", "j", "offset1", "offset2", "ok", "feasible", "z_lo", "z_hi", "width")


def shape_sweep_output(res: SweepResult, model: CompassGait, options: dict[str, Any],
                       result_id: str) -> Output:
    """The sweep's JSON (grids ``[i][j]``, i along offset1); CSV one row per shape."""
    assert res.axes is not None  # a grid sweep has its axes
    o1, o2 = res.axes["offset1"], res.axes["offset2"]
    feasible = np.where(res.ok, res.values["feasible"], 0.0).astype(bool)
    width = np.asarray(res.values["width"], dtype=float)
    finite = np.where(np.isfinite(width), width, -math.inf)
    widest = None
    message = (f"{int(res.ok.sum())} of {res.ok.size} shapes analysed, "
               f"{int(feasible.sum())} feasible")
    if feasible.any() and np.isfinite(finite).any():
        a, b = np.unravel_index(int(np.argmax(finite)), finite.shape)
        widest = [float(o1[a]), float(o2[b])]
        message += (f"; the widest interval, {finite[a, b]:.5g} rad²/s², at offsets "
                    f"({_short(o1[a])}, {_short(o2[b])}) rad")
    partial = res.status == SweepStatus.CANCELLED
    unrun = (~res.ok) & (res.errors == "cancelled") if partial else np.zeros_like(res.ok)
    failed = (~res.ok) & ~unrun
    if failed.any():
        message += (f"; {int(failed.sum())} failed "
                    f"({sorted(set(res.errors[failed].tolist()))[0]})")
    if partial:
        message = (f"partial: {res.ok.size - int(unrun.sum())} of {res.ok.size} shapes "
                   f"reached before the cancel; {message}")
    body = ShapeSweepResult.from_core(res, model, options, message, feasible, width, widest,
                                      result_id)
    i, j = np.meshgrid(np.arange(o1.size), np.arange(o2.size), indexing="ij")
    z_lo, z_hi = (np.asarray(res.values[k], dtype=float).ravel() for k in ("z_lo", "z_hi"))
    table = np.column_stack([
        i.ravel(), j.ravel(), o1[i.ravel()], o2[j.ravel()], res.ok.ravel(), feasible.ravel(),
        z_lo, z_hi, width.ravel()]).astype(float)
    return Output("shape_sweep", body.__pydantic_serializer__.to_json(body), SHAPE_COLUMNS,
                  table, {"status": res.status.value, "message": message,
                          "partial": bool(partial)})
