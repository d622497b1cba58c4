"""Scenario files of the command line: one JSON object → gaitcore objects.

A scenario describes a walk (and, for ``plan``, a library and a planning problem). Every
key is optional except what a command needs; unknown keys are errors, so a typo never
passes silently. Errors are :class:`ScenarioError` (a ``ValueError``) whose message
starts with the field's path, e.g. ``controller.constraint.name: must be one of …``.

Format (units SI, angles in rad)::

    {
      "model":      "goswami" | "seed" | "heavy_hip" | {CompassGait parameters},
      "terrain":    {"kind": "flat" | "slope" | "blocks" | "stepping_stones" | "polyline", …}
                    | {"generator": "random_blocks" | "stairs" | "random_stones" | …, params},
      "state":      {"convention": "seed", "q": [q1, q2], "dq": [dq1, dq2]}
                    | {"convention": "drake", "x": [θ_st, θ_sw, θ̇_st, θ̇_sw]}
                    | {"on_constraint": true, "z0": θ̇0² (optional: the fixed point Z*)},
      "controller": {"kind": "passive"}
                    | {"kind": "vhc", "constraint": CONSTRAINT, "kp": 1/s², "kd": 1/s,
                       "u_max": N·m},
      "steps": 10, "t_max": s, "sample_dt": s, "stance_foot_x": m,
      "rule":       {"min_step_length": m, "min_hip_height": m},
      "tolerances": {"rtol": …, "atol": …, "tol": …, "max_iterations": …},
      "library":    {"file": "lib.npz"} | {"spec": {LibrarySpec fields}},
      "planning":   {"planner": …, "cost": …, "start": {…}, "goal": {…}, …},
      "title": "shown in exports"
    }

    CONSTRAINT = {"kind": "gait", "name": "flat" | "slope"}
               | {"kind": "bezier", "coefficients": [ϑ0 … ϑn], "theta0": θ0, "thetaf": θf}
               | {"kind": "step", "step_length": m, "height_change": m, "slope_start": …,
                  "slope_end": …, "shape_points": […], "degree": n}
               | {"kind": "linear", "slope": …, "offset": rad, "theta0": θ0, "thetaf": θf}
"""

from __future__ import annotations

import json
import math
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

from gaitcore import (
    GAIT_NAMES,
    BezierConstraint,
    CompassGait,
    Constraint,
    ConstraintController,
    GaitStatus,
    GuardRule,
    LinearConstraint,
    Terrain,
    fixed_point,
    from_drake,
    generate_terrain,
    hzd_gait,
    impact_factor,
    step_constraint,
    terrain_from_dict,
    zero_dynamics,
)

SCENARIO_KEYS = ("model", "terrain", "state", "controller", "steps", "t_max", "sample_dt",
                 "stance_foot_x", "rule", "tolerances", "library", "planning", "title")
PRESETS: dict[str, Callable[[], CompassGait]] = {
    "seed": CompassGait.seed, "goswami": CompassGait.goswami,
    "heavy_hip": CompassGait.heavy_hip}


class ScenarioError(ValueError):
    """A malformed scenario; the message names the field."""


def fail(path: str, message: str) -> ScenarioError:
    return ScenarioError(f"{path}: {message}")


def load(path: str | Path | None) -> dict[str, Any]:
    """The scenario object in ``path`` ({} for None), checked for unknown keys."""
    if path is None:
        return {}
    return section(read_json(path, "--scenario"), "scenario", SCENARIO_KEYS)


#: Largest scenario file read [bytes]: a scenario is a few kB; ``/dev/zero`` is endless.
MAX_SCENARIO_BYTES = 16 << 20


def read_json(path: str | Path, flag: str) -> Any:
    """The JSON value in the file ``path`` (NaN and Infinity refused; at most
    :data:`MAX_SCENARIO_BYTES`; nesting deeper than Python's recursion limit refused)."""
    try:
        with open(path, "rb") as f:
            data = f.read(MAX_SCENARIO_BYTES + 1)
    except OSError as exc:
        raise ScenarioError(f"{flag}: cannot read {path}: {exc.strerror}") from exc
    if len(data) > MAX_SCENARIO_BYTES:
        raise ScenarioError(f"{flag}: {path} is larger than {MAX_SCENARIO_BYTES >> 20} MiB; "
                            "a scenario is a small JSON file")
    try:
        text = data.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise ScenarioError(f"{flag}: {path} is not UTF-8 text (byte {exc.start})") from exc

    def no_constant(name: str) -> None:
        raise ScenarioError(f"{flag}: {path}: {name} is not a number (only finite numbers)")

    try:
        return json.loads(text, parse_constant=no_constant)
    except RecursionError as exc:
        raise ScenarioError(f"{flag}: {path} is nested too deeply to be a scenario") from exc
    except json.JSONDecodeError as exc:
        raise ScenarioError(f"{flag}: {path} is not valid JSON: {exc.msg} at line "
                            f"{exc.lineno}, column {exc.colno}") from exc


def section(raw: Any, path: str, keys: tuple[str, ...]) -> dict[str, Any]:
    """``raw`` as a dict with only ``keys``."""
    if not isinstance(raw, dict):
        raise fail(path, f"must be a JSON object, got {type(raw).__name__}")
    unknown = sorted(set(raw) - set(keys))
    if unknown:
        raise fail(path, f"unknown field {unknown[0]!r}; allowed: {', '.join(keys)}")
    return raw


def number(raw: Any, path: str) -> float:
    if isinstance(raw, bool) or not isinstance(raw, (int, float)) or not math.isfinite(raw):
        raise fail(path, f"must be a finite number, got {raw!r}")
    return float(raw)


def integer(raw: Any, path: str) -> int:
    if isinstance(raw, bool) or not isinstance(raw, int):
        raise fail(path, f"must be an integer, got {raw!r}")
    return raw


def numbers(raw: Any, path: str, n: int | None = None) -> list[float]:
    if not isinstance(raw, list) or (n is not None and len(raw) != n):
        raise fail(path, f"must be a list of {n or 'some'} numbers, got {raw!r}")
    return [number(v, f"{path}[{i}]") for i, v in enumerate(raw)]


def optional(raw: dict[str, Any], key: str, path: str, kind: Callable[[Any, str], Any]) -> Any:
    """``kind(raw[key])`` or None when absent or null."""
    value = raw.get(key)
    return None if value is None else kind(value, f"{path}.{key}")


def checked(path: str, build: Callable[[], Any]) -> Any:
    """``build()``, with gaitcore's ValueError prefixed by the field's path."""
    try:
        return build()
    except ScenarioError:
        raise
    except (ValueError, TypeError) as exc:
        raise fail(path, str(exc)) from exc


# -- model and terrain -------------------------------------------------------------------
def model(raw: Any, path: str = "model") -> CompassGait:
    if raw is None:
        return CompassGait.goswami()
    if isinstance(raw, str):
        if raw not in PRESETS:
            raise fail(path, f"preset must be one of {', '.join(PRESETS)}, got {raw!r}")
        return PRESETS[raw]()
    fields = tuple(CompassGait.__dataclass_fields__)
    params = section(raw, path, fields)
    return checked(path, lambda: CompassGait(**{k: number(v, f"{path}.{k}")
                                                for k, v in params.items()}))


def terrain(raw: Any, path: str = "terrain") -> Terrain:
    if raw is None:
        return terrain_from_dict({"kind": "flat"})
    if not isinstance(raw, dict):
        raise fail(path, f"must be a JSON object, got {type(raw).__name__}")
    if "generator" in raw:
        params = {k: v for k, v in raw.items() if k != "generator"}
        return checked(path, lambda: generate_terrain(raw["generator"], **params))
    return checked(path, lambda: terrain_from_dict(raw))


# -- constraints and controllers ---------------------------------------------------------
_CONSTRAINT_KEYS = {
    "gait": ("kind", "name"),
    "bezier": ("kind", "coefficients", "theta0", "thetaf"),
    "linear": ("kind", "slope", "offset", "theta0", "thetaf"),
    "step": ("kind", "step_length", "height_change", "previous_step_length",
             "previous_height_change", "slope_start", "slope_end", "shape_points", "degree"),
}


def constraint(raw: Any, walker: CompassGait, path: str) -> Constraint:
    kind = raw.get("kind") if isinstance(raw, dict) else None
    if kind not in _CONSTRAINT_KEYS:
        raise fail(f"{path}.kind", f"must be one of {', '.join(_CONSTRAINT_KEYS)}, got {kind!r}")
    spec = section(raw, path, _CONSTRAINT_KEYS[kind])
    args = {k: v for k, v in spec.items() if k != "kind"}
    if kind == "gait":
        name = args.get("name")
        if name not in GAIT_NAMES:
            raise fail(f"{path}.name", f"must be one of {', '.join(GAIT_NAMES)}, got {name!r}")
        return hzd_gait(name).constraint
    if kind == "bezier":
        return checked(path, lambda: BezierConstraint(**args))
    if kind == "linear":
        return checked(path, lambda: LinearConstraint(**args))
    if "step_length" not in args:
        raise fail(f"{path}.step_length", "missing: the step's horizontal length [m]")
    return checked(path, lambda: step_constraint(walker, **args))


def controller(raw: Any, walker: CompassGait, path: str = "controller"
               ) -> ConstraintController | None:
    """None for the passive walker, else the VHC controller."""
    if raw is None or (isinstance(raw, dict) and raw.get("kind") == "passive"):
        if raw is not None:
            section(raw, path, ("kind",))
        return None
    if not isinstance(raw, dict) or raw.get("kind") != "vhc":
        raise fail(f"{path}.kind", f"must be 'passive' or 'vhc', got {_kind(raw)!r}")
    spec = section(raw, path, ("kind", "constraint", "kp", "kd", "u_max"))
    if "constraint" not in spec:
        raise fail(f"{path}.constraint", "missing: the virtual constraint to enforce")
    curve = constraint(spec["constraint"], walker, f"{path}.constraint")
    gains: dict[str, Any] = {k: number(spec[k], f"{path}.{k}") for k in ("kp", "kd") if k in spec}
    u_max = optional(spec, "u_max", path, number)
    return checked(path, lambda: ConstraintController(walker, curve, u_max=u_max, **gains))


def _kind(raw: Any) -> Any:
    return raw.get("kind") if isinstance(raw, dict) else raw


# -- the initial state -------------------------------------------------------------------
def state(raw: Any, walker: CompassGait, control: ConstraintController | None,
          path: str = "state") -> tuple[np.ndarray, np.ndarray]:
    """The initial state in seed coordinates ``(q, q̇)``."""
    if raw is None:
        raise fail(path, "missing: give it in the scenario or with --q/--dq, --drake or "
                         "--on-constraint")
    if not isinstance(raw, dict):
        raise fail(path, f"must be a JSON object, got {type(raw).__name__}")
    if "on_constraint" in raw:
        spec = section(raw, path, ("on_constraint", "z0"))
        if spec["on_constraint"] is not True:
            raise fail(f"{path}.on_constraint", "must be true (or leave it out)")
        if control is None:
            raise fail(path, "on_constraint needs a controller of kind 'vhc' (the constraint "
                             "to start on)")
        z0 = optional(spec, "z0", path, number)
        return on_constraint(walker, control.constraint, z0, path)
    convention = raw.get("convention", "seed")
    if convention == "drake":
        spec = section(raw, path, ("convention", "x"))
        return checked(path, lambda: from_drake(np.array(numbers(spec.get("x"), f"{path}.x",
                                                                 4))))
    if convention != "seed":
        raise fail(f"{path}.convention", f"must be 'seed' or 'drake', got {convention!r}")
    spec = section(raw, path, ("convention", "q", "dq"))
    return (np.array(numbers(spec.get("q"), f"{path}.q", 2)),
            np.array(numbers(spec.get("dq"), f"{path}.dq", 2)))


def on_constraint(walker: CompassGait, curve: Constraint, z0: float | None, path: str
                  ) -> tuple[np.ndarray, np.ndarray]:
    """``q = Φ(θ0)``, ``q̇ = Φ'(θ0) √z0``; ``z0`` defaults to the restricted fixed point
    ``Z*`` of the constraint repeated every step."""
    if z0 is None:
        zd = checked(path, lambda: zero_dynamics(walker, curve, num=1001))
        fp = fixed_point(zd, impact_factor(walker, curve, curve))
        if fp.status not in (GaitStatus.STABLE, GaitStatus.UNSTABLE):
            raise fail(f"{path}.z0", f"needed: the constraint has no periodic speed to start "
                                     f"from ({fp.message})")
        z0 = fp.z_star
    if z0 <= 0.0:
        raise fail(f"{path}.z0", f"must be > 0 (it is θ̇0² [rad²/s²]), got {z0}")
    return curve.state(curve.theta0, math.sqrt(z0))


# -- run options -------------------------------------------------------------------------
def simulate_options(raw: dict[str, Any]) -> dict[str, Any]:
    """Keyword arguments of ``gaitcore.hybrid.simulate`` from the scenario's top level."""
    out: dict[str, Any] = {}
    if raw.get("steps") is not None:
        out["steps"] = integer(raw["steps"], "steps")
    for key in ("t_max", "stance_foot_x"):
        if raw.get(key) is not None:
            out[key] = number(raw[key], key)
    if "sample_dt" in raw:  # null keeps impact states only
        out["sample_dt"] = optional(raw, "sample_dt", "scenario", number)
    if raw.get("rule") is not None:
        rule = section(raw["rule"], "rule", ("min_step_length", "min_hip_height"))
        # mypy matches ** of floats against every field, check_swing_path (a bool) too.
        out["rule"] = checked("rule", lambda: GuardRule(
            **{k: number(v, f"rule.{k}") for k, v in rule.items()}))  # type: ignore[arg-type]
    return out | tolerances(raw, ("rtol", "atol"))


def tolerances(raw: dict[str, Any], keys: tuple[str, ...]) -> dict[str, Any]:
    """The ``tolerances`` entries among ``keys`` (``max_iterations`` an integer)."""
    tol = section(raw.get("tolerances") or {}, "tolerances",
                  ("rtol", "atol", "tol", "max_iterations"))
    out: dict[str, Any] = {}
    for key in keys:
        if tol.get(key) is not None:
            kind = integer if key == "max_iterations" else number
            out[key] = kind(tol[key], f"tolerances.{key}")
    return out
