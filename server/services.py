"""What the lifespan builds and the routes share: the database, worker pools, the result
store, jobs, the primitive libraries, the 3D view."""

from __future__ import annotations

import asyncio
import logging
import math
from dataclasses import dataclass, field
from typing import Annotated, Any

from fastapi import Depends, HTTPException, Request
from sqlalchemy.engine import Engine

from gaitcore.model.walker import Walker
from server.api.access import (
    current_owner,
    disconnected,
    origin_patterns,
    websocket_origins_checked,
)
from server.api.convert import Output
from server.api.errors import InputError
from server.compute.workers import ClientGoneError, TaskInputError, WorkerPool, run_watched
from server.settings import Settings
from server.state import db
from server.state.jobs import JobManager
from server.state.libraries import LibraryRegistry
from server.state.results import ResultStore, StoreClosedError
from server.viz.service import VizService

log = logging.getLogger("server")


@dataclass(eq=False)
class Services:
    settings: Settings
    engine: Engine
    pool: WorkerPool
    job_pool: WorkerPool
    store: ResultStore
    jobs: JobManager
    viz: VizService
    libraries: LibraryRegistry
    #: Set when the server starts shutting down (SIGTERM): see :meth:`drain`.
    draining: asyncio.Event = field(default_factory=asyncio.Event)

    @classmethod
    def create(cls, settings: Settings, viz: VizService) -> Services:
        data = settings.library_dir
        try:
            data.mkdir(parents=True, exist_ok=True)
        except OSError as exc:
            raise RuntimeError(f"the data directory {data} cannot be created ({exc}); "
                               "choose another with --data-dir") from exc
        engine = db.connect(settings.db_url)
        db.migrate(engine)
        log.info("data in %s, database %s", data, db.redacted(settings.db_url))
        store = ResultStore(engine, data / "results", settings.result_cache_bytes)
        job_pool = WorkerPool(settings.job_workers, "jobs")
        jobs = JobManager(job_pool, store, engine, data / "jobs",
                          max_active=settings.max_active_jobs,
                          max_retained=settings.max_retained_jobs,
                          max_per_owner=settings.max_jobs_per_owner)
        libraries = LibraryRegistry(settings, engine)
        jobs.hooks["library"] = libraries.add_built
        return cls(settings, engine, WorkerPool(settings.compute_workers, "compute"), job_pool,
                   store, jobs, viz, libraries)

    async def start(self) -> None:
        await self.pool.start()
        await self.job_pool.start()
        await self.jobs.start()
        await self.libraries.start(self.pool)
        with websocket_origins_checked(origin_patterns(self.settings)):
            await asyncio.to_thread(self.viz.start)

    def drain(self) -> None:
        """The server was told to stop: answer waiting computations 503 at once, refuse new
        ones, and interrupt the jobs (their event streams end), so every connection closes
        well inside the graceful-shutdown time. Idempotent."""
        if self.draining.is_set():
            return
        self.draining.set()
        task = asyncio.get_running_loop().create_task(self.jobs.close())
        self.pool._tasks.add(task)  # kept alive until done; cancelled by close()
        task.add_done_callback(self.pool._tasks.discard)

    async def close(self) -> None:
        self.draining.set()
        await self.jobs.close()
        await self.pool.close()
        await self.job_pool.close()
        await asyncio.to_thread(self.store.close)  # writes the results still queued
        self.libraries.close()
        await asyncio.to_thread(self.viz.stop)
        self.engine.dispose()

    async def run(self, task: str, *args: Any, result_id: str | None = None) -> Output:
        """Run a synchronous request's task in the compute pool and store its result under
        ``result_id`` (default ``args[-1]``) behind the response
        (:meth:`ResultStore.put_behind`: the response does not wait for the disk, a
        download of it does); errors as :meth:`compute`. The arguments may be one
        :class:`server.compute.workers.Prepared`: made in the worker."""
        out: Output = await self.compute(task, *args)
        try:
            self.store.put_behind(args[-1] if result_id is None else result_id, out,
                                  current_owner())
        except StoreClosedError:  # an id that would not be found after the restart: none
            raise HTTPException(503, "the server is shutting down; retry in a moment",
                                headers={"Retry-After": "5"}) from None
        return out

    def admit(self) -> None:
        """503 with ``Retry-After`` when a new request would not even start within the
        request time limit (the expected wait from the pool's queue and its recent task
        durations), or when too many wait."""
        limit = self.settings.request_time_limit
        if self.draining.is_set():
            raise HTTPException(503, "the server is shutting down; retry in a moment",
                                headers={"Retry-After": "5"})
        if self.pool.waiting >= self.settings.max_pending_requests:
            raise HTTPException(503, "the server is busy: too many computations are queued; "
                                     "retry shortly", headers={"Retry-After": "1"})
        wait = self.pool.expected_wait()
        if wait > limit:
            raise HTTPException(503, f"the server is busy: a new computation would wait about "
                                     f"{wait:.0f} s, longer than the {limit:g} s limit of a "
                                     f"request; retry later",
                                headers={"Retry-After": str(max(1, math.ceil(wait - limit)))})

    async def compute(self, task: str, *args: Any) -> Any:
        """Run a synchronous request's task in the compute pool; its result is not stored.

        503 when the server is too busy (:meth:`admit`); 422 for gaitcore's input errors
        and for work that overruns the request time limit (it belongs in a job). When the
        client disconnects first, the task is stopped (its worker is replaced).
        """
        limit = self.settings.request_time_limit
        self.admit()
        try:
            return await run_watched(self.pool, task, *args, timeout=limit, gone=self._gone)
        except TaskInputError as exc:
            raise InputError(str(exc)) from exc
        except TimeoutError as exc:
            raise InputError(f"the computation ran longer than the {limit:g} s limit of a "
                             f"synchronous request; submit it as a job "
                             f"(POST /api/jobs/...), which reports progress") from exc
        except ClientGoneError:
            if self.draining.is_set():
                raise HTTPException(503, "the server is shutting down; retry in a moment",
                                    headers={"Retry-After": "5"}) from None
            log.info("client went away: stopped its %s computation", task)
            raise

    async def walker(self, spec: Any) -> Walker:
        """The walker of a request's ``model`` (a preset, links or a URDF document), built
        in a worker: a URDF document is parsed there, never in the event loop. What
        gaitcore rejects is a 422 at ``model`` naming the element."""
        try:
            walker: Walker = await self.compute("build_walker", spec)
        except InputError as exc:
            raise InputError(exc.message, ("body", "model")) from exc
        return walker

    async def _gone(self) -> None:
        """Return when the client disconnects or the server starts shutting down."""
        waits = {asyncio.ensure_future(disconnected()),
                 asyncio.ensure_future(self.draining.wait())}
        try:
            await asyncio.wait(waits, return_when=asyncio.FIRST_COMPLETED)
        finally:
            for w in waits:
                w.cancel()


async def _services(request: Request) -> Services:  # async: no thread hop per request
    return request.app.state.services


ServicesDep = Annotated[Services, Depends(_services)]
