"""``gait-explorer library build`` and ``gait-explorer plan``: motion primitives [MU13].

Both read the REST API's request bodies into its own pydantic models, as the other
commands do (:mod:`server.cli.scenario`):

- ``library build --spec FILE``: the body of ``POST /api/libraries`` (``model``, and
  ``spec`` for a compass gait or ``walker_spec`` for any other walker; flags override
  their fields), saved as ``.npz`` with the walker;
- ``plan --scenario FILE``: the body of ``POST /api/plan`` (``"kind": "plan"``; with
  ``--execute``, of ``POST /api/plan/execute``) with the library of ``--library
  FILE.npz`` (or one built first from ``--build-library FILE``, a ``POST /api/libraries``
  body) in place of the body's ``library`` id, run by the API's planning tasks
  (:mod:`server.compute.tasks.planning`); a ``model`` in the body must be the library's
  walker, as the API requires.

The JSON written is the API's result (``PlanResult``, ``ExecutionResult``) without its
``result_id``; the CSV is its table (a row per step; an execution's walk samples).
"""

from __future__ import annotations

import argparse
import json
import tempfile
import zipfile
from pathlib import Path
from typing import Any

from pydantic import BaseModel, ValidationError

from gaitcore import COSTS, PLANNERS, WALKERS, PrimitiveLibrary, build_library, build_walker_library
from server.api.schemas.common import PRESETS
from server.api.schemas.library import LibraryRequest, compass_of
from server.api.schemas.plan import ExecuteRequest, PlanRequest
from server.api.schemas.walker import build_walker
from server.cli import scenario as sc
from server.cli.output import ProgressBar, output_format, status, to_json, write
from server.compute.tasks import planning

#: ``--spec`` fields a flag overrides, by flag name.
SPEC_FLAGS = ("step_lengths", "height_changes", "slope_end", "touchdown_descent", "u_max",
              "mu", "min_normal_force", "grid")
#: Those a general walker's walker_spec has too.
WALKER_SPEC_FLAGS = ("step_lengths", "height_changes", "mu", "min_normal_force", "grid")


def validated(cls: type[BaseModel], raw: dict[str, Any]) -> Any:
    """``raw`` as ``cls``, validated as the API validates a body (ScenarioError)."""
    try:
        return cls.model_validate_json(json.dumps(raw, allow_nan=False))
    except ValidationError as exc:
        raise sc.ScenarioError(sc.validation_message(exc)) from None


# -- library build -----------------------------------------------------------------------
def library_request(args: argparse.Namespace) -> LibraryRequest:
    """The ``--spec`` body (or an empty one) with the flags applied: to ``spec`` for a
    compass gait, to ``walker_spec`` (those it has) for any other walker."""
    raw = sc.read_json(args.spec, "--spec") if args.spec is not None else {}
    if not isinstance(raw, dict):
        raise sc.fail("spec", "must be a JSON object (the body of POST /api/libraries)")
    if getattr(args, "model", None) is not None:
        raw["model"] = args.model
    model = raw.get("model", "heavy_hip")
    compass = (model in PRESETS if isinstance(model, str)
               else isinstance(model, dict) and model.get("kind", "compass") == "compass")
    key = "spec" if compass else "walker_spec"
    given = raw.get(key)
    spec: dict[str, Any] = dict(given) if isinstance(given, dict) else {}
    flags = {k: getattr(args, k) for k in SPEC_FLAGS if getattr(args, k) is not None}
    if not compass:
        other = sorted(set(flags) - set(WALKER_SPEC_FLAGS)) + (["shape"] if args.shape else [])
        if other:
            raise sc.fail(other[0], f"is a compass gait's library field; walker {model!r} "
                                    "takes the walker_spec of the --spec file")
    spec = {**spec, **flags}
    if args.shape:
        spec["shapes"] = [list(s) for s in args.shape]
    if spec:
        raw[key] = spec
    req = validated(LibraryRequest, raw)
    if req.time_limit is not None:
        raise sc.fail("time_limit", "a job's wall-clock limit on the server; the command "
                                    "line builds to the end (Ctrl-C stops it)")
    return req


def built_library(req: LibraryRequest, workers: int | None,
                  progress: ProgressBar | None) -> PrimitiveLibrary:
    """gaitcore.build_library for a compass gait, gaitcore.build_walker_library for any
    other walker (in ``workers`` processes)."""
    compass = compass_of(req.model)
    if compass is not None:
        try:
            return build_library(compass, req.compass_spec(), workers=workers,
                                 progress=progress)
        except ValueError as exc:
            raise sc.fail("spec", str(exc)) from exc
    try:
        walker = build_walker(req.model)
    except ValueError as exc:
        raise sc.fail("model", str(exc)) from exc
    try:
        return build_walker_library(walker, req.general_spec(), workers=workers,
                                    progress=progress)
    except ValueError as exc:
        raise sc.fail("walker_spec", str(exc)) from exc


def cmd_library_build(args: argparse.Namespace) -> int:
    if not args.output.endswith(".npz"):
        raise sc.ScenarioError(f"--output: a library is a .npz file, got {args.output!r}")
    req = library_request(args)
    bar = None if args.no_progress else ProgressBar("primitives")
    lib = built_library(req, args.workers, bar)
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
def plan_request(args: argparse.Namespace) -> PlanRequest:
    """The scenario's body with the flags applied, as a plan (or execute) request."""
    raw = dict(sc.load(args.scenario))
    tag = sc.tagged_kind(raw)
    if tag not in (None, "plan"):
        raise sc.fail("kind", f"this command takes a 'plan' scenario, got {tag!r}")
    raw.pop("kind", None)
    if "library" in raw:
        raise sc.fail("library", "names a library on a server; on the command line give "
                                 "--library FILE.npz or --build-library FILE")
    if args.terrain is not None:
        raw["terrain"] = args.terrain
    raw.update({k: getattr(args, k) for k in ("planner", "cost", "max_nodes", "time_limit")
                if getattr(args, k) is not None})
    if args.goal_x is not None or args.goal_steps is not None:
        raw["goal"] = {k: v for k, v in (("x", args.goal_x), ("steps", args.goal_steps))
                       if v is not None}
    req = validated(ExecuteRequest if args.execute else PlanRequest, raw)
    if isinstance(req, ExecuteRequest) and req.job_time_limit is not None:
        raise sc.fail("job_time_limit", "a job's wall-clock limit on the server; the "
                                        "command line runs to the end (Ctrl-C stops it)")
    return req


def library_file(args: argparse.Namespace, scratch: Path) -> str:
    """The ``.npz`` to plan with: ``--library``, or the one ``--build-library`` makes."""
    if (args.library is None) == (args.build_library is None):
        raise sc.ScenarioError("--library: give a library file (--library FILE.npz) or a "
                               "library to build (--build-library FILE), one of them")
    if args.build_library is not None:
        spec = argparse.Namespace(spec=args.build_library, shape=None,
                                  **dict.fromkeys(SPEC_FLAGS))
        path = scratch / "library.npz"
        built_library(library_request(spec), args.workers, None).save(path)
        return str(path)
    try:
        planning.library_at(args.library)
    except (OSError, KeyError, ValueError, TypeError, EOFError, zipfile.BadZipFile) as exc:
        # A .npy renamed .npz, an extra or missing array: not this library format.
        raise sc.ScenarioError(f"--library: cannot load {args.library}: not a primitive "
                               f"library ({type(exc).__name__}: {exc})") from exc
    return str(args.library)


def cmd_plan(args: argparse.Namespace) -> int:
    req = plan_request(args)
    with tempfile.TemporaryDirectory(prefix="gait-explorer-") as scratch:
        path = library_file(args, Path(scratch))
        try:
            terrain = req.terrain.build()
        except ValueError as exc:
            raise sc.fail("terrain", str(exc)) from exc
        name = Path(args.library).stem if args.library is not None else "built"
        if req.model is not None:
            try:
                mismatch = planning.run_library_walker(path, req.model)
            except ValueError as exc:
                raise sc.fail("model", str(exc)) from exc
            if mismatch is not None:
                raise sc.fail("model", mismatch)
        common = (path, name, terrain, req.start.recipe(), req.goal)
        if isinstance(req, ExecuteRequest):
            out = planning.run_execute(*common, req.execute_options(), "cli")
        else:
            out = planning.run_plan(*common, req.plan_options(), "cli")
    body = json.loads(out.json)
    body.pop("result_id", None)
    if output_format(args.format, args.output) == "csv":
        write(out.csv(), args.output)
    else:
        write(to_json(body), args.output)
    what = "plan" if out.kind == "plan" else "plan --execute"
    status(what, str(out.summary["status"]), str(out.summary["message"]))
    return 0 if body["ok"] else 1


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
    g.add_argument("--spec", metavar="FILE", help="the body of POST /api/libraries: "
                   '{"model": …, "spec": {step_lengths, height_changes, slope_end, '
                   "touchdown_descent, shapes, u_max, mu, min_normal_force, grid, "
                   'min_step_length, pairs}} (examples/scenarios/blocks_library.json)')
    g.add_argument("--model", metavar="NAME", help=f"walker preset: {', '.join(WALKERS)} "
                   "(default: heavy_hip, the planning walker; a compass preset's library "
                   "takes the spec's flags, any other walker's the file's walker_spec)")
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
    g.add_argument("--scenario", metavar="FILE", help="the body of POST /api/plan (with "
                   "--execute: /api/plan/execute) without its library "
                   "(examples/scenarios/blocks_plan.json)")
    g.add_argument("--library", metavar="FILE.npz", help="a library from `library build`")
    g.add_argument("--build-library", metavar="FILE", help="or build one first from this "
                   "POST /api/libraries body (the --spec of `library build`)")
    g.add_argument("--terrain", metavar="JSON", type=_json_arg, help="terrain as JSON")
    g.add_argument("--planner", help=f"one of {', '.join(PLANNERS)} (default greedy)")
    g.add_argument("--cost", help=f"one of {', '.join(COSTS)} (default steps)")
    g.add_argument("--goal-x", type=float, metavar="M", help="reach this stance-foot x [m]")
    g.add_argument("--goal-steps", type=int, metavar="N", help="or walk this many steps")
    g.add_argument("--max-nodes", type=int, metavar="N", help="expansions at most "
                                                              "(default 200000)")
    g.add_argument("--time-limit", type=float, metavar="S", help="wall-clock limit of the "
                                                                 "search [s] (default 5)")
    g.add_argument("--execute", action="store_true", help="walk the plan in the full "
                   "simulation, replanning after every step (POST /api/plan/execute)")
    g.add_argument("--workers", type=int, metavar="N",
                   help="processes when building the library (--build-library)")
    g = p.add_argument_group("output")
    g.add_argument("--output", "-o", metavar="FILE", help="write here (default: stdout)")
    g.add_argument("--format", choices=("json", "csv"),
                   help="json (default) or csv: one row per step, or with --execute the "
                        "walk's samples (csv for .csv outputs)")
    p.set_defaults(run=cmd_plan)


def _json_arg(text: str) -> dict[str, Any]:
    from server.cli.walk import _json_object

    return _json_object(text)
