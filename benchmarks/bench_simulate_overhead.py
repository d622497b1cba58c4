"""Benchmark: what ``simulate`` costs around the compiled kernel call.

The checks, the problem arrays, the step records, the result's fields: everything of
``simulate(...)`` except ``kernel.walk`` itself, which is replaced by a replay of the
outputs it returned for the same walk (so the figure does not carry the kernel's own
noise). Rows:

1. the passive Goswami walk of ``bench_simulate.py`` row 1: 100 steps at rtol 1e-10,
   impacts only (``sample_dt=None``); target ≤ 0.5 ms;
2. the HTTP API's walk (``bench_api.py``'s ``simulate_body``: slope 0.0525, Drake state
   ``[0, 0, 0.4, −2]``, 10 steps, the default ``sample_dt``) as one kernel call;
3. the same walk stepped through ``on_step`` (one kernel call a step), as the server's
   stoppable task runs it;
4. row 3 with ``energy`` and ``ground_reaction`` read, as the server's response does.

With ``--against REV`` the same rows are timed, alternating in this process, on
``gaitcore/hybrid/{simulate,compiled,walk_data}.py`` as they were at git revision
``REV`` (read with ``git show``, the kernels are this tree's), and the ratios printed.
CPU time (``time.process_time``), medians over ``--rounds`` rounds of ``--calls``
calls each; the machine's load average is printed at the start and the end. For
context, each row's whole ``simulate`` and its kernel calls alone are timed too (the
least of the rounds).
"""

from __future__ import annotations

import argparse
import contextlib
import os
import statistics
import subprocess
import sys
import time
import types
from collections.abc import Callable, Iterator
from pathlib import Path

import numpy as np

import gaitcore.hybrid
from gaitcore import CompassGait, Slope, from_drake
from gaitcore import simulate as new_simulate
from gaitcore.hybrid import kernel

ROOT = Path(__file__).resolve().parents[1]
MODEL = CompassGait.goswami()
SLOPE = Slope(0.0525)
ROW1_START = from_drake([-0.21877462, 0.32377462, 1.09286681, 0.37613459])
API_START = from_drake([0.0, 0.0, 0.4, -2.0])
#: The modules of the code around the kernel, in the order they import one another.
MODULES = ("walk_data", "simulate", "compiled")


def rows(simulate: Callable) -> dict[str, Callable[[], object]]:
    def row1():
        return simulate(MODEL, *ROW1_START, terrain=SLOPE, steps=100, rtol=1e-10,
                        sample_dt=None)

    def api():
        return simulate(MODEL, *API_START, terrain=SLOPE, steps=10)

    def stepped():
        return simulate(MODEL, *API_START, terrain=SLOPE, steps=10, on_step=lambda *_: True)

    def read():
        sim = stepped()
        return sim.energy, sim.ground_reaction

    return {"100 steps, impacts only": row1, "API walk, 10 steps": api,
            "API walk, stepped": stepped, "API walk, stepped, all read": read}


def old_modules(rev: str) -> dict[str, types.ModuleType]:
    """The three modules at ``rev``, each importing the others' old versions."""
    mods: dict[str, types.ModuleType] = {}
    with installed({}):
        for name in MODULES:
            src = subprocess.run(["git", "-C", str(ROOT), "show",
                                  f"{rev}:gaitcore/hybrid/{name}.py"],
                                 capture_output=True, text=True, check=True).stdout
            mod = types.ModuleType(f"gaitcore.hybrid.{name}")
            mods[name] = mod
            with installed(mods):
                exec(compile(src, f"<{rev} {name}.py>", "exec"), mod.__dict__)
    return mods


@contextlib.contextmanager
def installed(mods: dict[str, types.ModuleType]) -> Iterator[None]:
    """``mods`` in place of this tree's modules of the same names (``sys.modules`` and
    the package's attributes, which a function-level import reads), restored after."""
    saved = {name: sys.modules.get(f"gaitcore.hybrid.{name}") for name in MODULES}
    try:
        for name, mod in mods.items():
            sys.modules[f"gaitcore.hybrid.{name}"] = mod
            setattr(gaitcore.hybrid, name, mod)
        yield
    finally:
        for name, mod in saved.items():
            if mod is not None:
                sys.modules[f"gaitcore.hybrid.{name}"] = mod
                setattr(gaitcore.hybrid, name, mod)


@contextlib.contextmanager
def replayed(fn: Callable[[], object]) -> Iterator[float]:
    """``kernel.walk`` replaced by a replay of what it returned for one ``fn()``;
    yields the CPU time of those kernel calls themselves."""
    walk, outs, calls = kernel.walk, [], []

    def record(*args):
        calls.append(args)
        outs.append(walk(*args))
        return outs[-1]

    kernel.walk = record
    try:
        fn()
    finally:
        kernel.walk = walk
    t0 = time.process_time()
    for args in calls:
        walk(*args)
    kernel_s = time.process_time() - t0
    it = iter(range(1 << 62))
    kernel.walk = lambda *args: outs[next(it) % len(outs)]
    try:
        yield kernel_s
    finally:
        kernel.walk = walk


def per_call(fn: Callable[[], object], calls: int) -> float:
    t0 = time.process_time()
    for _ in range(calls):
        fn()
    return (time.process_time() - t0) / calls


def load() -> str:
    return " ".join(f"{x:.2f}" for x in os.getloadavg())


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--against", metavar="REV", help="also time the code at git REV")
    p.add_argument("--rounds", type=int, default=15)
    p.add_argument("--calls", type=int, default=20)
    args = p.parse_args()
    print(f"load average at start: {load()}")
    variants = {"this": (rows(new_simulate), {})}
    if args.against:
        old = old_modules(args.against)
        with installed(old):
            variants[args.against] = (rows(old["simulate"].simulate), old)
    for label in rows(new_simulate):
        times: dict[str, list[float]] = {v: [] for v in variants}
        whole, kernel_s = np.inf, np.inf  # this tree's, the least of the rounds
        for _ in range(args.rounds):  # alternating, so that both see the same machine
            for v, (fns, mods) in variants.items():
                with installed(mods):
                    fn = fns[label]
                    fn()
                    if v == "this":
                        whole = min(whole, per_call(fn, 3))
                    with replayed(fn) as walk_s:
                        times[v].append(per_call(fn, args.calls))
                    if v == "this":
                        kernel_s = min(kernel_s, walk_s)
        med = {v: statistics.median(t) * 1e6 for v, t in times.items()}
        line = f"{label:30s} overhead {med['this']:7.0f} µs"
        if args.against:
            ref = med[args.against]
            line += f"   at {args.against}: {ref:7.0f} µs   ratio {ref / med['this']:4.1f}×"
        line += (f"   (least of the rounds: whole simulate {whole * 1e3:.2f} ms, its kernel "
                 f"calls {kernel_s * 1e3:.2f} ms)")
        print(line)
    print(f"load average at end: {load()}")


if __name__ == "__main__":
    main()
