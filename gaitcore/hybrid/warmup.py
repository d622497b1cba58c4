"""Compile (or load from the on-disk cache) every kernel of the compiled simulator and of
the planner's viability map.

numba compiles a kernel on its first call; with ``cache=True`` the machine code is kept
in ``__pycache__`` next to the sources, or in ``NUMBA_CACHE_DIR`` when that is set (the
Docker image sets it to a directory its unprivileged user can write). The first call in
a fresh environment compiles (one to four minutes on a busy two-core machine), every later
process loads the cache (under a second); ``benchmarks/bench_simulate.py`` measures both.
A server calls :func:`warm_up` at start so that no request pays either.
"""

from __future__ import annotations

import time
from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:
    from gaitcore.hybrid.simulate import Simulation
    from gaitcore.model.compass import CompassGait
    from gaitcore.model.walker import Walker
    from gaitcore.terrain.profiles import Terrain


def warm_up() -> float:
    """Run a one-step walk through every compiled entry point (the compass gait and a
    general walker; passive, joint PD and an HZD controller; whole walks and walks stepped
    through ``on_step``, as a stoppable server task runs them) and a viability map on each
    kind of piecewise-flat terrain; returns the seconds it took (compilation or cache load
    included)."""
    from gaitcore.hybrid.batch import simulate_batch
    from gaitcore.hybrid.controllers import JointPD
    from gaitcore.hybrid.simulate import simulate
    from gaitcore.model.compass import CompassGait
    from gaitcore.model.presets import walker_preset
    from gaitcore.terrain.profiles import Blocks, Flat, Slope, SteppingStones

    start = time.perf_counter()
    model = CompassGait.goswami()
    q, dq = np.array([1.35, -2.7]), np.array([1.09, -0.72])
    # The passive law and every other compass law are compiled apart
    # (controllers.is_passive): each needs its own warm-up.
    for law in (None, JointPD(-2.7)):
        for sample_dt in (None, 0.05):
            _read(simulate(model, q, dq, terrain=Slope(0.0525), steps=1,
                           sample_dt=sample_dt, engine="compiled", controller=law))
        _read(simulate(model, q, dq, terrain=Slope(0.0525), steps=1, sample_dt=0.05,
                       engine="compiled", on_step=_carry_on, controller=law))
        simulate_batch(model, q, dq, terrain=Slope(0.0525), steps=1, controller=law)
    rabbit = walker_preset("rabbit")  # a start just after a foot strike, on a 0.75 m/s gait
    q5 = np.array([1.17623637, 0.4398121, -3.08699952, 3.33014533, -0.01716519])
    dq5 = np.array([2.93974809, -3.79116181, 1.10894159, -0.94909095, 2.91325827])
    pd = JointPD((-0.36, -3.196, 3.096, -0.51), kp=(160.0, 226.0, 274.0, 464.0),
                 kd=(49.0, 17.6, 13.8, 38.3))
    for sample_dt in (None, 0.05):
        _read(simulate(rabbit, q5, dq5, steps=1, sample_dt=sample_dt, engine="compiled",
                       controller=pd))
    _read(simulate(rabbit, q5, dq5, steps=1, sample_dt=0.05, engine="compiled", controller=pd,
                   on_step=_carry_on))
    simulate_batch(rabbit, q5, dq5, steps=1, controller=pd)
    _warm_hzd(rabbit)
    blocks = Blocks(np.array([-5.0, 0.4, 0.8, 10.0]), np.array([0.0, 0.025, 0.0]))
    stones = SteppingStones(np.array([-5.0, 0.35, 0.7]), np.array([0.3, 0.65, 10.0]),
                            np.zeros(3))
    _warm_planning(model, (Flat(), blocks, stones))
    return time.perf_counter() - start


def _carry_on(k: int, t: float, q: np.ndarray, dq: np.ndarray) -> bool:
    return True


def _read(sim: Simulation) -> None:
    """Read a walk's fields computed on first read (its energy and ground reactions, the
    compass gait's closed form or the model kernel's), compiling their kernels too."""
    _ = sim.energy, sim.ground_reaction


def _warm_hzd(walker: Walker) -> None:
    """A step of the optimiser's starting design under the HZD controller, started on it
    (the model kernels its construction and the on-constraint start call)."""
    from gaitcore.hybrid.simulate import simulate
    from gaitcore.vhc.gait_design import constraint_from_design, initial_design
    from gaitcore.vhc.gaits import on_constraint_state
    from gaitcore.vhc.hzd_controller import HZDController

    x0, c = initial_design(walker, 0.4, 5)
    outputs = constraint_from_design(walker, x0, c, 5)
    q, dq = on_constraint_state(walker, outputs, z0=1.0)
    _read(simulate(walker, q, dq, steps=1, sample_dt=0.05, engine="compiled",
                   controller=HZDController(walker, outputs)))


def _warm_planning(model: CompassGait, terrains: tuple[Terrain, ...]) -> None:
    """A six-primitive library's viability map over each terrain."""
    from gaitcore.planning.library import LibrarySpec, build_library
    from gaitcore.planning.viability import viability_map

    spec = LibrarySpec(step_lengths=(0.3, 0.35), height_changes=(0.0, 0.025),
                       shapes=LibrarySpec().shapes[:1], grid=61)
    library = build_library(model, spec, workers=1)
    for terrain in terrains:
        viability_map(library, terrain, 0.0, 1.5)


__all__ = ["warm_up"]
