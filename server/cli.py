"""The ``gait-explorer`` command line: ``demo`` (a passive walk in the terminal) and
``serve`` (the HTTP API, the browser UI and the live 3D view)."""

from __future__ import annotations

import argparse

from gaitcore import __version__


def _demo(args: argparse.Namespace) -> None:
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


def _serve(args: argparse.Namespace) -> None:
    import uvicorn

    from server import create_app
    from server.settings import Settings

    if not 0 <= args.port <= 65535:
        raise ValueError(f"port must lie in [0, 65535], got {args.port}")
    overrides: dict[str, object] = {}
    if args.cors_origin:
        overrides["cors_origins"] = tuple(args.cors_origin)
    if args.no_viz:
        overrides["viz_enabled"] = False
    if args.viz_host is not None:
        overrides["viz_host"] = args.viz_host
    if args.viz_port is not None:
        overrides["viz_port"] = args.viz_port
    settings = Settings.from_env(**overrides)
    view = (f"3D view on http://{settings.viz_host}:{settings.viz_port} (or the next free "
            "port: GET /api/viz)" if settings.viz_enabled else "3D view off")
    print(f"Gait explorer on http://{args.host}:{args.port} (UI at /, API docs at /docs; "
          f"{view})", flush=True)
    uvicorn.run(create_app(settings), host=args.host, port=args.port,
                log_level=args.log_level, timeout_graceful_shutdown=5)


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(prog="gait-explorer", description=__doc__)
    parser.add_argument("--version", action="version", version=f"%(prog)s {__version__}")
    sub = parser.add_subparsers(dest="command", required=True)
    demo = sub.add_parser("demo", help="walk the passive compass gait down a slope and "
                                       "find its limit cycle")
    demo.add_argument("--slope", type=float, default=0.0525, help="slope angle [rad]")
    demo.add_argument("--steps", type=int, default=40, help="steps to walk (1–10000)")
    demo.set_defaults(run=_demo)
    serve = sub.add_parser("serve", help="run the HTTP API (docs at /docs)")
    serve.add_argument("--host", default="127.0.0.1", help="address to bind (default: "
                                                          "127.0.0.1, this machine only)")
    serve.add_argument("--port", type=int, default=8000, help="port (default: 8000)")
    serve.add_argument("--cors-origin", action="append", default=[],
                       help="allow this origin by CORS (repeatable; default: CORS off; "
                            "also GAIT_EXPLORER_CORS_ORIGINS)")
    serve.add_argument("--no-viz", action="store_true",
                       help="do not run the live 3D view (also GAIT_EXPLORER_VIZ_ENABLED=0); "
                            "its exports still work")
    serve.add_argument("--viz-host", default=None, help="address of the 3D view (default: "
                                                       "127.0.0.1; GAIT_EXPLORER_VIZ_HOST)")
    serve.add_argument("--viz-port", type=int, default=None,
                       help="port of the 3D view (default: 8080; GAIT_EXPLORER_VIZ_PORT)")
    serve.add_argument("--log-level", default="info",
                       choices=["critical", "error", "warning", "info", "debug"])
    serve.set_defaults(run=_serve)
    args = parser.parse_args(argv)
    try:
        args.run(args)
    except ValueError as exc:
        parser.exit(2, f"gait-explorer: error: {exc}\n")


if __name__ == "__main__":
    main()
