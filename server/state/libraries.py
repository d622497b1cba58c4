"""The primitive libraries the server knows: the default one and those built on request.

Each library is an ``.npz`` file (gaitcore's format, written to a temporary name and
renamed into place); this process keeps only its id, name, path and summary, and workers
load the file (:mod:`server.compute.tasks.planning`). The default library — the heavy_hip
walker with ``Settings.library_spec`` — is read at start-up from the data directory when a
file built for the same walker and spec is there, else built once (in a worker) and saved
there. Libraries built by jobs live in ``<data_dir>/libraries`` with a row each in the
``libraries`` table, so they survive a restart; at most ``Settings.max_libraries`` are
kept, the oldest removed first, the default never.

Every library is kept with its walker (the summary's ``walker``: name, preset, the
description's key and its ``links`` form, :func:`server.api.schemas.library.library_walker`),
so it is listed with it and a plan or execution for another walker is refused. A row
stored before libraries named their walker is a compass gait's (its ``model``); its
walker is derived from those parameters when it is read.
"""

from __future__ import annotations

import hashlib
import json
import logging
import time
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

from sqlalchemy import delete, insert, select
from sqlalchemy.engine import Engine

from gaitcore import CompassGait, GaitLibrarySpec, LibrarySpec
from server.api.schemas.library import library_walker
from server.compute.estimates import RATES, library_job
from server.compute.workers import WorkerPool
from server.settings import Settings
from server.state import files
from server.state.db import libraries

log = logging.getLogger("server.state.libraries")

DEFAULT_ID = "default"
#: The walker of the default library (the planning examples' and benchmarks').
DEFAULT_MODEL = CompassGait.heavy_hip


@dataclass(frozen=True)
class LibraryEntry:
    id: str
    name: str
    origin: str
    path: Path
    created_at: float
    summary: dict[str, Any]

    def header(self) -> dict[str, Any]:
        """The LibraryInfo fields this process knows (the worker adds the summary's)."""
        return {"id": self.id, "name": self.name, "origin": self.origin,
                "created_at": self.created_at}

    def info(self) -> dict[str, Any]:
        return {**self.header(), **self.summary}

    @property
    def walker(self) -> dict[str, Any]:
        """The library's walker (a :class:`~server.api.schemas.library.LibraryWalker`)."""
        return dict(self.summary["walker"])


def with_walker(summary: dict[str, Any]) -> dict[str, Any]:
    """A stored summary with its walker: a row from before libraries named theirs holds a
    compass gait's parameters."""
    if "walker" in summary:
        return summary
    return {**summary, "walker": library_walker(CompassGait(**summary["model"]))}


def describe(preset: str | None, spec: LibrarySpec | GaitLibrarySpec) -> str:
    """A default name: the walker and the library's shape."""
    n, k = len(spec.configurations), len(spec.shapes)
    return (f"{preset or 'custom walker'}: {n} configuration{'s' * (n != 1)} × {k} "
            f"shape{'s' * (k != 1)}, {n * n * k} primitives")


def cache_name(model: CompassGait, spec: LibrarySpec) -> str:
    """The default library's file name, keyed by what it was built from."""
    key = json.dumps({"model": model.to_dict(), "spec": asdict(spec)}, sort_keys=True)
    return f"library-{hashlib.sha256(key.encode()).hexdigest()[:16]}.npz"


class LibraryRegistry:
    def __init__(self, settings: Settings, engine: Engine):
        self.settings, self.engine = settings, engine
        self.directory = settings.library_dir
        self.built_dir = self.directory / "libraries"
        self.built_dir.mkdir(parents=True, exist_ok=True)
        files.sweep(self.built_dir)
        self._default: LibraryEntry | None = None

    async def start(self, pool: WorkerPool) -> LibraryEntry:
        """Read or build the default library (once per data directory)."""
        model, spec = DEFAULT_MODEL(), self.settings.library_spec
        path = self.directory / cache_name(model, spec)
        name = f"default: {describe('heavy_hip', spec)}"
        summary, origin = None, "cache"
        if path.exists():
            summary = await pool.run("library_check", str(path), model, spec)
        if summary is None:
            origin = "default"
            t0 = time.monotonic()
            header = {"id": DEFAULT_ID, "name": name, "origin": origin,
                      "created_at": time.time()}
            out = await pool.run("library_build", model, spec, str(path), header, DEFAULT_ID)
            summary = out.summary["library"]
            log.info("built the default library (%d primitives) in %.1f s: %s",
                     summary["size"], time.monotonic() - t0, path)
        self._default = LibraryEntry(DEFAULT_ID, name, origin, path, path.stat().st_mtime,
                                     with_walker(summary))
        return self._default

    def new_path(self, library_id: str) -> Path:
        """Where a library built by a job is saved."""
        return self.built_dir / f"{library_id}.npz"

    def add(self, library_id: str, name: str, summary: dict[str, Any], created_at: float,
            owner: str | None = None) -> LibraryEntry:
        """Register a library a job built; evicts the oldest built ones past the bound."""
        entry = LibraryEntry(library_id, name, "job", self.new_path(library_id), created_at,
                             summary)
        with self.engine.begin() as conn:
            conn.execute(delete(libraries).where(libraries.c.id == library_id))
            conn.execute(insert(libraries).values(
                id=library_id, name=name, origin="job", owner=owner,
                file=entry.path.name, created_at=created_at, summary=summary))
            old = conn.execute(select(libraries.c.id, libraries.c.file)
                               .order_by(libraries.c.created_at.desc())
                               .offset(self.settings.max_libraries)).all()
            if old:
                conn.execute(delete(libraries).where(libraries.c.id.in_([o.id for o in old])))
        for o in old:
            (self.built_dir / o.file).unlink(missing_ok=True)
        return entry

    def _entry(self, row: Any) -> LibraryEntry:
        return LibraryEntry(row["id"], row["name"], row["origin"], self.built_dir / row["file"],
                            row["created_at"], with_walker(dict(row["summary"])))

    def get(self, library_id: str) -> LibraryEntry | None:
        if library_id == DEFAULT_ID:
            return self._default
        with self.engine.connect() as conn:
            row = conn.execute(select(libraries).where(libraries.c.id == library_id)
                               ).mappings().first()
        if row is None or not (self.built_dir / row["file"]).is_file():
            return None
        return self._entry(row)

    def all(self, owner: str | None = None) -> list[LibraryEntry]:
        """The default library, then the owner's built ones, oldest first."""
        where = libraries.c.owner.is_(None) if owner is None else libraries.c.owner == owner
        with self.engine.connect() as conn:
            rows = conn.execute(select(libraries).where(where)
                                .order_by(libraries.c.created_at)).mappings().all()
        built = [self._entry(r) for r in rows if (self.built_dir / r["file"]).is_file()]
        return ([self._default] if self._default is not None else []) + built

    def add_built(self, job: Any, args: tuple[Any, ...], out: Any) -> None:
        """The job hook of ``library_build``: ``args`` = (model, spec, path, header, id)."""
        header, spec = args[3], args[1]
        self.add(header["id"], header["name"], out.summary["library"], header["created_at"],
                 job.owner)
        if job.started_at is not None:
            kind, units, _ = library_job(spec)
            RATES[kind].learn(units, time.time() - job.started_at)

    def close(self) -> None:
        """Nothing to remove: every file lives in the data directory."""
