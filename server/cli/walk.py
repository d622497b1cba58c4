"""``gait-explorer simulate``, ``limit-cycle`` and ``export``: one walk from a scenario.

A scenario is the REST API's request body (:mod:`server.cli.scenario`), run by the API's
own task (:mod:`server.compute.tasks.walks`). Flags override the scenario's fields;
without ``--scenario`` the flags are the scenario. The JSON written is the body of the
REST API's result (``POST /api/simulate``, ``POST /api/limit-cycle``) without its
``result_id``; the CSV is the result's table.
"""

from __future__ import annotations

import argparse
import contextlib
import json
import sys
from typing import Any

from gaitcore import WALKERS, WalkStatus
from server.api.convert import Output
from server.cli import scenario as sc
from server.cli.output import (
    FORMATS,
    output_format,
    status,
    to_json,
    write,
    write_bytes,
)
from server.compute.tasks import walks


def add_walk_arguments(parser: argparse.ArgumentParser, *, guess: bool = False) -> None:
    """The scenario file and the flags that override its fields."""
    what = "guess of the post-impact fixed point" if guess else "initial state"
    g = parser.add_argument_group("scenario (flags override the file's fields)")
    g.add_argument("--scenario", metavar="FILE", help="JSON scenario file: the body of "
                   "POST /api/simulate (or /api/limit-cycle), as the browser exports it "
                   "(`python -m pydoc server.cli.scenario`; examples/scenarios/*.json)")
    g.add_argument("--model", metavar="NAME", help=f"walker preset: {', '.join(WALKERS)} "
                   "(default: goswami; compass parameters, links or a URDF only in the "
                   "file)")
    g.add_argument("--terrain", metavar="JSON", type=_json_object,
                   help='terrain as JSON, e.g. \'{"kind": "slope", "angle": 0.0525}\' or '
                        '\'{"generator": "stairs", "step_height": 0.02}\' (default: flat)')
    g.add_argument("--slope", metavar="RAD", type=float,
                   help="shorthand for a constant slope of this angle [rad], positive "
                        "descending")
    g.add_argument("--q", nargs="+", type=float, metavar="Q",
                   help=f"{what}: the walker's n coordinates [rad] (with --dq); the "
                        "compass gait's are the seed's stance angle from the ground and "
                        "swing angle relative to the stance leg")
    g.add_argument("--dq", nargs="+", type=float, metavar="DQ",
                   help="their n rates [rad/s] (with --q)")
    g.add_argument("--drake", nargs=4, type=float, metavar="X",
                   help=f"{what} as Drake's [θ_st, θ_sw, θ̇_st, θ̇_sw] [rad, rad/s] (a "
                        "compass gait's only)")
    g.add_argument("--on-constraint", action="store_true",
                   help="start on the controller's constraint at its θ0 (needs a vhc "
                        "or hzd controller, e.g. --gait)")
    g.add_argument("--z0", type=float, metavar="RAD2/S2",
                   help="with --on-constraint: the entry speed θ̇0² [rad²/s²] (default: "
                        "the constraint's periodic speed Z*)")
    g.add_argument("--gait", metavar="NAME",
                   help="a vhc controller holding the named HZD gait's constraint (flat, "
                        "slope); designed for the goswami walker")
    g.add_argument("--kp", type=float, metavar="GAIN",
                   help="the scenario's controller's kp: vhc or hzd gain on y [1/s²], "
                        "joint_pd [N·m/rad], every motor")
    g.add_argument("--kd", type=float, metavar="GAIN",
                   help="its kd: on ẏ [1/s] (vhc, hzd), [N·m·s/rad] (joint_pd)")
    g.add_argument("--u-max", type=float, metavar="NM", help="its torque limit [N·m], "
                                                             "every motor")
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


def scenario(args: argparse.Namespace, kind: str = "simulate") -> dict[str, Any]:
    """The scenario file's body (as a ``kind`` request) with the flags applied."""
    raw = dict(sc.load(args.scenario))
    if kind == "limit_cycle":
        raw = sc.as_limit_cycle(raw)
    if args.model is not None:
        raw["model"] = args.model
    if args.terrain is not None:
        raw["terrain"] = args.terrain
    if args.slope is not None:
        raw["terrain"] = {"kind": "slope", "angle": args.slope}
    _state_flags(raw, args, "guess" if kind == "limit_cycle" else "state")
    _controller_flags(raw, args)
    names = ("steps", "t_max", "sample_dt", "rtol", "atol") if kind == "simulate" else (
        "rtol", "atol", "tol", "max_iterations")
    raw.update({k: getattr(args, k) for k in names if getattr(args, k, None) is not None})
    if args.impacts_only and kind == "simulate":
        raw["sample_dt"] = None
    return raw


def _state_flags(raw: dict[str, Any], args: argparse.Namespace, key: str) -> None:
    """``--q/--dq``, ``--drake`` (the ``key`` state) or ``--on-constraint``/``--z0``."""
    given = [name for name, on in (("--q/--dq", args.q is not None or args.dq is not None),
                                   ("--drake", args.drake is not None),
                                   ("--on-constraint", args.on_constraint)) if on]
    if len(given) > 1:
        raise sc.ScenarioError(f"{given[0]}: give one initial state, not also {given[1]}")
    if (args.on_constraint or args.z0 is not None) and key == "guess":
        raise sc.ScenarioError("--on-constraint: a limit-cycle search starts from a guess "
                               "state (--q/--dq or --drake)")
    if args.q is not None or args.dq is not None:
        if args.q is None or args.dq is None:
            raise sc.ScenarioError("--q/--dq: give both")
        raw.pop("start", None)
        raw[key] = {"convention": "seed", "q": args.q, "dq": args.dq}
    elif args.drake is not None:
        raw.pop("start", None)
        raw[key] = {"convention": "drake", "x": args.drake}
    elif args.on_constraint:
        raw.pop("state", None)
        raw["start"] = {"on_constraint": True}
    if args.z0 is not None:
        if not isinstance(raw.get("start"), dict):
            raise sc.ScenarioError("--z0: only with a start on the constraint (--on-constraint)")
        raw["start"] = {**raw["start"], "z0": args.z0}


#: The controller kinds --kp, --kd and --u-max set the gains of.
GAIN_KINDS = ("vhc", "hzd", "joint_pd")


def _controller_flags(raw: dict[str, Any], args: argparse.Namespace) -> None:
    if args.gait is not None:
        ctrl = raw.get("controller")
        old: dict[str, Any] = ctrl if isinstance(ctrl, dict) else {}
        gains = {k: v for k, v in old.items() if k in ("kp", "kd", "u_max")}
        raw["controller"] = {"kind": "vhc", "constraint": {"kind": "gait", "name": args.gait},
                             **gains}
    gains = {k: getattr(args, k) for k in ("kp", "kd", "u_max") if getattr(args, k) is not None}
    if gains:
        ctrl = raw.get("controller")
        if not (isinstance(ctrl, dict) and ctrl.get("kind") in GAIN_KINDS):
            raise sc.ScenarioError(f"--{next(iter(gains)).replace('_', '-')}: only with a "
                                   "vhc, hzd or joint_pd controller (in the scenario or "
                                   "--gait)")
        raw["controller"] = {**ctrl, **gains}


def run_simulation(args: argparse.Namespace) -> Output:
    """The scenario's walk, by the API's own request model and task."""
    body = sc.request(scenario(args), "simulate")
    return walks.run_simulation(*body.task_args("cli"))


def _emit(output: Output, args: argparse.Namespace) -> dict[str, Any]:
    """Write the result (JSON without its ``result_id``, or CSV); its body."""
    body = json.loads(output.json)
    body.pop("result_id", None)
    if output_format(args.format, args.output) == "csv":
        write(output.csv(), args.output)
    else:
        write(to_json(body), args.output)
    return body


def _status(command: str, out: Output) -> None:
    status(command, str(out.summary["status"]), str(out.summary["message"]))


def cmd_simulate(args: argparse.Namespace) -> int:
    out = run_simulation(args)
    body = _emit(out, args)
    _status("simulate", out)
    return 0 if body["ok"] else 1


def cmd_limit_cycle(args: argparse.Namespace) -> int:
    body = sc.request(scenario(args, "limit_cycle"), "limit_cycle")
    out = walks.run_limit_cycle(*body.task_args("cli"))
    body = _emit(out, args)
    _status("limit-cycle", out)
    return 0 if body["converged"] else 1


def cmd_export(args: argparse.Namespace) -> int:
    from server.viz.service import VizService
    from server.viz.viewer import stored_walk

    out = run_simulation(args)
    fmt = args.format or ("viser" if args.output.lower().endswith(".viser") else "html")
    title = args.title or f"{out.summary['status']}: {out.summary['message']}"
    service = VizService()
    # viser prints a banner for its recording server: keep stdout for data.
    with contextlib.redirect_stdout(sys.stderr):
        try:
            export = service.export_viser if fmt == "viser" else service.export_html
            data = export(stored_walk(out), title=str(title), fps=args.fps)
        finally:
            service.stop()
    write_bytes(data, args.output)
    status("export", str(out.summary["status"]), f"{out.summary['message']}; wrote "
                                                 f"{args.output} ({len(data)} bytes, {fmt})")
    return 0 if out.summary["status"] == WalkStatus.STEPS_DONE.value else 1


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
    g.add_argument("--title", help="title shown in the recording (default: the walk's "
                                   "status and message)")
    p.set_defaults(run=cmd_export)
