"""Bifurcation diagrams, basins and shape sweeps → response bodies and tables (in the worker).

Pure functions of gaitcore objects, like :mod:`server.api.convert`. NaN and infinite values
(a failed walk's distance, an interval open above) become JSON null; the CSV tables keep
them as ``nan`` and ``inf``.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from gaitcore import (
    Basin,
    BifurcationDiagram,
    CompassGait,
    PeriodDoubling,
    SweepResult,
    SweepStatus,
    WalkStatus,
)
from server.api.convert import Output
from server.api.schemas.analysis import BasinResult, BifurcationResult, ShapeSweepResult


def _finite_grid(a: np.ndarray) -> list[list[float | None]]:
    return [[float(v) if math.isfinite(v) else None for v in row]
            for row in np.asarray(a, dtype=float).tolist()]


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
    body = BifurcationResult.model_validate({
        "result_id": result_id, "status": "completed", "message": message,
        "model": model.to_dict(), "slopes": diagram.slopes.tolist(),
        "periods": [p.tolist() for p in diagram.periods],
        "angles": [a.tolist() for a in diagram.angles],
        "branches": diagram.branches.tolist(), "walk_status": diagram.status.tolist(),
        "start": start, "tol": diagram.tol, **options,
        "doubling": None if doubling is None else {
            "slope": doubling.slope, "bracket": list(doubling.bracket),
            "message": doubling.message},
    })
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
    body = BasinResult.model_validate({
        "result_id": result_id, "status": status, "message": message,
        "model": model.to_dict(), "slope": angle,
        "cycle": {"q": cycle.q.tolist(), "dq": cycle.dq.tolist(),
                  "drake_state": np.asarray(cycle.drake_state).tolist(),
                  "period": cycle.period,
                  "eigenvalue_moduli": np.abs(cycle.eigenvalues).tolist(),
                  "stable": cycle.stable},
        "dq1_offsets": offsets1.tolist(), "dq2_offsets": offsets2.tolist(),
        "dq1": basin.dq1.tolist(), "dq2": basin.dq2.tolist(),
        "converged": basin.converged.tolist(), "walk_status": basin.status.tolist(),
        "steps_taken": basin.steps_taken.tolist(), "distance": _finite_grid(basin.distance),
        "fraction": fraction, "steps": basin.steps, "tol": basin.tol,
        "partial": walked is not None, "walked_rows": rows.tolist(),
    })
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
    assert res.axes is not None  # the sweep ran over a Cartesian grid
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
    body = ShapeSweepResult.model_validate({
        "result_id": result_id, "status": res.status.value, "message": message,
        "model": model.to_dict(), **options, "offset1": o1.tolist(), "offset2": o2.tolist(),
        "feasible": feasible.tolist(), "z_lo": _finite_grid(res.values["z_lo"]),
        "z_hi": _finite_grid(res.values["z_hi"]), "width": _finite_grid(width),
        "ok": res.ok.tolist(), "errors": res.errors.astype(str).tolist(), "widest": widest,
    })
    i, j = np.meshgrid(np.arange(o1.size), np.arange(o2.size), indexing="ij")
    z_lo, z_hi = (np.asarray(res.values[k], dtype=float).ravel() for k in ("z_lo", "z_hi"))
    table = np.column_stack([
        i.ravel(), j.ravel(), o1[i.ravel()], o2[j.ravel()], res.ok.ravel(), feasible.ravel(),
        z_lo, z_hi, width.ravel()]).astype(float)
    return Output("shape_sweep", body.__pydantic_serializer__.to_json(body), SHAPE_COLUMNS,
                  table, {"status": res.status.value, "message": message,
                          "partial": bool(partial)})
