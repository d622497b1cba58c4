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
A walker other than the compass gait has its own columns (:func:`walker_columns`), named
after its joints and motors: ``t [s], step, q_<joint> [rad] …, dq_<joint> [rad/s] …,
u_<motor> [N·m] …, energy [J], stance_foot_x [m], stance_foot_y [m], hip_x [m], hip_y [m],
swing_foot_x [m], swing_foot_y [m]`` (``n`` joints in ``q``'s order, ``m`` motors in
``u``'s; no Drake angles, which are the compass gait's).
Other tables keep their plain column names.
"""

from __future__ import annotations

import dataclasses
import io
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from gaitcore import CompassGait, LimitCycle, Link, Simulation, Terrain, Walker, to_drake
from server.api.schemas.dynamics import DynamicsResult, WalkerDynamicsResult
from server.api.schemas.limit_cycle import LimitCycleResult
from server.api.schemas.simulate import simulation_json
from server.api.schemas.terrain_result import TerrainResult


@dataclass(frozen=True, eq=False)
class WalkContext:
    """What the 3D view needs besides a walk's samples (which are the table's columns,
    or ``samples`` — a :data:`TRAJECTORY_COLUMNS` table — when the result's own table is
    something else, as a limit cycle's eigenvalues are). ``model`` is a compass gait or
    any other walker (its samples then in :func:`walker_columns`)."""

    model: CompassGait | Walker
    terrain: Terrain
    footholds: np.ndarray | None = None
    samples: np.ndarray | None = None


@dataclass(frozen=True, eq=False)
class Output:
    """A stored result: its JSON body, a table for CSV, and a summary for job status.

    ``walk`` is set for results the 3D view can show: their table has the columns
    ``t, step, q1, q2, dq1, dq2, energy, stance_foot_x, stance_foot_y``, or a walker's
    :func:`walker_columns` (:func:`walk_columns` finds them; :mod:`server.viz.viewer`).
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
    if tuple(columns[:len(TRAJECTORY_COLUMNS)]) == TRAJECTORY_COLUMNS:
        return [TRAJECTORY_HEADERS.get(c, c) for c in columns]
    if _is_walker_walk(columns):
        return [_walker_header(c) for c in columns]
    return columns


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


def walker_dynamics_result(walker: Walker, q: np.ndarray, dq: np.ndarray, u: np.ndarray,
                           stance_foot: Sequence[float]) -> WalkerDynamicsResult:
    """A general walker's M, C, G, h, B, q̈, energies, angular momentum and points."""
    names = [k.joint_name or k.name for k in walker.links]
    return WalkerDynamicsResult.model_validate({
        "walker": walker.name, "coordinates": names,
        "motors": [names[i] for i in walker.actuated], "q": q.tolist(), "dq": dq.tolist(),
        "u": u.tolist(), "mass_matrix": walker.mass_matrix(q).tolist(),
        "coriolis": walker.coriolis(q, dq).tolist(),
        "gravity_vector": walker.gravity_vector(q).tolist(),
        "bias": walker.bias(q, dq).tolist(), "B": walker.B.tolist(),
        "accelerations": walker.accelerations(q, dq, u).tolist(),
        "kinetic_energy": float(walker.kinetic_energy(q, dq)),
        "potential_energy": float(walker.potential_energy(q, stance_foot[1])),
        "energy": float(walker.energy(q, dq, stance_foot[1])),
        "angular_momentum": float(walker.angular_momentum(q, dq, about=stance_foot,
                                                          stance_foot=stance_foot)),
        "points": {k: v.tolist() for k, v in walker.points_of(q, stance_foot).items()},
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


#: Prefixes of a walker walk's per-joint and per-motor columns, and their units.
WALKER_PREFIXES = {"q_": "rad", "dq_": "rad/s", "u_": "N·m"}
#: The columns of a walker's walk after its joints and motors.
WALKER_TAIL = ("energy", "stance_foot_x", "stance_foot_y", "hip_x", "hip_y",
               "swing_foot_x", "swing_foot_y")


def _unique(names: list[str]) -> list[str]:
    """Names made unique by their index where two coincide."""
    return [v if names.count(v) == 1 else f"{v}_{i}" for i, v in enumerate(names)]


def walker_columns(walker: Walker) -> tuple[str, ...]:
    """The sample columns of a walker's walk (module docstring): its joints' names (a
    link's name where the joint has none), then its motors'."""
    joints = _unique([k.joint_name or k.name for k in walker.links])
    motors = [joints[j] for j in walker.actuated]
    return ("t", "step", *(f"q_{j}" for j in joints), *(f"dq_{j}" for j in joints),
            *(f"u_{j}" for j in motors), *WALKER_TAIL)


def _is_walker_walk(columns: Sequence[str]) -> bool:
    return (tuple(columns[:2]) == ("t", "step") and len(columns) > 2
            and columns[2].startswith("q_")
            and tuple(columns[-len(WALKER_TAIL):]) == WALKER_TAIL)


def _walker_header(column: str) -> str:
    for prefix, unit in WALKER_PREFIXES.items():
        if column.startswith(prefix):
            return f"{column} [{unit}]"
    return TRAJECTORY_HEADERS.get(column, column)


def walk_columns(columns: Sequence[str]) -> dict[str, list[int]] | None:
    """Where a walk table's samples are: ``t, step, q, dq, energy, stance_foot`` → column
    indices, for the compass gait's :data:`TRAJECTORY_COLUMNS` and a walker's
    :func:`walker_columns` alike; None for another table."""
    col = {name: i for i, name in enumerate(columns)}
    if _is_walker_walk(columns):
        q = [i for i, c in enumerate(columns) if c.startswith("q_")]
        dq = [i for i, c in enumerate(columns) if c.startswith("dq_")]
    elif {"q1", "q2", "dq1", "dq2"} <= col.keys():
        q, dq = [col["q1"], col["q2"]], [col["dq1"], col["dq2"]]
    else:
        return None
    return {"t": [col["t"]], "step": [col["step"]], "q": q, "dq": dq,
            "energy": [col["energy"]],
            "stance_foot": [col["stance_foot_x"], col["stance_foot_y"]]}


def model_record(model: CompassGait | Walker) -> dict[str, Any]:
    """A walk's model as JSON values: a compass gait's parameters (``to_dict``, as stored
    before any other walker could walk), or ``{"walker": …}`` with every field of the
    walker and its links (:func:`model_from_record` reads either)."""
    if isinstance(model, CompassGait):
        return model.to_dict()
    return {"walker": {
        "name": model.name, "gravity": model.gravity,
        "links": [dataclasses.asdict(k) for k in model.links],
        "points": {k: list(v) for k, v in model.points.items() if k != "stance_foot"},
        "mirror": None if model.mirror is None else list(model.mirror),
        "mirror_offset": None if model.mirror_offset is None else list(model.mirror_offset)}}


def model_from_record(record: dict[str, Any]) -> CompassGait | Walker:
    """The model of :func:`model_record` (the same numbers: the same walker)."""
    w = record.get("walker")
    if w is None:
        return CompassGait(**record)
    links = tuple(Link(**{**k, "com": tuple(k["com"]), "joint": tuple(k["joint"])})
                  for k in w["links"])
    return Walker(w["name"], links, {k: (int(v[0]), float(v[1]), float(v[2]))
                                     for k, v in w["points"].items()},
                  gravity=w["gravity"],
                  mirror=None if w["mirror"] is None else tuple(w["mirror"]),
                  mirror_offset=None if w["mirror_offset"] is None
                  else tuple(w["mirror_offset"]))


def simulation_output(sim: Simulation, model: CompassGait | Walker, terrain: Terrain,
                      result_id: str, request: dict[str, Any] | None = None,
                      controller: object = None) -> Output:
    """A simulation's result; ``request`` (the request body that asked for it) is kept in
    it so that a downloaded result reproduces the run; ``controller`` is the one that
    ran (an ``HZDController`` adds each step's phase)."""
    columns = (TRAJECTORY_COLUMNS if isinstance(model, CompassGait)
               else walker_columns(model))
    return Output("simulation", simulation_json(sim, model, terrain, result_id, request,
                                                controller), columns,
                  trajectory_table(sim, model), {"status": sim.status.value,
                                                 "message": sim.message,
                                                 "steps": len(sim.steps)},
                  WalkContext(model, terrain))


def trajectory_table(sim: Simulation, model: CompassGait | Walker) -> np.ndarray:
    """A simulation's samples as a :data:`TRAJECTORY_COLUMNS` table (a compass gait) or a
    :func:`walker_columns` one (any other walker)."""
    if isinstance(model, Walker):
        assert sim.torques is not None  # Simulation.__post_init__
        at = model.points_world(sim.q, ("hip", "swing_foot"), sim.stance_foot)
        return np.column_stack([sim.t, sim.step, sim.q, sim.dq, sim.torques, sim.energy,
                                sim.stance_foot, at[:, 0, :], at[:, 1, :]])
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
