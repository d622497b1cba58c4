"""Stored results for download, kept across restarts.

A result is a row in the ``results`` table (kind, owner, columns, summary, and the model
and terrain of a walk the 3D view can show) and two files in ``<data_dir>/results``:
``<id>.json`` (the response body, byte for byte) and ``<id>.npz`` (the table, and a walk's
samples and footholds). Both are written atomically before the row, so a row always names
complete files. The total size is bounded: adding a result removes the least recently
used ones past ``max_bytes``. A CSV download is made once from the table
(:meth:`ResultStore.csv_path`) and kept beside it.

A walk (a simulation, a plan execution, a limit cycle's periods) is also kept as the
arrays the 3D view plays, by name (``walk_t``, ``walk_q``, … in the ``.npz``):
:meth:`ResultStore.walk` reads only those and the row — not the response body, not the
table — and :func:`stored_walk` makes the same object from an :class:`Output` in memory,
so a fresh result is shown without being read back at all.
"""

from __future__ import annotations

import contextlib
import re
import threading
import time
import uuid
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from sqlalchemy import delete, func, insert, select, update
from sqlalchemy.engine import Engine

from gaitcore import CompassGait, Terrain, Walker, terrain_from_dict
from gaitcore.planning.library import describe_walker, walker_from_description
from server.api.convert import TRAJECTORY_COLUMNS, Output, WalkContext, csv_text
from server.state import files
from server.state.db import results

#: A result's files: its body, its arrays, and what is made from them on first download
#: (the CSV table, the 3D view's exports).
SUFFIXES = (".json", ".npz", ".csv", ".viser", ".html")


#: The 3D view's arrays of a walk and the table columns each is taken from.
WALK_ARRAYS: dict[str, tuple[str, ...]] = {
    "t": ("t",),
    "step": ("step",),
    "q": ("q1", "q2"),
    "dq": ("dq1", "dq2"),
    "energy": ("energy",),
    "stance_foot": ("stance_foot_x", "stance_foot_y"),
}


def new_id() -> str:
    return uuid.uuid4().hex


class NotAWalkError(LookupError):
    """The stored result is not a walk (``kind`` says what it is)."""

    def __init__(self, result_id: str, kind: str):
        super().__init__(f"result {result_id!r} is a {kind.replace('_', ' ')}, not a walk")
        self.kind = kind


@dataclass(frozen=True, eq=False)
class Samples:
    """The sample arrays of a :class:`gaitcore.Simulation` (what the 3D view plays), with
    its status and message."""

    t: np.ndarray
    step: np.ndarray
    q: np.ndarray
    dq: np.ndarray
    energy: np.ndarray
    stance_foot: np.ndarray
    status: str
    message: str


@dataclass(frozen=True, eq=False)
class StoredWalk:
    """A stored walk as the 3D view takes it (a :class:`server.viz.service.VizSource`)."""

    simulation: Samples
    terrain: Terrain
    model: CompassGait | Walker
    footholds: np.ndarray | None


def walk_arrays(output: Output) -> dict[str, np.ndarray]:
    """The walk's arrays (:data:`WALK_ARRAYS`) from its samples table: the result's own
    table, or ``walk.samples`` when the table is something else (a limit cycle's)."""
    assert output.walk is not None
    source = output.table if output.walk.samples is None else output.walk.samples
    columns = (
        output.columns
        if output.walk.samples is None
        else TRAJECTORY_COLUMNS[: np.shape(source)[-1]]
    )
    return _arrays_of_table(np.asarray(source, dtype=float), tuple(columns))


def _arrays_of_table(table: np.ndarray, columns: tuple[str, ...]) -> dict[str, np.ndarray]:
    col = {name: i for i, name in enumerate(columns)}
    table = table.reshape(-1, len(columns))
    # A general walker's table has q1 … qn and dq1 … dqn (the compass gait's, q1 and q2).
    names = {
        **WALK_ARRAYS,
        **{k: tuple(c for c in columns if re.fullmatch(rf"{k}\d+", c)) for k in ("q", "dq")},
    }
    return {
        name: (
            table[:, col[cs[0]]]
            if len(cs) == 1 and name not in ("q", "dq")
            else table[:, [col[n] for n in cs]]
        )
        for name, cs in names.items()
    }


def _walk_model(d: dict[str, Any]) -> CompassGait | Walker:
    """A stored walk's walker: compass parameters, or a general walker's description."""
    if "walker" in d:
        return walker_from_description(d["walker"])
    return CompassGait(**d)


def _walk(
    arrays: dict[str, np.ndarray],
    summary: dict[str, Any],
    model: CompassGait | Walker,
    terrain: Terrain,
    footholds: np.ndarray | None,
) -> StoredWalk:
    samples = Samples(
        **arrays, status=str(summary.get("status", "")), message=str(summary.get("message", ""))
    )
    return StoredWalk(samples, terrain, model, footholds)


def stored_walk(output: Output) -> StoredWalk:
    """The walk of an :class:`Output` in memory, as :meth:`ResultStore.walk` reads it."""
    assert output.walk is not None
    return _walk(
        walk_arrays(output),
        output.summary,
        output.walk.model,
        output.walk.terrain,
        output.walk.footholds,
    )


def _walk_row(walk: WalkContext | None) -> dict[str, Any] | None:
    if walk is None:
        return None
    return {
        "model": (
            walk.model.to_dict()
            if isinstance(walk.model, CompassGait)
            else {"walker": describe_walker(walk.model)}
        ),
        "terrain": walk.terrain.to_dict(),
        "footholds": walk.footholds is not None,
        "samples": walk.samples is not None,
    }


class ResultStore:
    """Results in the database and the data directory, bounded by ``max_bytes`` in total.

    A result larger than the whole budget is not kept at all (the response that carried
    it was still sent).
    """

    def __init__(self, engine: Engine, directory: Path, max_bytes: int):
        self.engine, self.directory, self.max_bytes = engine, directory, max_bytes
        directory.mkdir(parents=True, exist_ok=True)
        files.sweep(directory)
        self._lock = threading.Lock()

    def _path(self, result_id: str, suffix: str) -> Path:
        if not result_id.isalnum():  # ids are hex; never a path
            raise KeyError(result_id)
        return self.directory / f"{result_id}{suffix}"

    def put(self, result_id: str, output: Output, owner: str | None = None) -> bool:
        """Store ``output``; False if it is too large to keep. Blocks on disk: call it from
        a thread (:func:`asyncio.to_thread`) in the event loop.

        The files are written atomically but not fsynced (``durable=False`` in
        :mod:`server.state.files`): a result survives any restart or crash of the server,
        as its database row does; an fsync per request would double a short request's
        latency under load."""
        arrays: dict[str, Any] = {"table": np.asarray(output.table)}
        if output.walk is not None and output.walk.footholds is not None:
            arrays["footholds"] = np.asarray(output.walk.footholds, dtype=float)
        if output.walk is not None and output.walk.samples is not None:
            arrays["samples"] = np.asarray(output.walk.samples, dtype=float)
        if output.walk is not None:
            arrays.update(
                {f"walk_{k}": np.ascontiguousarray(v) for k, v in walk_arrays(output).items()}
            )
        size = len(output.json) + sum(a.nbytes for a in arrays.values())
        if size > self.max_bytes:
            return False
        files.write_with(
            self._path(result_id, ".npz"),
            lambda f: np.savez(f, allow_pickle=False, **arrays),
            durable=False,
        )
        files.write_bytes(self._path(result_id, ".json"), output.json, durable=False)
        now = time.time()
        row = {
            "id": result_id,
            "kind": output.kind,
            "owner": owner,
            "created_at": now,
            "used_at": now,
            "nbytes": size,
            "columns": list(output.columns),
            "summary": _plain(output.summary),
            "walk": _walk_row(output.walk),
        }
        with self._lock, self.engine.begin() as conn:
            conn.execute(delete(results).where(results.c.id == result_id))
            conn.execute(insert(results).values(**row))
            self._evict(conn)
        return True

    def _evict(self, conn: Any) -> None:
        total = conn.execute(select(func.coalesce(func.sum(results.c.nbytes), 0))).scalar_one()
        if total <= self.max_bytes:
            return
        for rid, nbytes in conn.execute(
            select(results.c.id, results.c.nbytes).order_by(results.c.used_at)
        ):
            if total <= self.max_bytes:
                break
            conn.execute(delete(results).where(results.c.id == rid))
            for suffix in SUFFIXES:
                self._path(rid, suffix).unlink(missing_ok=True)
            total -= nbytes

    def row(self, result_id: str) -> dict[str, Any] | None:
        """The result's row (and marks it used), or None."""
        if not result_id.isalnum():
            return None
        with self.engine.begin() as conn:
            found = conn.execute(select(results).where(results.c.id == result_id)).mappings()
            row = found.first()
            if row is not None:
                conn.execute(
                    update(results).where(results.c.id == result_id).values(used_at=time.time())
                )
        return None if row is None else dict(row)

    def get(self, result_id: str) -> Output | None:
        """The stored :class:`Output`, read back from its files, or None."""
        row = self.row(result_id)
        if row is None:
            return None
        try:
            body = self._path(result_id, ".json").read_bytes()
            with np.load(self._path(result_id, ".npz"), allow_pickle=False) as z:
                arrays = {k: z[k] for k in z.files}
        except (OSError, ValueError):  # its files went missing: forget the row
            self.forget(result_id)
            return None
        walk = None
        if row["walk"] is not None:
            w = row["walk"]
            walk = WalkContext(
                _walk_model(w["model"]),
                terrain_from_dict(w["terrain"]),
                arrays.get("footholds"),
                arrays.get("samples"),
            )
        return Output(
            row["kind"], body, tuple(row["columns"]), arrays["table"], dict(row["summary"]), walk
        )

    def walk(self, result_id: str) -> StoredWalk | None:
        """The stored walk (its arrays, model, terrain, footholds), None for an unknown id;
        :class:`NotAWalkError` for a result that is not a walk."""
        row = self.row(result_id)
        if row is None:
            return None
        w = row["walk"]
        if w is None:
            raise NotAWalkError(result_id, row["kind"])
        try:
            with np.load(self._path(result_id, ".npz"), allow_pickle=False) as z:
                if "walk_t" in z.files:
                    arrays = {k: z[f"walk_{k}"] for k in WALK_ARRAYS}
                else:  # stored before the walk's arrays were kept by name
                    samples = "samples" in z.files
                    source = z["samples"] if samples else z["table"]
                    columns = (
                        TRAJECTORY_COLUMNS[: source.shape[-1]] if samples else tuple(row["columns"])
                    )
                    arrays = _arrays_of_table(source, columns)
                footholds = z["footholds"] if "footholds" in z.files else None
        except (OSError, ValueError, KeyError):  # its files went missing: forget the row
            self.forget(result_id)
            return None
        return _walk(
            arrays,
            dict(row["summary"]),
            _walk_model(w["model"]),
            terrain_from_dict(w["terrain"]),
            footholds,
        )

    def json_path(self, result_id: str) -> Path:
        return self._path(result_id, ".json")

    def csv_path(self, result_id: str) -> Path:
        """The result's CSV file, written (atomically) on first use. Blocks: call it from a
        thread, or let a worker process write it (:meth:`write_csv` there)."""
        path = self._path(result_id, ".csv")
        if not path.exists():
            row = self.row(result_id)
            if row is None:
                raise KeyError(f"no stored result {result_id!r}")
            write_csv(self._path(result_id, ".npz"), row["columns"], path)
        return path

    def forget(self, result_id: str) -> None:
        with self._lock, self.engine.begin() as conn:
            conn.execute(delete(results).where(results.c.id == result_id))
        for suffix in SUFFIXES:
            with contextlib.suppress(KeyError):
                self._path(result_id, suffix).unlink(missing_ok=True)

    @property
    def nbytes(self) -> int:
        with self.engine.connect() as conn:
            return int(
                conn.execute(select(func.coalesce(func.sum(results.c.nbytes), 0))).scalar_one()
            )

    def __len__(self) -> int:
        with self.engine.connect() as conn:
            return int(conn.execute(select(func.count()).select_from(results)).scalar_one())


def write_csv(npz: str | Path, columns: list[str], path: str | Path) -> None:
    """:func:`server.api.convert.csv_text` of the stored table (every float round-trips,
    a walk's columns with units); runs in a worker process (the ``write_csv`` task)."""
    with np.load(Path(npz), allow_pickle=False) as z:
        table = z["table"]
    files.write_bytes(Path(path), csv_text(columns, table).encode())


def _plain(value: Any) -> Any:
    """A summary as JSON values (numpy scalars become floats and ints)."""
    if isinstance(value, dict):
        return {str(k): _plain(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_plain(v) for v in value]
    if isinstance(value, np.generic):
        return value.item()
    if isinstance(value, float) and value != value:
        return None
    return value
