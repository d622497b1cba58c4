"""Stored results: a response body (JSON bytes, from the schema's ``from_core``) with its
table (CSV downloads).

Pure functions of gaitcore objects; no HTTP here. Simulations, limit cycles and terrains
are converted inside the worker process that computed them, so the event loop only
forwards bytes.

CSV files (downloads and the command line alike, :func:`csv_text`) are a header row, then
one row per table row, each number in the fewest digits that read back as the same
double. A walk's samples (simulations, plan executions; :data:`TRAJECTORY_COLUMNS`) head
each column with its unit, ``name [unit]``, in both conventions:
``t [s], step, q1 [rad], q2 [rad], dq1 [rad/s], dq2 [rad/s], u [N·m], energy [J],
stance_foot_x [m], stance_foot_y [m], hip_x [m], hip_y [m], swing_foot_x [m],
swing_foot_y [m], θ_st [rad], θ_sw [rad], θ̇_st [rad/s], θ̇_sw [rad/s]`` — the model's
``q1`` (stance leg from the ground) and ``q2`` (swing leg relative to the stance leg),
then Drake's angles from the vertical (``gaitcore.to_drake``: θ_st = q1 − π/2,
θ_sw = q1 + q2 + π/2 wrapped into [−π, π), θ̇_st = q̇1, θ̇_sw = q̇1 + q̇2; docs/theory.md).
Other tables keep their plain column names.
"""

from __future__ import annotations

import io
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from gaitcore import CompassGait, LimitCycle, Simulation, Terrain, Walker, to_drake
from server.api.schemas.dynamics import DynamicsResult
from server.api.schemas.limit_cycle import LimitCycleResult
from server.api.schemas.simulate import SimulateResult
from server.api.schemas.terrain_result import TerrainResult


@dataclass(frozen=True, eq=False)
class WalkContext:
    """What the 3D view needs besides a walk's samples (which are the table's columns,
    or ``samples`` — a :data:`TRAJECTORY_COLUMNS` table — when the result's own table is
    something else, as a limit cycle's eigenvalues are)."""

    model: CompassGait | Walker
    terrain: Terrain
    footholds: np.ndarray | None = None
    samples: np.ndarray | None = None


@dataclass(frozen=True, eq=False)
class Output:
    """A stored result: its JSON body, a table for CSV, and a summary for job status.

    ``walk`` is set for results the 3D view can show: their table has the columns
    ``t, step, q1, q2, dq1, dq2, energy, stance_foot_x, stance_foot_y``
    (:mod:`server.viz.viewer`).
    """

    kind: str
    json: bytes
    columns: tuple[str, ...]
    table: np.ndarray
    summary: dict[str, Any] = field(default_factory=dict)
    walk: WalkContext | None = None

    @property
    def nbytes(self) -> int:
        return len(self.json) + self.table.nbytes

    def csv(self) -> str:
        """The table as CSV (:func:`csv_text`)."""
        return csv_text(self.columns, self.table)


def csv_header(columns: tuple[str, ...] | list[str]) -> list[str]:
    """The CSV header of a table: a walk's samples with units (module docstring)."""
    columns = list(columns)
    if tuple(columns[:len(TRAJECTORY_COLUMNS)]) != TRAJECTORY_COLUMNS:
        return columns
    return [TRAJECTORY_HEADERS.get(c, c) for c in columns]


def csv_text(columns: tuple[str, ...] | list[str], table: np.ndarray) -> str:
    """A header row (:func:`csv_header`), then each number in the fewest digits that read
    back as the same double (0.1, not 0.10000000000000001), whole numbers without a
    decimal point."""
    out = io.StringIO()
    out.write(",".join(csv_header(columns)) + "\n")
    for row in np.asarray(table, dtype=float).reshape(-1, len(columns)).tolist():
        out.write(",".join(map(_shortest, row)) + "\n")
    return out.getvalue()


def _shortest(x: float) -> str:
    text = repr(x)
    return text[:-2] if text.endswith(".0") else text


def _pairs(a: np.ndarray) -> list[list[float]]:
    return np.asarray(a, dtype=float).reshape(-1, 2).tolist()


def dynamics_result(model: CompassGait, q: np.ndarray, dq: np.ndarray, u: float,
                    stance_foot: Sequence[float]) -> DynamicsResult:
    """M, C, G, q̈, energies, angular momentum and points at one state."""
    points = model.points(q, stance_foot)
    ddq = model.accelerations(q, dq, u)
    return DynamicsResult.model_validate({
        "model": model.to_dict(), "q": q.tolist(), "dq": dq.tolist(),
        "drake_state": to_drake(q, dq).tolist(), "u": u,
        "mass_matrix": model.mass_matrix(q).tolist(),
        "coriolis": model.coriolis(q, dq).tolist(),
        "gravity_vector": model.gravity_vector(q).tolist(), "B": model.B.tolist(),
        "accelerations": ddq.tolist(),
        "drake_accelerations": to_drake(q, ddq)[2:].tolist(),  # rates map as velocities
        "kinetic_energy": float(model.kinetic_energy(q, dq)),
        "potential_energy": float(model.potential_energy(q, stance_foot[1])),
        "energy": float(model.energy(q, dq, stance_foot[1])),
        "angular_momentum": float(model.angular_momentum(q, dq, about=stance_foot,
                                                         stance_foot=stance_foot)),
        "points": {k: v.tolist() for k, v in points.items()},
    })


TRAJECTORY_COLUMNS = ("t", "step", "q1", "q2", "dq1", "dq2", "torque", "energy",
                      "stance_foot_x", "stance_foot_y", "hip_x", "hip_y",
                      "swing_foot_x", "swing_foot_y",
                      "theta_st", "theta_sw", "dtheta_st", "dtheta_sw")
#: The CSV header of each trajectory column (module docstring).
TRAJECTORY_HEADERS = {
    "t": "t [s]", "q1": "q1 [rad]", "q2": "q2 [rad]", "dq1": "dq1 [rad/s]",
    "dq2": "dq2 [rad/s]", "torque": "u [N·m]", "energy": "energy [J]",
    **{f"{p}_{a}": f"{p}_{a} [m]" for p in ("stance_foot", "hip", "swing_foot")
       for a in "xy"},
    "theta_st": "θ_st [rad]", "theta_sw": "θ_sw [rad]", "dtheta_st": "θ̇_st [rad/s]",
    "dtheta_sw": "θ̇_sw [rad/s]"}


def simulation_output(sim: Simulation, model: CompassGait, terrain: Terrain,
                      result_id: str, request: dict[str, Any] | None = None) -> Output:
    """A simulation's result; ``request`` (the request body that asked for it) is kept in
    it so that a downloaded result reproduces the run."""
    body = SimulateResult.from_core(sim, model, terrain, result_id, request)
    return Output("simulation", body.__pydantic_serializer__.to_json(body), TRAJECTORY_COLUMNS,
                  trajectory_table(sim, model), {"status": sim.status.value,
                                                 "message": sim.message,
                                                 "steps": len(sim.steps)},
                  WalkContext(model, terrain))


def trajectory_table(sim: Simulation, model: CompassGait) -> np.ndarray:
    """A simulation's samples as a :data:`TRAJECTORY_COLUMNS` table."""
    pts = model.points(sim.q, sim.stance_foot)
    return np.column_stack([sim.t, sim.step, sim.q, sim.dq, sim.torque, sim.energy,
                            sim.stance_foot, pts["hip"], pts["swing_foot"],
                            to_drake(sim.q, sim.dq).reshape(-1, 4)])


def limit_cycle_output(cycle: LimitCycle, model: CompassGait, terrain: Terrain,
                       result_id: str, walk: Simulation | None = None) -> Output:
    """The cycle's JSON and eigenvalue table; ``walk`` (a few periods walked from the fixed
    point) makes it showable in the 3D view."""
    eig = np.asarray(cycle.eigenvalues, dtype=complex)
    body = LimitCycleResult.from_core(cycle, model, terrain, result_id)
    table = np.column_stack([np.arange(eig.size), eig.real, eig.imag, np.abs(eig)])
    context = None if walk is None else WalkContext(model, terrain,
                                                    samples=trajectory_table(walk, model))
    return Output("limit_cycle", body.__pydantic_serializer__.to_json(body),
                  ("index", "re", "im", "modulus"), table,
                  {"status": cycle.status.value, "message": cycle.message}, context)


def terrain_extent(terrain: Terrain) -> tuple[float, float]:
    """A default drawing range: the described course, or 1 m behind to 10 m ahead."""
    d = terrain.to_dict()
    xs = [v for key in ("edges", "starts", "ends", "x") for v in d.get(key, ())]
    if len(xs) >= 2 and max(xs) > min(xs):
        return float(min(xs)), float(max(xs))
    return -1.0, 10.0


def terrain_output(terrain: Terrain, x_min: float | None, x_max: float | None, samples: int,
                   result_id: str) -> Output:
    lo, hi = terrain_extent(terrain)
    lo = lo if x_min is None else x_min
    hi = hi if x_max is None else x_max
    if not lo < hi:
        raise ValueError(f"the profile range must have x_min < x_max, got [{lo}, {hi}] "
                         "(give both x_min and x_max)")
    xs, ys = terrain.profile(lo, hi, samples)
    landable = terrain.landable(xs)
    body = TerrainResult.from_core(terrain, (lo, hi), xs, ys, landable, result_id)
    return Output("terrain", body.__pydantic_serializer__.to_json(body),
                  ("x", "y", "landable"), np.column_stack([xs, ys, landable]))
