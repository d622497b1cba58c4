"""``gait-explorer simulate``, ``limit-cycle`` and ``export``: one walk from a scenario.

Flags override the scenario's fields; without ``--scenario`` the flags are the scenario.
The JSON written is the body of the REST API's result (``POST /api/simulate``,
``POST /api/limit-cycle``) without its ``result_id``; the CSV is the result's table.
"""

from __future__ import annotations

import argparse
import contextlib
import json
import sys
from typing import Any

from gaitcore import CompassGait, ConstraintController, Terrain, find_limit_cycle, simulate
from server.cli import scenario as sc
from server.cli.output import (
    FORMATS,
    output_format,
    status,
    to_json,
    write,
    write_bytes,
)


def add_walk_arguments(parser: argparse.ArgumentParser, *, guess: bool = False) -> None:
    """The scenario file and the flags that override its fields."""
    what = "guess of the post-impact fixed point" if guess else "initial state"
    g = parser.add_argument_group("scenario (flags override the file's fields)")
    g.add_argument("--scenario", metavar="FILE", help="JSON scenario file (format: "
                   "`python -m pydoc server.cli.scenario`; examples/scenarios/*.json)")
    g.add_argument("--model", metavar="NAME", help=f"walker preset: {', '.join(sc.PRESETS)} "
                   "(default: goswami; parameters only in the file)")
    g.add_argument("--terrain", metavar="JSON", type=_json_object,
                   help='terrain as JSON, e.g. \'{"kind": "slope", "angle": 0.0525}\' or '
                        '\'{"generator": "stairs", "step_height": 0.02}\' (default: flat)')
    g.add_argument("--slope", metavar="RAD", type=float,
                   help="shorthand for a constant slope of this angle [rad], positive "
                        "descending")
    g.add_argument("--q", nargs=2, type=float, metavar=("Q1", "Q2"),
                   help=f"{what}, seed coordinates: stance angle from the ground, swing "
                        "angle relative to the stance leg [rad] (with --dq)")
    g.add_argument("--dq", nargs=2, type=float, metavar=("DQ1", "DQ2"),
                   help="their rates [rad/s] (with --q)")
    g.add_argument("--drake", nargs=4, type=float, metavar="X",
                   help=f"{what} as Drake's [θ_st, θ_sw, θ̇_st, θ̇_sw] [rad, rad/s]")
    g.add_argument("--on-constraint", action="store_true",
                   help="start on the controller's constraint at its θ0 (needs a vhc "
                        "controller, e.g. --gait)")
    g.add_argument("--z0", type=float, metavar="RAD2/S2",
                   help="with --on-constraint: the entry speed θ̇0² [rad²/s²] (default: "
                        "the constraint's periodic speed Z*)")
    g.add_argument("--gait", metavar="NAME",
                   help="a vhc controller holding the named HZD gait's constraint (flat, "
                        "slope); designed for the goswami walker")
    g.add_argument("--kp", type=float, metavar="1/S2", help="vhc gain on y = q2 − φ(q1) [1/s²]")
    g.add_argument("--kd", type=float, metavar="1/S", help="vhc gain on ẏ [1/s]")
    g.add_argument("--u-max", type=float, metavar="NM", help="vhc torque limit [N·m]")
    g.add_argument("--steps", type=int, metavar="N", help="foot strikes to walk, 1–10000 "
                   "(default 10; limit-cycle: ignored)")
    g.add_argument("--t-max", type=float, metavar="S",
                   help="simulated-time limit [s] (default 10 s a step)")
    g.add_argument("--sample-dt", type=float, metavar="S",
                   help="sampling period of the trajectory [s] (default 0.01)")
    g.add_argument("--impacts-only", action="store_true",
                   help="keep only the states at impacts (no sampling in between)")
    g.add_argument("--rtol", type=float, help="integrator relative tolerance (default 1e-10; "
                                              "limit-cycle 1e-12)")
    g.add_argument("--atol", type=float, help="integrator absolute tolerance (default 1e-12; "
                                              "limit-cycle 1e-13)")


def add_output_arguments(parser: argparse.ArgumentParser) -> None:
    g = parser.add_argument_group("output")
    g.add_argument("--output", "-o", metavar="FILE", help="write here (default: stdout)")
    g.add_argument("--format", choices=FORMATS,
                   help="json (default) or csv (the default for an --output ending .csv)")


def _json_object(text: str) -> dict[str, Any]:
    try:
        value = json.loads(text)
    except json.JSONDecodeError as exc:
        raise argparse.ArgumentTypeError(f"not valid JSON: {exc.msg}") from exc
    if not isinstance(value, dict):
        raise argparse.ArgumentTypeError("must be a JSON object")
    return value


def scenario(args: argparse.Namespace) -> dict[str, Any]:
    """The scenario file's object with the flags applied."""
    raw = dict(sc.load(args.scenario))
    if args.model is not None:
        raw["model"] = args.model
    if args.terrain is not None:
        raw["terrain"] = args.terrain
    if args.slope is not None:
        raw["terrain"] = {"kind": "slope", "angle": args.slope}
    _state_flags(raw, args)
    _controller_flags(raw, args)
    for key in ("steps", "t_max", "sample_dt"):
        if getattr(args, key) is not None:
            raw[key] = getattr(args, key)
    if args.impacts_only:
        raw["sample_dt"] = None
    tol = dict(raw.get("tolerances") or {})
    tol.update({k: getattr(args, k) for k in ("rtol", "atol", "tol", "max_iterations")
                if getattr(args, k, None) is not None})
    if tol:
        raw["tolerances"] = tol
    return raw


def _state_flags(raw: dict[str, Any], args: argparse.Namespace) -> None:
    given = [name for name, on in (("--q/--dq", args.q is not None or args.dq is not None),
                                   ("--drake", args.drake is not None),
                                   ("--on-constraint", args.on_constraint)) if on]
    if len(given) > 1:
        raise sc.ScenarioError(f"{given[0]}: give one initial state, not also {given[1]}")
    if args.q is not None or args.dq is not None:
        if args.q is None or args.dq is None:
            raise sc.ScenarioError("--q/--dq: give both")
        raw["state"] = {"convention": "seed", "q": args.q, "dq": args.dq}
    elif args.drake is not None:
        raw["state"] = {"convention": "drake", "x": args.drake}
    elif args.on_constraint:
        raw["state"] = {"on_constraint": True}
    if args.z0 is not None:
        if not (isinstance(raw.get("state"), dict) and "on_constraint" in raw["state"]):
            raise sc.ScenarioError("--z0: only with a start on the constraint (--on-constraint)")
        raw["state"] = {**raw["state"], "z0": args.z0}


def _controller_flags(raw: dict[str, Any], args: argparse.Namespace) -> None:
    if args.gait is not None:
        old = raw["controller"] if isinstance(raw.get("controller"), dict) else {}
        gains = {k: v for k, v in old.items() if k in ("kp", "kd", "u_max")}
        raw["controller"] = {"kind": "vhc", "constraint": {"kind": "gait", "name": args.gait},
                             **gains}
    gains = {k: getattr(args, k) for k in ("kp", "kd", "u_max") if getattr(args, k) is not None}
    if gains:
        ctrl = raw.get("controller")
        if not (isinstance(ctrl, dict) and ctrl.get("kind") == "vhc"):
            raise sc.ScenarioError(f"--{next(iter(gains)).replace('_', '-')}: only with a vhc "
                                   "controller (in the scenario or --gait)")
        raw["controller"] = {**ctrl, **gains}


def build(raw: dict[str, Any]) -> tuple[CompassGait, Terrain, ConstraintController | None,
                                        tuple[Any, Any]]:
    """Model, terrain, controller and initial seed state of a scenario."""
    walker = sc.model(raw.get("model"))
    ground = sc.terrain(raw.get("terrain"))
    control = sc.controller(raw.get("controller"), walker)
    return walker, ground, control, sc.state(raw.get("state"), walker, control)


def run_simulation(raw: dict[str, Any]):
    walker, ground, control, (q0, dq0) = build(raw)
    options = sc.simulate_options(raw)
    sim = simulate(walker, q0, dq0, terrain=ground, controller=control, **options)
    return sim, walker, ground


def _emit(output, args: argparse.Namespace) -> None:
    if output_format(args.format, args.output) == "csv":
        write(output.csv(), args.output)
    else:
        body = json.loads(output.json)
        body.pop("result_id", None)
        write(to_json(body), args.output)


def cmd_simulate(args: argparse.Namespace) -> int:
    from server.api.convert import simulation_output

    sim, walker, ground = run_simulation(scenario(args))
    _emit(simulation_output(sim, walker, ground, "cli"), args)
    status("simulate", sim.status.value, sim.message)
    return 0 if sim.ok else 1


def cmd_limit_cycle(args: argparse.Namespace) -> int:
    from server.api.convert import limit_cycle_output

    raw = scenario(args)
    walker, ground, control, (q0, dq0) = build(raw)
    options = sc.tolerances(raw, ("rtol", "atol", "tol", "max_iterations"))
    if raw.get("rule") is not None:
        options["rule"] = sc.simulate_options({"rule": raw["rule"]})["rule"]
    cycle = find_limit_cycle(walker, q0, dq0, terrain=ground, controller=control, **options)
    _emit(limit_cycle_output(cycle, walker, ground, "cli"), args)
    status("limit-cycle", cycle.status.value, cycle.message)
    return 0 if cycle.converged else 1


def cmd_export(args: argparse.Namespace) -> int:
    from server.viz.service import VizService

    raw = scenario(args)
    sim, walker, ground = run_simulation(raw)
    fmt = args.format or ("viser" if args.output.lower().endswith(".viser") else "html")
    title = args.title or raw.get("title") or f"{sim.status.value}: {sim.message}"
    service = VizService()
    # viser prints a banner for its recording server: keep stdout for data.
    with contextlib.redirect_stdout(sys.stderr):
        try:
            export = service.export_viser if fmt == "viser" else service.export_html
            data = export(sim, terrain=ground, model=walker, title=str(title), fps=args.fps)
        finally:
            service.stop()
    write_bytes(data, args.output)
    status("export", sim.status.value, f"{sim.message}; wrote {args.output} "
                                       f"({len(data)} bytes, {fmt})")
    return 0 if sim.ok else 1


def add_commands(sub: argparse._SubParsersAction, epilog: str) -> None:
    fmt = argparse.RawDescriptionHelpFormatter
    p = sub.add_parser("simulate", help="walk a scenario in the hybrid simulation",
                       description="Walk a scenario in the hybrid simulation and write its "
                                   "steps, final state and trajectory.",
                       epilog=epilog, formatter_class=fmt)
    add_walk_arguments(p)
    add_output_arguments(p)
    p.set_defaults(run=cmd_simulate)

    p = sub.add_parser("limit-cycle", help="find a periodic gait from a guess",
                       description="Newton's method on the post-impact return map from the "
                                   "scenario's state (flat or sloped terrain): the fixed "
                                   "point, period, step length, eigenvalues and stability.",
                       epilog=epilog, formatter_class=fmt)
    add_walk_arguments(p, guess=True)
    g = p.add_argument_group("Newton's method")
    g.add_argument("--tol", type=float, help="convergence threshold on |P(z) − z| "
                                             "[rad, rad/s] (default 1e-10)")
    g.add_argument("--max-iterations", type=int, metavar="N",
                   help="Newton iterations, 1–200 (default 30)")
    add_output_arguments(p)
    p.set_defaults(run=cmd_limit_cycle)

    p = sub.add_parser("export", help="write a walk as standalone HTML or a .viser file",
                       description="Simulate a scenario and write the walk as one HTML page "
                                   "that plays offline, or as a .viser recording.",
                       epilog=epilog, formatter_class=fmt)
    add_walk_arguments(p)
    g = p.add_argument_group("output")
    g.add_argument("--output", "-o", metavar="FILE", required=True,
                   help="the file to write (.html or .viser)")
    g.add_argument("--format", choices=("html", "viser"),
                   help="default: viser for an --output ending .viser, else html")
    g.add_argument("--fps", type=float, default=30.0, metavar="HZ",
                   help="frames per second of walk time, 1–120 (default 30)")
    g.add_argument("--title", help="title shown in the recording (default: the scenario's "
                                   "title, else the walk's status)")
    p.set_defaults(run=cmd_export)
