"""How long a job will take, so validation accepts only work that can finish in its time
limit (a rejected request is told the estimate and what to shrink).

Each kind of job has a :class:`WorkRate`: seconds per unit of its work, starting from a
conservative figure (twice the rate measured on a 2-core machine with one worker) and
then learnt from the jobs that finish on this server (an exponentially weighted mean),
so the estimate follows the machine it runs on.

- library builds: a primitive costs a fixed part plus a part per zero-dynamics grid
  point, about 1.1 ms + 1.1 µs × grid; the unit is a primitive × (grid + 1000) point.
- a general walker's library (RABBIT, links, a URDF): first one optimal flat gait per
  step length, about 23 s of CPU each for RABBIT (an SLSQP search over the hybrid zero
  dynamics), then the primitives, about 10 ms each at grids of 201–401; the unit is a
  primitive × (grid + 1000) point, and a gait counts :data:`GAIT_UNITS` of them.
- shape sweeps: the unit is one shape (one periodic primitive, about 4.7 ms).
"""

from __future__ import annotations

import threading
from dataclasses import dataclass, field
from typing import Any

from gaitcore import GaitLibrarySpec
from server.api.errors import InputError

#: A primitive's fixed cost in grid points (1.1 ms / 1.1 µs).
PRIMITIVE_OVERHEAD = 1000
#: An optimal flat gait of a general walker, in its library's units (23 s / 7 µs).
GAIT_UNITS = 3_300_000
#: Weight of the newest finished job in a learnt rate.
LEARNING = 0.3


@dataclass
class WorkRate:
    seconds_per_unit: float
    _lock: threading.Lock = field(default_factory=threading.Lock, repr=False)

    def estimate(self, units: float) -> float:
        return units * self.seconds_per_unit

    def learn(self, units: float, seconds: float) -> None:
        """A job of ``units`` took ``seconds`` (ignored for tiny jobs: start-up dominates)."""
        if units <= 0 or seconds < 1.0:
            return
        with self._lock:
            self.seconds_per_unit += LEARNING * (seconds / units - self.seconds_per_unit)


RATES = {"library": WorkRate(2.2e-6), "walker_library": WorkRate(1.4e-5),
         "shape_sweep": WorkRate(9.5e-3)}


def library_units(primitives: int, grid: int) -> int:
    return primitives * (grid + PRIMITIVE_OVERHEAD)


def walker_library_units(gaits: int, primitives: int, grid: int) -> int:
    """A general walker's library: ``gaits`` optimal gaits, then ``primitives``."""
    return gaits * GAIT_UNITS + library_units(primitives, grid)


def library_job(spec: Any) -> tuple[str, int, str]:
    """The rate's name, the units and a description of a library build from ``spec``
    (a compass gait's ``LibrarySpec`` or any walker's ``GaitLibrarySpec``)."""
    n = len(spec.configurations) ** 2 * len(spec.shapes)
    if isinstance(spec, GaitLibrarySpec):
        gaits = len(spec.step_lengths)
        return ("walker_library", walker_library_units(gaits, n, spec.grid),
                f"{gaits} optimal gaits, then {n} primitives on a grid of {spec.grid}")
    return "library", library_units(n, spec.grid), f"{n} primitives on a grid of {spec.grid}"


def require_fits(kind: str, units: float, time_limit: float, shrink: str,
                 loc: tuple[str, ...] = ("body",)) -> float:
    """The estimated duration [s]; :class:`InputError` (422) when it exceeds
    ``time_limit``, naming the estimate and what to ``shrink``."""
    seconds = RATES[kind].estimate(units)
    if seconds > time_limit:
        raise InputError(f"this {kind.replace('_', ' ')} would take about {seconds:.0f} s, "
                         f"more than its time limit of {time_limit:g} s: {shrink}", loc)
    return seconds
