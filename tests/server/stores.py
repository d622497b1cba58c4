"""What the result-store tests share: a store on a fresh SQLite database, and a short walk's
result as the simulate task makes it."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from gaitcore import CompassGait, Slope, from_drake, simulate
from server.api.convert import Output, simulation_output
from server.state import db
from server.state.results import ResultStore

SLOPE = Slope(0.0525)


def three_step_walk() -> Output:
    """A 3-step passive walk's result, as the simulate task makes it."""
    model = CompassGait.goswami()
    q0, dq0 = from_drake(np.array([0.0, 0.0, 0.4, -2.0]))
    sim = simulate(model, q0, dq0, terrain=SLOPE, steps=3)
    return simulation_output(sim, model, SLOPE, "r0")


def open_store(directory: Path, max_bytes: int = 1 << 30) -> ResultStore:
    engine = db.connect(db.sqlite_url(directory))
    db.migrate(engine)
    return ResultStore(engine, directory / "results", max_bytes)
