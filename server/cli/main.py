"""The ``gait-explorer`` command line: ``serve`` (the HTTP API, the browser UI and the
live 3D view), ``demo`` (a passive walk in the terminal), and ``simulate``,
``limit-cycle``, ``library build``, ``plan`` and ``export`` on JSON scenario files."""

from __future__ import annotations

import argparse
import contextlib
import ipaddress
import os
import sys
from typing import Any

from gaitcore import __version__
from server.cli import optimize as cli_optimize
from server.cli import plan as cli_plan
from server.cli import walk as cli_walk

EPILOG = """\
exit status:
  0  success
  1  the run completed but the walker failed, no limit cycle was found, no plan was
     found or a library has no feasible primitive (status and message on stderr)
  2  bad input: a malformed scenario or an out-of-range value; the message names the
     field ("gait-explorer: error: state.x: must be a list of 4 numbers, ...")

units: SI throughout — lengths [m], angles [rad], rates [rad/s], θ̇² [rad²/s²], torque
[N·m], times [s]. Scenario format: examples/scenarios/*.json and the README."""


def _demo(args: argparse.Namespace) -> int:
    from gaitcore import CompassGait, Slope, find_limit_cycle, from_drake, simulate

    model, slope = CompassGait.goswami(), Slope(args.slope)
    sim = simulate(model, *from_drake([0.0, 0.0, 0.4, -2.0]), terrain=slope, steps=args.steps)
    print(f"Passive Goswami walker on a {args.slope} rad slope: {sim.message}.")
    for rec in sim.steps[-3:]:
        print(f"  step {rec.index}: {rec.duration:.5f} s, {rec.step_length:.5f} m, "
              f"θ̇_st⁺ = {rec.dq_post[0]:.6f} rad/s")
    cycle = find_limit_cycle(model, sim.q_final, sim.dq_final, terrain=slope)
    if cycle.converged:
        print(f"Limit cycle: period {cycle.period:.8f} s, step {cycle.step_length:.8f} m, "
              f"max |eigenvalue| {abs(cycle.eigenvalues[0]):.6f} "
              f"({'stable' if cycle.stable else 'unstable'}).")
    else:
        print(f"No limit cycle: {cycle.message}")
    return 0


#: uvicorn's connection handling: more concurrent connections than this get 503; an idle
#: keep-alive connection is closed after KEEP_ALIVE seconds.
LIMIT_CONCURRENCY = 512
KEEP_ALIVE = 5
#: uvicorn's HTTP parser and event loop: its "auto" takes the compiled ones, httptools and
#: uvloop (dependencies; uvloop has no Windows build), when installed. h11 (pure Python)
#: and asyncio's own loop cost the event loop about an eighth more CPU time per short
#: request.
HTTP, LOOP = "auto", "auto"


def is_loopback(host: str) -> bool:
    """True for an address (or name) that only this machine reaches."""
    if host == "localhost":
        return True
    try:
        return ipaddress.ip_address(host).is_loopback
    except ValueError:
        return False


def _serve(args: argparse.Namespace) -> int:
    import uvicorn

    from server import create_app
    from server.settings import ENV_PREFIX, Settings

    if not 0 <= args.port <= 65535:
        raise ValueError(f"port must lie in [0, 65535], got {args.port}")
    overrides: dict[str, Any] = {}
    if args.data_dir is not None:
        overrides["data_dir"] = args.data_dir
    if args.database_url is not None:
        overrides["database_url"] = args.database_url
    if args.auth_token is not None:
        overrides["auth_token"] = args.auth_token
    if args.allowed_host:
        overrides["allowed_hosts"] = tuple(args.allowed_host)
    if args.cors_origin:
        overrides["cors_origins"] = tuple(args.cors_origin)
    if args.no_viz:
        overrides["viz_enabled"] = False
    if args.viz_host is not None:
        overrides["viz_host"] = args.viz_host
    if args.viz_port is not None:
        overrides["viz_port"] = args.viz_port
    settings = Settings.from_env(**overrides)
    if not is_loopback(args.host) and not settings.auth_token and not args.no_auth:
        raise ValueError(f"--host {args.host} is reachable from other machines: give a token "
                         f"(--auth-token or {ENV_PREFIX}AUTH_TOKEN, at least 16 characters), "
                         "or --no-auth to serve without one")
    if settings.viz_enabled and not is_loopback(settings.viz_host):
        print(f"note: the 3D view on {settings.viz_host} checks the page's origin but not the "
              "token (viser has no hook for it); publish its port only to trusted networks, "
              "or serve with --no-viz", file=sys.stderr)
    if not is_loopback(args.host) and not settings.auth_token:
        print(f"warning: --no-auth: anyone who reaches {args.host}:{args.port} may use the "
              "server", file=sys.stderr)
    view = (f"3D view on http://{settings.viz_host}:{settings.viz_port} (or the next free "
            "port: GET /api/viz)" if settings.viz_enabled else "3D view off")
    print(f"Gait explorer on http://{args.host}:{args.port} (UI at /, API docs at /docs; "
          f"{view})", flush=True)
    _log_to_stderr(args.log_level)
    app = create_app(settings)
    config = uvicorn.Config(app, host=args.host, port=args.port, log_level=args.log_level,
                            timeout_graceful_shutdown=5, limit_concurrency=args.limit_concurrency,
                            timeout_keep_alive=KEEP_ALIVE, http=HTTP, loop=LOOP)
    _draining_server(config).run()
    return 0


def _log_to_stderr(level: str) -> None:
    """The server's own log lines (``server.*`` loggers) beside uvicorn's, same format."""
    import logging

    handler = logging.StreamHandler()
    handler.setFormatter(logging.Formatter("%(levelname)s:     %(message)s"))
    logger = logging.getLogger("server")
    logger.handlers[:] = [handler]
    logger.setLevel(level.upper())
    logger.propagate = False


def _draining_server(config: Any) -> Any:
    """uvicorn's server, telling the app (``app.state.drain``) as soon as a signal asks it
    to stop, so in-flight work ends before uvicorn's graceful-shutdown timeout cancels it."""
    import asyncio

    import uvicorn

    class Server(uvicorn.Server):
        def handle_exit(self, sig: int, frame: Any) -> None:
            super().handle_exit(sig, frame)
            drain = getattr(config.app.state, "drain", None)
            if drain is not None:
                with contextlib.suppress(RuntimeError):  # no loop running: nothing to drain
                    asyncio.get_running_loop().call_soon(drain)

    return Server(config)


def parser() -> argparse.ArgumentParser:
    top = argparse.ArgumentParser(prog="gait-explorer", description=__doc__, epilog=EPILOG,
                                  formatter_class=argparse.RawDescriptionHelpFormatter)
    top.add_argument("--version", action="version", version=f"%(prog)s {__version__}")
    sub = top.add_subparsers(dest="command", required=True, metavar="COMMAND")
    demo = sub.add_parser("demo", help="walk the passive compass gait down a slope and "
                                       "find its limit cycle")
    demo.add_argument("--slope", type=float, default=0.0525, help="slope angle [rad] "
                      "(default 0.0525), positive descending")
    demo.add_argument("--steps", type=int, default=40, help="steps to walk, 1–10000 "
                                                            "(default 40)")
    demo.set_defaults(run=_demo)
    serve = sub.add_parser("serve", help="run the HTTP API, the browser UI and the 3D view",
                           description="Serve the REST API (docs at /docs), the browser UI "
                                       "at / and the live 3D view on its own port.")
    serve.add_argument("--host", default="127.0.0.1", help="address to bind (default: "
                                                          "127.0.0.1, this machine only; "
                                                          "0.0.0.0: every interface)")
    serve.add_argument("--port", type=int, default=8000, help="TCP port, 0–65535 "
                                                              "(default: 8000)")
    serve.add_argument("--cors-origin", action="append", default=[], metavar="ORIGIN",
                       help="allow this origin by CORS (repeatable; default: CORS off; "
                            "also GAIT_EXPLORER_CORS_ORIGINS)")
    serve.add_argument("--no-viz", action="store_true",
                       help="do not run the live 3D view (also GAIT_EXPLORER_VIZ_ENABLED=0); "
                            "its exports still work")
    serve.add_argument("--viz-host", default=None, help="address of the 3D view (default: "
                                                       "127.0.0.1; GAIT_EXPLORER_VIZ_HOST)")
    serve.add_argument("--viz-port", type=int, default=None,
                       help="TCP port of the 3D view (default: 8080, or the next free one; "
                            "GAIT_EXPLORER_VIZ_PORT)")
    serve.add_argument("--data-dir", default=None, metavar="DIR",
                       help="where results, jobs, libraries and the SQLite database are kept "
                            "(default: $XDG_DATA_HOME/gait-explorer or "
                            "~/.local/share/gait-explorer; GAIT_EXPLORER_DATA_DIR)")
    serve.add_argument("--database-url", default=None, metavar="URL",
                       help="a SQLAlchemy database URL instead of SQLite in the data directory, "
                            "e.g. postgresql+psycopg://user:pass@host/db (pip install "
                            "'gait-explorer[postgres]'; GAIT_EXPLORER_DATABASE_URL)")
    serve.add_argument("--auth-token", default=None, metavar="TOKEN",
                       help="require this token (≥ 16 characters) on every request: "
                            "'Authorization: Bearer TOKEN', or open /?token=TOKEN once in the "
                            "browser (GAIT_EXPLORER_AUTH_TOKEN); required with a non-local "
                            "--host unless --no-auth")
    serve.add_argument("--no-auth", action="store_true",
                       help="serve a non-local --host without a token (not recommended)")
    serve.add_argument("--allowed-host", action="append", default=[], metavar="NAME",
                       help="answer requests for this host name (repeatable; '*' for any; "
                            "default: localhost, 127.0.0.1, ::1; GAIT_EXPLORER_ALLOWED_HOSTS)")
    serve.add_argument("--limit-concurrency", type=int, default=LIMIT_CONCURRENCY,
                       metavar="N", help="most connections served at once; more get 503 "
                                         f"(default: {LIMIT_CONCURRENCY})")
    serve.add_argument("--log-level", default="info",
                       choices=["critical", "error", "warning", "info", "debug"],
                       help="uvicorn's log level (default: info)")
    serve.set_defaults(run=_serve)
    cli_walk.add_commands(sub, EPILOG)
    cli_plan.add_commands(sub, EPILOG)
    cli_optimize.add_commands(sub, EPILOG)
    return top


def check_output(args: argparse.Namespace) -> None:
    """``-o`` never writes through a symbolic link, nor over one of the command's inputs."""
    output = getattr(args, "output", None)
    if output is None:
        return
    if os.path.islink(output):
        raise ValueError(f"--output: {output} is a symbolic link; name the file itself")
    for flag in ("scenario", "library"):
        source = getattr(args, flag, None)
        if source is not None and os.path.exists(output) and os.path.exists(source) \
                and os.path.samefile(output, source):
            raise ValueError(f"--output: {output} is the --{flag} file itself; "
                             "choose another output file")


def main(argv: list[str] | None = None) -> None:
    """Run a command; exit 0 (success), 1 (walker failed / no plan) or 2 (bad input)."""
    top = parser()
    args = top.parse_args(argv)
    try:
        check_output(args)
        code = args.run(args)
    except ValueError as exc:
        top.exit(2, f"gait-explorer: error: {exc}\n")
    except RecursionError:
        top.exit(2, "gait-explorer: error: the input is nested too deeply\n")
    except MemoryError:
        top.exit(2, "gait-explorer: error: the input is too large for this machine's memory\n")
    except KeyboardInterrupt:
        top.exit(130, "gait-explorer: interrupted\n")
    sys.exit(code)


if __name__ == "__main__":
    main()
