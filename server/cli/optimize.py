"""``gait-explorer optimize``: an optimal periodic gait of any walker, on this machine.

The request is the REST API's (``POST /api/gaits/optimize``), loaded into the same
pydantic model, :class:`server.api.schemas.gaits.OptimizeRequest`: a JSON file of its
fields (``--request``), flags overriding them. ``--urdf FILE`` reads a URDF document as
the walker. The JSON written is the API's result (OptimizeResult, without a result id);
the CSV its Bézier coefficients, one row per output. Progress (SLSQP iterations) and the
status go to stderr. Exit 0: an optimal gait; 1: none (infeasible); 2: bad input.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path
from typing import Any

from pydantic import ValidationError

from gaitcore import optimize_gait
from server.api.schemas.gaits import MAX_ITER, OptimizeRequest, OptimizeResult
from server.api.schemas.walker import build_walker
from server.cli.output import FORMATS, output_format, status, to_json, write
from server.compute.tasks.gaits import gait_output

#: Largest --request file read [bytes] (a URDF inside it included).
MAX_REQUEST_BYTES = 1 << 20


def _read(path: str, what: str) -> str:
    p = Path(path)
    if not p.is_file():
        raise ValueError(f"{what}: no such file {path}")
    if p.stat().st_size > MAX_REQUEST_BYTES:
        raise ValueError(f"{what}: {path} is larger than {MAX_REQUEST_BYTES} bytes")
    return p.read_text(encoding="utf-8")


def validation_message(exc: ValidationError) -> str:
    """One sentence per error, each naming the field as the API's 422 does."""
    return "; ".join(f"{'.'.join(str(p) for p in e['loc'])}: "
                     f"{str(e['msg']).removeprefix('Value error, ')}" for e in exc.errors())


def load_request(args: argparse.Namespace) -> OptimizeRequest:
    """The request of ``--request`` with the flags applied."""
    body: dict[str, Any] = {}
    if args.request is not None:
        try:
            body = json.loads(_read(args.request, "--request"))
        except json.JSONDecodeError as exc:
            raise ValueError(f"--request: not JSON ({exc})") from None
        if not isinstance(body, dict):
            raise ValueError("--request must hold a JSON object of the request's fields")
    if args.urdf is not None:
        body["model"] = {"kind": "urdf", "urdf": _read(args.urdf, "--urdf")}
    elif args.model is not None:
        body["model"] = args.model
    for flag in ("speed", "step_length", "cost", "degree", "max_iter"):
        if getattr(args, flag) is not None:
            body[flag] = getattr(args, flag)
    limits = dict(body.get("limits") or {})
    for flag, field in (("mu", "mu"), ("torque_limit", "torque_limit"),
                        ("clearance", "min_clearance")):
        if getattr(args, flag) is not None:
            limits[field] = getattr(args, flag)
    if args.straight_legs:
        limits["min_clearance"] = None
    if limits:
        body["limits"] = limits
    body.pop("time_limit", None)  # the command line runs until done (Ctrl-C stops it)
    try:
        return OptimizeRequest.model_validate_json(json.dumps(body))
    except ValidationError as exc:
        raise ValueError(validation_message(exc)) from None


def _run(args: argparse.Namespace) -> int:
    request = load_request(args)
    walker = build_walker(request.model)
    options = request.options()
    status("optimize", walker.name, f"searching ({options['cost']}, up to "
                                    f"{options['max_iter']} iterations a stage)")
    shown = [0]

    def progress(done: int) -> None:
        if not args.quiet and done >= shown[0] + 10:
            shown[0] = done
            status("optimize", "running", f"{done} iterations")

    gait = optimize_gait(walker, callback=progress, **options)
    result = OptimizeResult.from_core(gait, walker.name, request.cost, "",
                             request.model_dump(mode="json"))
    status("optimize", result.status, result.reason)
    fmt = output_format(args.format, args.output)
    if fmt == "csv":
        write(gait_output(result).csv(), args.output)
    else:
        body = result.model_dump(mode="json")
        body.pop("result_id")
        write(to_json(body), args.output)
    return 0 if gait.ok else 1


def add_commands(sub: argparse._SubParsersAction, epilog: str) -> None:
    p = sub.add_parser("optimize", help="find an optimal periodic gait of any walker",
                       description=__doc__, epilog=epilog,
                       formatter_class=argparse.RawDescriptionHelpFormatter)
    g = p.add_argument_group("request (flags override the file's fields)")
    g.add_argument("--request", metavar="FILE", help="JSON object of the fields of "
                   "POST /api/gaits/optimize (model, speed, step_length, cost, limits, "
                   "degree, num, max_iter)")
    g.add_argument("--model", metavar="NAME", help="walker preset: seed, goswami, "
                   "heavy_hip, three_link, rabbit (default: rabbit)")
    g.add_argument("--urdf", metavar="FILE", help="the walker as a planar URDF document "
                   "(with a <walker> element naming its stance foot, points and mirror)")
    g.add_argument("--speed", type=float, metavar="M/S", help="average speed (default 0.75)")
    g.add_argument("--step-length", type=float, metavar="M", help="step length [m]")
    g.add_argument("--cost", choices=("torque²", "cost_of_transport"),
                   help="torque²: ∫Σu² dt / L [N²·m·s] (default); cost_of_transport: "
                        "∫Σ|u q̇| dt / (m g L) [–]")
    g.add_argument("--mu", type=float, help="friction coefficient (default 0.6)")
    g.add_argument("--torque-limit", type=float, metavar="NM", help="|u| bound [N·m]")
    g.add_argument("--clearance", type=float, metavar="M",
                   help="swing-foot height at mid-step [m] (default 0.1)")
    g.add_argument("--straight-legs", action="store_true",
                   help="no mid-step clearance (straight legs, e.g. the compass gait)")
    g.add_argument("--degree", type=int, help="Bézier degree (default 5)")
    g.add_argument("--max-iter", type=int, help=f"SLSQP iterations a stage, ≤ {MAX_ITER}")
    p.add_argument("-o", "--output", metavar="FILE", help="write here (default: stdout)")
    p.add_argument("--format", choices=FORMATS, help="json (default) or csv: the "
                                                     "coefficients; default from -o's suffix")
    p.add_argument("--quiet", action="store_true", help="no progress lines")
    p.set_defaults(run=_run)
