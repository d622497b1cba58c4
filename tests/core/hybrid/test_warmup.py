"""warm_up() compiles what the server's walks call: after it, a fresh process running a
stoppable walk (``on_step``), an HZD walk started on its constraint and a joint-PD walk,
and reading their energies and ground reactions (computed on first read) as a response
does, adds no specialisation to any compiled kernel.

A kernel left out of the warm-up compiles on a user's first request instead; a server
worker stopped at the synchronous time limit throws that compilation away, so under load
the request could fail every time. Run in a fresh interpreter: in this one, earlier tests
may have compiled the same specialisations already, and the check could not fail.
"""

from __future__ import annotations

import json
import subprocess
import sys
import textwrap
from pathlib import Path

ROOT = Path(__file__).resolve().parents[3]

SCRIPT = textwrap.dedent("""
    import importlib, json, pkgutil
    import numpy as np
    import gaitcore
    from numba.core.registry import CPUDispatcher
    from gaitcore import (CompassGait, HZDController, JointPD, Slope, hzd_gait,
                          ConstraintController, on_constraint_state, simulate,
                          walker_preset)
    from gaitcore.vhc.gait_design import constraint_from_design, initial_design

    def kernels():
        found = {}
        for info in pkgutil.walk_packages(gaitcore.__path__, "gaitcore."):
            for value in vars(importlib.import_module(info.name)).values():
                if isinstance(value, CPUDispatcher):
                    found[f"{value.__module__}.{value.__name__}"] = value
        return found

    gaitcore.warm_up()
    found = kernels()
    before = {name: len(k.signatures) for name, k in found.items()}
    go = lambda k, t, q, dq: True

    def walk(*args, **kw):  # as the server's response: the fields computed on first read too
        sim = simulate(*args, **kw)
        return sim.energy, sim.ground_reaction

    compass = CompassGait.goswami()
    q, dq = np.array([1.35, -2.7]), np.array([1.09, -0.72])
    walk(compass, q, dq, terrain=Slope(0.0525), steps=2, sample_dt=0.01, on_step=go)
    gait = hzd_gait("flat")
    vhc = ConstraintController(compass, gait.constraint, kp=2500.0, kd=100.0)
    q0, dq0 = gait.initial_state()
    walk(compass, q0, dq0, controller=vhc, steps=2, sample_dt=0.01, on_step=go)
    rabbit = walker_preset("rabbit")
    x0, c = initial_design(rabbit, 0.35, 5)
    outputs = constraint_from_design(rabbit, x0, c, 5)
    qa, dqa = on_constraint_state(rabbit, outputs, z0=1.2)
    hzd = HZDController(rabbit, outputs, kp=900.0, kd=60.0)
    for sample_dt in (None, 0.01):
        walk(rabbit, qa, dqa, controller=hzd, steps=1, sample_dt=sample_dt, on_step=go)
        walk(rabbit, qa, dqa, controller=hzd, steps=1, sample_dt=sample_dt)
    pd = JointPD(qa[1:].tolist(), kp=200.0, kd=20.0)
    walk(rabbit, qa, dqa, controller=pd, steps=1, sample_dt=0.01, on_step=go)
    print(json.dumps({name: len(k.signatures) - before[name] for name, k in found.items()
                      if len(k.signatures) > before[name]}))
""")


def test_warm_up_covers_the_servers_walks():
    out = subprocess.run([sys.executable, "-c", SCRIPT], cwd=ROOT, capture_output=True,
                         text=True, check=True)
    compiled_late = json.loads(out.stdout.strip().splitlines()[-1])
    assert compiled_late == {}, f"kernels compiled after warm_up(): {compiled_late}"
