"""gaitcore.OptimalGait → an :class:`~server.api.schemas.gaits.OptimizeResult` and a
stored :class:`~server.api.convert.Output` (the CSV table: one row per output, its Bézier
coefficients)."""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from gaitcore import OptimalGait
from server.api.convert import Output
from server.api.schemas.gaits import COST_UNITS, GaitConstraint, OptimizeResult


def _number(v: float) -> float | None:
    return float(v) if math.isfinite(v) else None


def optimize_result(gait: OptimalGait, walker_name: str, cost: str, result_id: str,
                    request: dict[str, Any] | None) -> OptimizeResult:
    vc = gait.constraint
    constraint = None if vc is None else GaitConstraint(
        H0=np.asarray(vc.H0).tolist(), c=np.asarray(vc.c).tolist(),
        theta_plus=float(vc.theta_plus), theta_minus=float(vc.theta_minus),
        degree=int(np.asarray(vc.coefficients).shape[1] - 1),
        coefficients=np.asarray(vc.coefficients).tolist())
    # The status and cost names are the core's strings; the result's Literals check them.
    status: Any = gait.status.value
    cost_name: Any = cost
    return OptimizeResult(
        result_id=result_id, status=status, reason=gait.reason,
        walker=walker_name, cost_name=cost_name, cost=_number(gait.cost),
        cost_unit=COST_UNITS[cost], speed=_number(gait.speed),
        step_length=_number(gait.step_length), period=_number(gait.period),
        z_star=_number(gait.z_star), multiplier=_number(gait.multiplier),
        binding=list(gait.binding),
        violations={k: float(v) for k, v in gait.violations.items()},
        iterations=gait.iterations, evaluations=gait.evaluations,
        optimizer_message=gait.optimizer_message, constraint=constraint, request=request)


def optimize_output(result: OptimizeResult) -> Output:
    """The stored result: its JSON, and the coefficients as a table (empty without a gait)."""
    c = result.constraint
    if c is None:
        columns: tuple[str, ...] = ("output",)
        table = np.zeros((0, 1))
    else:
        columns = ("output", *(f"alpha_{k}" for k in range(c.degree + 1)))
        table = np.column_stack([np.arange(len(c.coefficients)), np.array(c.coefficients)])
    summary = {"status": result.status, "message": result.reason}
    return Output("gait_optimize", result.model_dump_json().encode(), columns, table, summary)
