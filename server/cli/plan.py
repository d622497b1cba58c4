"""``gait-explorer library build`` and ``gait-explorer plan``: motion primitives [MU13].

A library is built from a :class:`gaitcore.LibrarySpec` (a JSON object of its fields,
flags overriding them) and saved as ``.npz``. ``plan`` reads the scenario's
``planning`` section::

    "planning": {
      "planner": "best_first_viability",   "cost": "steps",
      "start": {"x": -0.9, "step_length": 0.3, "height_change": 0.0, "z": θ̇⁺² (optional)},
      "goal": {"x": 3.0, "steps": null},
      "max_nodes": 200000, "time_limit": 5.0, "z_resolution": 0.01, "heuristic_weight": 2.0,
      "rules": {"edge_margin": m, "clearance": m, "min_step_length": m,
                "height_tolerance": m},
      "execute": false
    }

and plans over the scenario's terrain with ``library.file`` (or ``--library``), or with
a library built from ``library.spec``.
"""

from __future__ import annotations

import argparse
import dataclasses
import math
import zipfile
from typing import Any

import numpy as np

from gaitcore import (
    COSTS,
    PLANNERS,
    FootholdRules,
    Goal,
    LibrarySpec,
    Plan,
    PlanStart,
    PrimitiveLibrary,
    build_library,
    execute,
    plan,
)
from server.cli import scenario as sc
from server.cli.output import ProgressBar, output_format, status, to_csv, to_json, write

SPEC_FIELDS = tuple(f.name for f in dataclasses.fields(LibrarySpec))
PLANNING_KEYS = ("planner", "cost", "start", "goal", "max_nodes", "time_limit",
                 "z_resolution", "heuristic_weight", "rules", "execute")
PLAN_COLUMNS = ("step", "primitive", "shape", "foothold_x", "foothold_y", "step_length",
                "height_change", "z_plus", "z_minus", "energy", "step_time")


# -- library build -----------------------------------------------------------------------
def library_spec(raw: Any, path: str) -> LibrarySpec:
    spec = dict(sc.section(raw or {}, path, SPEC_FIELDS))
    for key in ("shapes", "pairs"):
        if spec.get(key) is not None:
            if not isinstance(spec[key], list):
                raise sc.fail(f"{path}.{key}", "must be a list of [a, b] pairs")
            spec[key] = tuple(tuple(sc.numbers(v, f"{path}.{key}[{i}]", 2))
                              for i, v in enumerate(spec[key]))
    for key in ("step_lengths", "height_changes"):
        if key in spec:
            spec[key] = tuple(sc.numbers(spec[key], f"{path}.{key}"))
    return sc.checked(path, lambda: LibrarySpec(**spec))


def _spec_source(args: argparse.Namespace) -> tuple[dict[str, Any], Any, str]:
    """The spec object, the model entry and the spec's path for messages."""
    if args.spec is not None and args.scenario is not None:
        raise sc.ScenarioError("--spec: give --spec or --scenario, not both")
    if args.scenario is not None:
        raw = sc.load(args.scenario)
        lib = sc.section(raw.get("library") or {}, "library", ("file", "spec"))
        return dict(lib.get("spec") or {}), raw.get("model"), "library.spec"
    if args.spec is not None:
        raw = dict(sc.section(sc.read_json(args.spec, "--spec"), "spec", (*SPEC_FIELDS, "model")))
        return raw, raw.pop("model", None), "spec"
    return {}, None, "spec"


def cmd_library_build(args: argparse.Namespace) -> int:
    spec_raw, model_raw, path = _spec_source(args)
    flags = {"step_lengths": args.step_lengths, "height_changes": args.height_changes,
             "slope_end": args.slope_end, "touchdown_descent": args.touchdown_descent,
             "u_max": args.u_max, "mu": args.mu,
             "min_normal_force": args.min_normal_force, "grid": args.grid,
             "shapes": [list(s) for s in args.shape] if args.shape else None}
    spec_raw.update({k: v for k, v in flags.items() if v is not None})
    if not args.output.endswith(".npz"):
        raise sc.ScenarioError(f"--output: a library is a .npz file, got {args.output!r}")
    walker = sc.model(args.model if args.model is not None else model_raw)
    spec = library_spec(spec_raw, path)
    bar = None if args.no_progress else ProgressBar("primitives")
    lib = sc.checked(path, lambda: build_library(walker, spec, workers=args.workers,
                                                 progress=bar))
    try:
        lib.save(args.output)
    except OSError as exc:
        raise ValueError(f"--output: cannot write {args.output}: {exc.strerror}") from exc
    feasible = int(lib.feasible.sum())
    status("library build", "built" if feasible else "empty",
           f"{len(lib)} primitives ({feasible} feasible) over {len(lib.configurations)} "
           f"configurations; wrote {args.output}")
    return 0 if feasible else 1


# -- plan --------------------------------------------------------------------------------
def _library(raw: dict[str, Any], args: argparse.Namespace) -> PrimitiveLibrary:
    lib = sc.section(raw.get("library") or {}, "library", ("file", "spec"))
    file = args.library if args.library is not None else lib.get("file")
    if file is not None:
        try:
            return PrimitiveLibrary.load(file)
        except (OSError, KeyError, ValueError, TypeError, EOFError, zipfile.BadZipFile) as exc:
            # A .npy renamed .npz, an extra or missing array: not this library format.
            raise sc.ScenarioError(f"library.file: cannot load {file}: not a primitive "
                                   f"library ({type(exc).__name__}: {exc})") from exc
    spec = library_spec(lib.get("spec"), "library.spec")
    walker = sc.model(raw.get("model"))
    return sc.checked("library.spec", lambda: build_library(walker, spec, workers=args.workers))


def _start(raw: Any, lib: PrimitiveLibrary, path: str = "planning.start") -> PlanStart:
    spec = sc.section(raw or {}, path, ("x", "step_length", "height_change", "z"))
    x = sc.number(spec.get("x", 0.0), f"{path}.x")
    length = sc.number(spec.get("step_length", float(lib.configurations[0, 0])),
                       f"{path}.step_length")
    height = sc.number(spec.get("height_change", 0.0), f"{path}.height_change")
    c = lib.configuration_of(length, height)
    if c is None:
        raise sc.fail(path, f"({length}, {height}) m is not a configuration of the library: "
                            f"{lib.configurations.tolist()}")
    z = sc.optional(spec, "z", path, sc.number)
    return PlanStart(x=x, configuration=c, z=periodic_speed(lib, c, path) if z is None else z)


def periodic_speed(lib: PrimitiveLibrary, c: int, path: str) -> float:
    """The middle of the intersection of the periodic primitives' intervals at ``c``."""
    k = np.flatnonzero((lib.start == c) & (lib.end == c) & lib.feasible)
    lo, hi = (float(lib.z_lo[k].max()), float(lib.z_hi[k].min())) if k.size else (1, 0)
    if not lo <= hi or not math.isfinite(hi):
        raise sc.fail(f"{path}.z", "needed: the periodic primitives of this configuration "
                                   "share no entry speed")
    return 0.5 * (lo + hi)


def _options(p: dict[str, Any], path: str = "planning") -> dict[str, Any]:
    out: dict[str, Any] = {}
    for key, kind in (("planner", str), ("cost", str), ("max_nodes", sc.integer),
                      ("time_limit", sc.number), ("z_resolution", sc.number),
                      ("heuristic_weight", sc.number)):
        if p.get(key) is not None:
            out[key] = p[key] if kind is str else kind(p[key], f"{path}.{key}")
    if out.get("planner", PLANNERS[0]) not in PLANNERS:
        raise sc.fail(f"{path}.planner", f"must be one of {', '.join(PLANNERS)}, got "
                                         f"{out['planner']!r}")
    if out.get("cost", COSTS[0]) not in COSTS:
        raise sc.fail(f"{path}.cost", f"must be one of {', '.join(COSTS)}, got {out['cost']!r}")
    if p.get("rules") is not None:
        names = tuple(f.name for f in dataclasses.fields(FootholdRules))
        rules = sc.section(p["rules"], f"{path}.rules", names)
        out["rules"] = FootholdRules(**{k: sc.number(v, f"{path}.rules.{k}")
                                        for k, v in rules.items()})
    return out


def _goal(raw: Any, path: str = "planning.goal") -> Goal:
    spec = sc.section(raw or {}, path, ("x", "steps"))
    goal = Goal(x=sc.optional(spec, "x", path, sc.number),
                steps=sc.optional(spec, "steps", path, sc.integer))
    if goal.x is None and goal.steps is None:
        raise sc.fail(path, "needs an x to reach [m] or a number of steps")
    return goal


def plan_body(p: Plan, lib: PrimitiveLibrary) -> dict[str, Any]:
    ends = lib.end[p.primitives]
    return {
        "status": p.status.value, "message": p.message, "ok": p.ok, "planner": p.planner,
        "cost_kind": p.cost_kind, "cost": p.cost, "steps": p.steps,
        "total_time": p.total_time, "nodes_expanded": p.nodes_expanded,
        "wall_time": p.wall_time, "entry_interval": list(p.entry_interval),
        "primitives": p.primitives.tolist(), "shapes": lib.shape[p.primitives].tolist(),
        "configurations": lib.configurations[ends].tolist(),
        "footholds": p.footholds.tolist(), "z_plus": p.z_plus.tolist(),
        "z_minus": p.z_minus.tolist(), "energy": p.energy.tolist(),
        "step_times": p.step_times.tolist(),
        "constraints": [{"kind": "bezier", "coefficients": lib.coefficients[k].tolist(),
                         "theta0": float(lib.theta0[k]), "thetaf": float(lib.thetaf[k])}
                        for k in p.primitives],
    }


def plan_table(p: Plan, lib: PrimitiveLibrary) -> np.ndarray:
    ends = lib.end[p.primitives]
    return np.column_stack([np.arange(p.steps), p.primitives, lib.shape[p.primitives],
                            p.footholds[1:], lib.configurations[ends], p.z_plus, p.z_minus,
                            p.energy, p.step_times]).reshape(p.steps, len(PLAN_COLUMNS))


def cmd_plan(args: argparse.Namespace) -> int:
    raw = dict(sc.load(args.scenario))
    if args.terrain is not None:
        raw["terrain"] = args.terrain
    p_raw = dict(sc.section(raw.get("planning") or {}, "planning", PLANNING_KEYS))
    for key in ("planner", "cost", "max_nodes", "time_limit"):
        if getattr(args, key) is not None:
            p_raw[key] = getattr(args, key)
    if args.goal_x is not None or args.goal_steps is not None:
        p_raw["goal"] = {"x": args.goal_x, "steps": args.goal_steps}
    ground = sc.terrain(raw.get("terrain"))
    lib = _library(raw, args)
    start, goal, options = _start(p_raw.get("start"), lib), _goal(p_raw.get("goal")), _options(
        p_raw)
    result = sc.checked("planning", lambda: plan(lib, ground, start, goal, **options))
    body = plan_body(result, lib)
    ok = result.ok
    if args.execute or p_raw.get("execute") is True:
        direct = {k: v for k, v in options.items() if k in ("planner", "cost", "rules")}
        rest = {k: v for k, v in options.items() if k not in direct}
        run = sc.checked("planning", lambda: execute(lib, ground, start, goal, sample_dt=None,
                                                     plan_options=rest, **direct))
        body["execution"] = {"status": run.status.value, "message": run.message,
                             "ok": run.ok, "max_speed_error": run.max_speed_error,
                             "footholds": run.footholds.tolist()}
        ok = ok and run.ok
        status("plan", f"executed {run.status.value}", run.message)
    if output_format(args.format, args.output) == "csv":
        write(to_csv(PLAN_COLUMNS, plan_table(result, lib)), args.output)
    else:
        write(to_json(body), args.output)
    status("plan", result.status.value, result.message)
    return 0 if ok else 1


def add_commands(sub: argparse._SubParsersAction, epilog: str) -> None:
    fmt = argparse.RawDescriptionHelpFormatter
    lib = sub.add_parser("library", help="motion-primitive libraries",
                         description="Motion-primitive libraries [MU13].")
    lib_sub = lib.add_subparsers(dest="library_command", required=True)
    p = lib_sub.add_parser("build", help="design and analyse a library, write it as .npz",
                           description="Design every primitive between the spec's foot "
                                       "configurations, analyse its zero dynamics and write "
                                       "the library as .npz (progress on stderr).",
                           epilog=epilog, formatter_class=fmt)
    g = p.add_argument_group("spec (flags override the file's fields)")
    g.add_argument("--spec", metavar="FILE", help="JSON object of LibrarySpec fields "
                   "(step_lengths, height_changes, slope_end, touchdown_descent, shapes, "
                   "u_max, mu, "
                   "min_normal_force, grid, min_step_length, pairs) and optionally model")
    g.add_argument("--scenario", metavar="FILE", help="or a scenario: its model and "
                                                      "library.spec")
    g.add_argument("--model", metavar="NAME", help=f"walker preset: {', '.join(sc.PRESETS)} "
                   "(default: goswami; the planning examples use heavy_hip)")
    g.add_argument("--step-lengths", nargs="+", type=float, metavar="M",
                   help="horizontal foot displacements of the configurations [m], "
                        "increasing, each < 2 leg lengths")
    g.add_argument("--height-changes", nargs="+", type=float, metavar="M",
                   help="vertical foot displacements [m], increasing")
    g.add_argument("--shape", nargs=2, type=float, action="append", metavar=("A", "B"),
                   help="offsets of the two inner Bézier coefficients [rad], one primitive "
                        "per shape (repeat for several)")
    g.add_argument("--slope-end", type=float, metavar="SLOPE",
                   help="φ'(θf) of every primitive [–] when the spec's touchdown_descent is "
                        "null (default −1.5)")
    g.add_argument("--touchdown-descent", type=float, metavar="RATIO",
                   help="vertical over horizontal speed of the swing foot landing, in [0, 2]; "
                        "sets each landing configuration's φ'(θf) (default 0.2)")
    g.add_argument("--u-max", type=float, metavar="NM", help="hip torque limit [N·m]")
    g.add_argument("--mu", type=float, help="friction coefficient [–]")
    g.add_argument("--min-normal-force", type=float, metavar="N",
                   help="least stance-foot normal force [N] (default 0)")
    g.add_argument("--grid", type=int, metavar="N",
                   help="zero-dynamics grid points per primitive, 51–5001 (default 401)")
    g = p.add_argument_group("run and output")
    g.add_argument("--workers", type=int, metavar="N", help="processes (default: all cores)")
    g.add_argument("--output", "-o", metavar="FILE.npz", required=True,
                   help="the library file to write")
    g.add_argument("--no-progress", action="store_true", help="no progress bar on stderr")
    p.set_defaults(run=cmd_library_build)

    p = sub.add_parser("plan", help="plan footsteps over a terrain with a library",
                       description="Plan footsteps with motion primitives over the "
                                   "scenario's terrain (no ODE integrated); with --execute "
                                   "also walk it with receding-horizon replanning in the "
                                   "full simulation.", epilog=epilog, formatter_class=fmt)
    g = p.add_argument_group("scenario (flags override the file's fields)")
    g.add_argument("--scenario", metavar="FILE", help="JSON scenario with terrain, library "
                   "and planning (examples/scenarios/blocks_plan.json)")
    g.add_argument("--library", metavar="FILE.npz", help="a library from `library build` "
                   "(default: library.file, else one built from library.spec)")
    g.add_argument("--terrain", metavar="JSON", type=_json_arg, help="terrain as JSON")
    g.add_argument("--planner", help=f"one of {', '.join(PLANNERS)} (default greedy)")
    g.add_argument("--cost", help=f"one of {', '.join(COSTS)} (default steps)")
    g.add_argument("--goal-x", type=float, metavar="M", help="reach this stance-foot x [m]")
    g.add_argument("--goal-steps", type=int, metavar="N", help="or walk this many steps")
    g.add_argument("--max-nodes", type=int, metavar="N", help="expansions at most "
                                                              "(default 200000)")
    g.add_argument("--time-limit", type=float, metavar="S", help="wall-clock limit of the "
                                                                 "search [s] (default 5)")
    g.add_argument("--execute", action="store_true", help="also walk the plan in the full "
                   "simulation, replanning after every step")
    g.add_argument("--workers", type=int, metavar="N",
                   help="processes when building the library from library.spec")
    g = p.add_argument_group("output")
    g.add_argument("--output", "-o", metavar="FILE", help="write here (default: stdout)")
    g.add_argument("--format", choices=("json", "csv"),
                   help="json (default) or csv: one row per step (csv for .csv outputs)")
    p.set_defaults(run=cmd_plan)


def _json_arg(text: str) -> dict[str, Any]:
    from server.cli.walk import _json_object

    return _json_object(text)
