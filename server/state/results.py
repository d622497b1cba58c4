"""Stored results for download, kept across restarts.

A result is a row in the ``results`` table (kind, owner, columns, summary, and the model
and terrain of a walk the 3D view can show) and two files in ``<data_dir>/results``:
``<id>.json`` (the response body, byte for byte) and ``<id>.npz`` (the table, and a walk's
samples and footholds). Both are written atomically before the row, so a row always names
complete files. The total size is bounded: adding a result removes the least recently
used ones past ``max_bytes``. A CSV download is made once from the table
(:meth:`ResultStore.csv_path`) and kept beside it.

One thread writes: :meth:`ResultStore.put` hands it a result and waits until its row is
committed (a job's result: the job is reported done only once it is kept);
:meth:`ResultStore.put_behind` hands it a result and returns at once (a synchronous
request's, whose response carries the result itself). The writer takes whatever has
queued up as one batch: the files, then every row in one transaction. A result waiting
in the queue is already found: every reader (:meth:`ResultStore.row` and those built on
it) first waits for the batch that holds it, so a result id is never unknown once its
response was sent. :meth:`ResultStore.close` writes what is queued (a clean shutdown loses
nothing); a crash of the server process (``kill -9``) loses the results of the batch
being written and of those still queued — at most the few milliseconds of synchronous
responses sent just before it.

A synchronous walk's files are written by the worker process that computed it
(:func:`written`, asked for by :class:`server.compute.workers.Keep`): the server receives
a :class:`Written` — the body and its row, not the arrays — and its writer only commits
the row, so neither the arrays nor the disk cost the event loop's process anything. A
start removes the files of results whose row was never committed (a crash between the
worker's write and the commit; :data:`ORPHAN_AGE`).

A walk (a simulation, a plan execution, a limit cycle's periods) is shown from its
samples: the result's own table, or the ``samples`` array beside it when the table is
something else (a limit cycle's eigenvalues). :meth:`ResultStore.walk` reads those and
the row — not the response body — and :func:`stored_walk` makes the same object from an
:class:`Output` in memory, so a fresh result is shown without being read back at all.
Results stored before this layout also kept the walk's arrays by name (``walk_t``,
``walk_q``, …: the same numbers a second time); they are read as they are.
"""

from __future__ import annotations

import contextlib
import io
import logging
import threading
import time
import uuid
from collections import deque
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from sqlalchemy import bindparam, delete, func, insert, select, update
from sqlalchemy.engine import Engine

from gaitcore import CompassGait, Terrain, Walker, terrain_from_dict
from server.api.convert import (
    TRAJECTORY_COLUMNS,
    Output,
    WalkContext,
    csv_text,
    model_from_record,
    model_record,
    walk_columns,
)
from server.state import files
from server.state.db import results

log = logging.getLogger("server.state.results")

#: A result's files: its body, its arrays, and what is made from them on first download
#: (the CSV table, the 3D view's exports).
SUFFIXES = (".json", ".npz", ".csv", ".viser", ".html")


#: Most results the writer thread takes as one batch (one transaction).
BATCH = 64

#: The writer's statements, built once: building them anew was most of the Python cost of
#: committing a batch of one row (the engine caches their compiled SQL either way).
_DELETE_IDS = delete(results).where(results.c.id.in_(bindparam("ids", expanding=True)))
_INSERT = insert(results)
_TOTAL = select(func.coalesce(func.sum(results.c.nbytes), 0))

#: The 3D view's arrays of a walk (their columns: :func:`server.api.convert.walk_columns`).
WALK_ARRAYS = ("t", "step", "q", "dq", "energy", "stance_foot")


def new_id() -> str:
    return uuid.uuid4().hex


class StoreClosedError(RuntimeError):
    """The store was closed (the server is shutting down): nothing more is kept."""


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
    where = walk_columns(columns)
    if where is None:
        raise KeyError(f"not a walk's table: columns {columns[:4]}")
    table = table.reshape(-1, len(columns))
    return {
        name: (table[:, idx[0]] if name in ("t", "step", "energy") else table[:, idx])
        for name, idx in where.items()
    }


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
        "model": model_record(walk.model),
        "terrain": walk.terrain.to_dict(),
        "footholds": walk.footholds is not None,
        "samples": walk.samples is not None,
    }


@dataclass(eq=False)
class _Write:
    """A result handed to the writer thread; ``done`` is set once it is kept (or failed:
    ``error``)."""

    result_id: str
    output: Output
    owner: str | None
    nbytes: int
    done: threading.Event = field(default_factory=threading.Event)
    error: BaseException | None = None


def _arrays(output: Output) -> dict[str, np.ndarray]:
    """What the ``.npz`` of a result holds: its table, and a walk's footholds and samples
    (when they are not the table)."""
    arrays: dict[str, Any] = {"table": np.asarray(output.table)}
    if output.walk is not None and output.walk.footholds is not None:
        arrays["footholds"] = np.asarray(output.walk.footholds, dtype=float)
    if output.walk is not None and output.walk.samples is not None:
        arrays["samples"] = np.asarray(output.walk.samples, dtype=float)
    return arrays


def _result_path(directory: Path, result_id: str, suffix: str) -> Path:
    if not result_id.isalnum():  # ids are hex; never a path
        raise KeyError(result_id)
    return directory / f"{result_id}{suffix}"


def _write_files(directory: Path, result_id: str, output: Output) -> None:
    """The result's ``.npz`` and ``.json``, each written atomically (not fsynced:
    :meth:`ResultStore.put`). The archive is made in memory and written in one piece: made
    in the file, its entries' headers are rewritten in place, small writes and seeks that
    cost more than the archive itself."""
    archive = io.BytesIO()
    np.savez(archive, allow_pickle=False, **_arrays(output))
    files.write_bytes(_result_path(directory, result_id, ".npz"), archive.getvalue(), durable=False)
    files.write_bytes(_result_path(directory, result_id, ".json"), output.json, durable=False)


def _size(output: Output) -> int:
    return len(output.json) + sum(a.nbytes for a in _arrays(output).values())


@dataclass(frozen=True, eq=False)
class Written(Output):
    """An :class:`Output` whose files a worker process has already written into the
    store's directory (:func:`written`): it carries the body and what the result's row
    holds, not the arrays (``table`` is empty, ``walk`` None), so that the event loop
    only forwards the body and the store's writer only commits the row.
    ``kept`` is False when the result was larger than the store's budget, or could not
    be written: no files, and it is not stored."""

    walk_row: dict[str, Any] | None = None
    size: int = 0
    kept: bool = True

    @property
    def nbytes(self) -> int:
        return self.size


def written(directory: str | Path, result_id: str, output: Output, max_bytes: int) -> Written:
    """Write ``output``'s files into a store's ``directory`` (in a worker process; the
    store's :meth:`ResultStore.put_behind` then commits its row) and return the
    :class:`Written` the server keeps. A start after a crash between the two removes
    the files whose row was never committed (:class:`ResultStore`)."""
    size = _size(output)
    kept = size <= max_bytes
    if kept:
        try:
            _write_files(Path(directory), result_id, output)
        except OSError:  # as a failed write behind the response: logged, the body still sent
            log.exception("could not store result %s", result_id)
            kept = False
    return Written(
        output.kind,
        output.json,
        tuple(output.columns),
        np.empty((0, len(output.columns))),
        _plain(output.summary),
        None,
        walk_row=_walk_row(output.walk),
        size=size,
        kept=kept,
    )


#: A start removes a result's files without a row only when they are older than this
#: [s]: younger ones may be a live server's, written by its worker an instant before
#: their row.
ORPHAN_AGE = 60.0


class ResultStore:
    """Results in the database and the data directory, bounded by ``max_bytes`` in total,
    written by one thread of its own (module docstring); :meth:`close` stops it.

    A result larger than the whole budget is not kept at all (the response that carried
    it was still sent).
    """

    def __init__(self, engine: Engine, directory: Path, max_bytes: int):
        self.engine, self.directory, self.max_bytes = engine, directory, max_bytes
        directory.mkdir(parents=True, exist_ok=True)
        files.sweep(directory)
        self._sweep_orphans()
        self._lock = threading.Lock()
        self._queue: deque[_Write] = deque()
        #: Results queued or being written, by id: what readers wait for.
        self._pending: dict[str, _Write] = {}
        self._wake = threading.Condition()
        self._closing = False
        self._writer = threading.Thread(
            target=self._write_loop, name="result-store writer", daemon=True
        )
        self._writer.start()

    def _path(self, result_id: str, suffix: str) -> Path:
        return _result_path(self.directory, result_id, suffix)

    def _sweep_orphans(self) -> int:
        """Remove the files of results whose row was never committed (a crash between a
        worker's write and the commit); the number of results removed."""
        now = time.time()
        ids: dict[str, list[Path]] = {}
        for path in self.directory.iterdir():
            if path.suffix in SUFFIXES and path.stem.isalnum():
                ids.setdefault(path.stem, []).append(path)
        if not ids:
            return 0
        with self.engine.connect() as conn:
            known: set[str] = set(conn.execute(select(results.c.id)).scalars())
        removed = 0
        for rid, paths in ids.items():
            if rid in known:
                continue
            with contextlib.suppress(OSError):
                if now - max(p.stat().st_mtime for p in paths) < ORPHAN_AGE:
                    continue
                for p in paths:
                    p.unlink(missing_ok=True)
                removed += 1
        return removed

    def put(self, result_id: str, output: Output, owner: str | None = None) -> bool:
        """Store ``output`` and wait until it is kept; False if it is too large to keep.
        Blocks on disk: call it from a thread (:func:`asyncio.to_thread`) in the event loop.
        An error writing it is raised here.

        The files are written atomically but not fsynced (``durable=False`` in
        :mod:`server.state.files`): a result survives any restart or crash of the server,
        as its database row does; an fsync per request would double a short request's
        latency under load."""
        write = self._submit(result_id, output, owner)
        if write is None:
            return False
        write.done.wait()
        if write.error is not None:
            raise write.error
        return True

    def put_behind(self, result_id: str, output: Output, owner: str | None = None) -> bool:
        """Queue ``output`` for the writer and return at once (it never blocks: call it in
        the event loop); False if it is too large to keep. Readers of ``result_id`` wait
        for it; a clean :meth:`close` writes it, a crash before its batch is committed
        loses it (module docstring)."""
        return self._submit(result_id, output, owner) is not None

    def _submit(self, result_id: str, output: Output, owner: str | None) -> _Write | None:
        self._path(result_id, ".json")  # refuses an id that is not one
        if isinstance(output, Written):  # its files are written: only its row is left
            if not output.kept:
                return None
            size = output.size
        else:
            size = _size(output)
        if size > self.max_bytes:
            return None
        write = _Write(result_id, output, owner, size)
        with self._wake:
            if self._closing:
                raise StoreClosedError("the result store is closed")
            self._pending[result_id] = write
            self._queue.append(write)
            self._wake.notify()
        return write

    def _write_loop(self) -> None:
        while True:
            with self._wake:
                while not self._queue and not self._closing:
                    self._wake.wait()
                if not self._queue:
                    return
                batch = [self._queue.popleft() for _ in range(min(BATCH, len(self._queue)))]
            try:
                self._write(batch)
            except Exception as exc:  # each waiting put() raises it; the writer carries on
                log.exception("could not store %d result(s)", len(batch))
                for w in batch:
                    w.error = exc
            with self._wake:
                for w in batch:
                    if self._pending.get(w.result_id) is w:
                        del self._pending[w.result_id]
                    w.done.set()

    def _write(self, batch: list[_Write]) -> None:
        """The files of every result in ``batch``, then their rows in one transaction."""
        now = time.time()
        rows = []
        for w in batch:
            out = w.output
            if isinstance(out, Written):
                walk = out.walk_row
            else:
                _write_files(self.directory, w.result_id, out)
                walk = _walk_row(out.walk)
            rows.append(
                {
                    "id": w.result_id,
                    "kind": out.kind,
                    "owner": w.owner,
                    "created_at": now,
                    "used_at": now,
                    "nbytes": w.nbytes,
                    "columns": list(out.columns),
                    "summary": _plain(out.summary),
                    "walk": walk,
                }
            )
        latest = list({row["id"]: row for row in rows}.values())  # an id twice: the last
        with self._lock, self.engine.begin() as conn:
            conn.execute(_DELETE_IDS, {"ids": [r["id"] for r in latest]})
            conn.execute(_INSERT, latest)
            self._evict(conn)

    def _settle(self, result_id: str) -> None:
        """Wait until a queued result ``result_id`` is written (at once if it is not)."""
        write = self._pending.get(result_id)
        if write is not None:
            write.done.wait()

    def flush(self) -> None:
        """Wait until every result queued so far is written."""
        with self._wake:
            queued = list(self._pending.values())
        for write in queued:
            write.done.wait()

    def close(self) -> None:
        """Write what is queued, then stop the writer thread (idempotent). Blocks: call it
        from a thread in the event loop."""
        with self._wake:
            self._closing = True
            self._wake.notify()
        self._writer.join()

    def _evict(self, conn: Any) -> None:
        total = conn.execute(_TOTAL).scalar_one()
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
        """The result's row (and marks it used), or None. Blocks while the result is queued
        for writing: call it from a thread."""
        if not result_id.isalnum():
            return None
        self._settle(result_id)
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
                model_from_record(w["model"]),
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
                if "walk_t" in z.files:  # stored when the walk's arrays were kept by name
                    arrays = {k: z[f"walk_{k}"] for k in WALK_ARRAYS}
                else:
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
            model_from_record(w["model"]),
            terrain_from_dict(w["terrain"]),
            footholds,
        )

    def json_path(self, result_id: str) -> Path:
        """The response body's file (written: ask :meth:`row` first, which waits for it)."""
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
        with contextlib.suppress(KeyError):
            self._path(result_id, ".json")
            self._settle(result_id)
        with self._lock, self.engine.begin() as conn:
            conn.execute(delete(results).where(results.c.id == result_id))
        for suffix in SUFFIXES:
            with contextlib.suppress(KeyError):
                self._path(result_id, suffix).unlink(missing_ok=True)

    @property
    def nbytes(self) -> int:
        self.flush()
        with self.engine.connect() as conn:
            return int(
                conn.execute(select(func.coalesce(func.sum(results.c.nbytes), 0))).scalar_one()
            )

    def __len__(self) -> int:
        self.flush()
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
