"""The job manager: queued/running/finished jobs, their events, cancel, retention, and
their rows in the database.

Every job is a row in the ``jobs`` table (status, progress, error message, owner), written
when it is queued, starts, reports progress (at most once per :data:`PERSIST_INTERVAL`)
and ends; its events for server-sent streams are kept in memory. A job's arguments are
pickled into ``<data_dir>/jobs`` (files this server wrote itself), so a job cut off by a
restart can run again: at start-up every queued or running job whose server instance is
gone is marked ``interrupted`` with the reason, and ``requeue`` runs it again on request.

A running job is cancelled by stopping its task (:class:`server.compute.workers.WorkerPool`
``stop``): a task that can stop early (a basin, a shape sweep) hands back what it computed,
which is stored like a success's result, so a cancelled job may have a ``result_id``
(``JobInfo.partial``).
"""

from __future__ import annotations

import asyncio
import contextlib
import logging
import os
import pickle
import time
from collections import deque
from collections.abc import AsyncIterator, Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from sqlalchemy import delete, insert, select, update
from sqlalchemy.engine import Engine

from server.api.convert import Output
from server.api.schemas.jobs import JobEvent, JobInfo, JobProgress
from server.compute.workers import TaskFailedError, TaskInputError, TaskStoppedError, WorkerPool
from server.state import files
from server.state.db import instances, jobs
from server.state.results import ResultStore, new_id

log = logging.getLogger("server.state.jobs")

#: Events kept per job; a late subscriber sees the most recent ones (seq stays ordered).
MAX_EVENTS = 1000
TERMINAL = ("succeeded", "failed", "cancelled", "interrupted")
#: Least time between two progress writes of one job to the database [s].
PERSIST_INTERVAL = 1.0
#: A server instance whose heartbeat is older than this is gone [s].
INSTANCE_TIMEOUT = 30.0
HEARTBEAT_INTERVAL = 10.0
#: How often the events of a job another server process runs are read again [s].
REMOTE_POLL = 0.5

#: ``hook(job, args, output)`` per job kind, run when a job of that kind succeeds (also after a
#: re-queue, where no closure of the request survives).
Hook = Callable[["Job", tuple[Any, ...], Output], None]


#: ``JobManager.get(job_id)`` without an owner: whoever owns it.
ANY = object()


def _proc_start(pid: int) -> str | None:
    """The start time of process ``pid`` (clock ticks since boot), None if there is none."""
    try:
        stat = Path(f"/proc/{pid}/stat").read_text()
    except OSError:
        return None
    return stat.rsplit(")", 1)[1].split()[19]


def _boot_id() -> str:
    try:
        return Path("/proc/sys/kernel/random/boot_id").read_text().strip()
    except OSError:
        return "unknown"


def instance_id() -> str:
    """``boot:pid:start:random``: another process on this machine can tell whether the
    process is still alive (a restarted container reuses the pid, not its start time)."""
    return f"{_boot_id()}:{os.getpid()}:{_proc_start(os.getpid())}:{new_id()[:8]}"


def instance_gone(instance: str) -> bool:
    """True when ``instance`` is a process on this machine that no longer runs (False when
    it runs or lives elsewhere: then only its heartbeat tells)."""
    parts = instance.split(":")
    if len(parts) != 4 or parts[0] != _boot_id() or parts[0] == "unknown":
        return False
    return _proc_start(int(parts[1])) != parts[2]


class TooManyJobsError(Exception):
    """Too many jobs are already queued or running (in total or for this owner)."""


class NotRequeueableError(Exception):
    """Only an interrupted job whose arguments were kept can run again."""


@dataclass(eq=False)
class Job:
    id: str
    kind: str
    time_limit: float
    result_id: str
    task_name: str = ""
    owner: str | None = None
    created_at: float = field(default_factory=time.time)
    status: str = "queued"
    message: str = "waiting for a worker"
    started_at: float | None = None
    finished_at: float | None = None
    progress: dict[str, Any] | None = None
    result_status: str | None = None
    stored: bool = False
    requeueable: bool = False
    events: deque[dict[str, Any]] = field(default_factory=lambda: deque(maxlen=MAX_EVENTS))
    seq: int = 0
    task: asyncio.Task[None] | None = None
    persisted_at: float = 0.0
    stop: asyncio.Event = field(default_factory=asyncio.Event)
    _changed: asyncio.Event = field(default_factory=asyncio.Event)

    @property
    def finished(self) -> bool:
        return self.status in TERMINAL

    def info(self) -> JobInfo:
        progress = None
        if self.progress is not None:
            p = self.progress
            total = p.get("total")
            progress = JobProgress(unit=p["unit"], done=p["done"], total=total,
                                   fraction=None if not total else p["done"] / total,
                                   t=p.get("t"), elapsed=p["elapsed"])
        return JobInfo(id=self.id, kind=self.kind, status=self.status,
                       message=self.message, created_at=self.created_at,
                       started_at=self.started_at, finished_at=self.finished_at,
                       time_limit=self.time_limit, progress=progress,
                       result_id=self.result_id if self.stored else None,
                       result_status=self.result_status,
                       partial=self.status == "cancelled" and self.stored)

    def row(self) -> dict[str, Any]:
        return {"id": self.id, "kind": self.kind, "owner": self.owner, "task": self.task_name,
                "status": self.status, "message": self.message, "created_at": self.created_at,
                "started_at": self.started_at, "finished_at": self.finished_at,
                "time_limit": self.time_limit, "progress": self.progress,
                "result_id": self.result_id, "result_status": self.result_status,
                "stored": self.stored, "requeueable": self.requeueable}

    @classmethod
    def from_row(cls, row: Any) -> Job:
        job = cls(id=row["id"], kind=row["kind"], time_limit=row["time_limit"],
                  result_id=row["result_id"], task_name=row["task"], owner=row["owner"],
                  created_at=row["created_at"], status=row["status"], message=row["message"],
                  started_at=row["started_at"], finished_at=row["finished_at"],
                  progress=row["progress"], result_status=row["result_status"],
                  stored=bool(row["stored"]), requeueable=bool(row["requeueable"]))
        job.emit(job.status if job.status in TERMINAL else "queued")
        return job

    def emit(self, kind: str) -> None:
        self.seq += 1
        event = JobEvent(seq=self.seq, type=kind, job=self.info())
        self.events.append(event.model_dump(mode="json"))
        self._changed.set()
        self._changed = asyncio.Event()

    async def follow(self, after: int = 0, keepalive: float = 15.0
                     ) -> AsyncIterator[dict[str, Any] | None]:
        """Events with ``seq > after`` in order, then new ones until the job finishes;
        ``None`` after ``keepalive`` seconds without one."""
        while True:
            for event in list(self.events):
                if event["seq"] > after:
                    after = event["seq"]
                    yield event
            if self.finished and after >= self.seq:
                return
            changed = self._changed
            try:
                await asyncio.wait_for(changed.wait(), keepalive)
            except TimeoutError:
                yield None


class JobManager:
    """Jobs of this server process, and the rows of every process sharing the database.

    Args:
        max_active: jobs queued or running at once, in total (this process).
        max_per_owner: of those, jobs of one owner.
        max_retained: finished jobs kept (in the database); the oldest go first.
    """

    def __init__(self, pool: WorkerPool, store: ResultStore, engine: Engine, directory: Path,
                 *, max_active: int, max_retained: int, max_per_owner: int | None = None):
        self.pool, self.store, self.engine, self.directory = pool, store, engine, directory
        self.max_active, self.max_retained = max_active, max_retained
        self.max_per_owner = max_active if max_per_owner is None else max_per_owner
        self.instance = instance_id()
        self.hooks: dict[str, Hook] = {}
        self._jobs: dict[str, Job] = {}
        self._closing = False
        self._heartbeat: asyncio.Task[None] | None = None
        self._cancels: asyncio.Task[None] | None = None
        directory.mkdir(parents=True, exist_ok=True)
        files.sweep(directory)

    # -- start-up and shutdown -------------------------------------------------------------
    async def start(self) -> int:
        """Register this instance and mark jobs of gone instances interrupted; how many."""
        now = time.time()
        with self.engine.begin() as conn:
            conn.execute(insert(instances).values(id=self.instance, started_at=now,
                                                  heartbeat_at=now))
        count = self._sweep()
        if count:
            log.info("%d job(s) cut off by a stopped server are marked 'interrupted'", count)
        loop = asyncio.get_running_loop()
        self._heartbeat = loop.create_task(self._beat())
        self._cancels = loop.create_task(self._watch_cancels())
        return count

    async def _watch_cancels(self) -> None:
        """Cancel this process's jobs whose cancel another process asked for (a client
        of that process sent ``DELETE``)."""
        while True:
            await asyncio.sleep(REMOTE_POLL)
            with contextlib.suppress(Exception):
                ids = await asyncio.to_thread(self._cancel_requests)
                for job_id in ids:
                    job = self._jobs.get(job_id)
                    if job is not None and not job.finished and job.task is not None:
                        self._stop(job)

    def _cancel_requests(self) -> list[str]:
        mine = [j.id for j in self._jobs.values() if not j.finished]
        if not mine:
            return []
        with self.engine.connect() as conn:
            return list(conn.execute(select(jobs.c.id).where(
                jobs.c.id.in_(mine) & jobs.c.cancel_requested)).scalars())

    def _sweep(self) -> int:
        """Forget instances that stopped (process gone, or no heartbeat for
        :data:`INSTANCE_TIMEOUT`) and mark their queued and running jobs interrupted."""
        now = time.time()
        with self.engine.begin() as conn:
            rows = [(str(r.id), float(r.heartbeat_at))
                    for r in conn.execute(select(instances.c.id, instances.c.heartbeat_at))]
            gone = [i for i, beat in rows if i != self.instance
                    and (beat < now - INSTANCE_TIMEOUT or instance_gone(i))]
            if gone:
                conn.execute(delete(instances).where(instances.c.id.in_(gone)))
            alive = select(instances.c.id)
            stale = (jobs.c.status.in_(("queued", "running"))
                     & (jobs.c.instance.is_(None) | jobs.c.instance.not_in(alive)))
            return conn.execute(update(jobs).where(stale).values(
                status="interrupted", finished_at=now,
                message="interrupted: the server stopped while the job was queued or "
                        "running; POST /api/jobs/{id}/requeue runs it again")).rowcount

    async def _beat(self) -> None:
        while True:
            await asyncio.sleep(HEARTBEAT_INTERVAL)
            with contextlib.suppress(Exception):
                await asyncio.to_thread(self._touch)

    def _touch(self) -> None:
        with self.engine.begin() as conn:
            conn.execute(update(instances).where(instances.c.id == self.instance)
                         .values(heartbeat_at=time.time()))
        self._sweep()

    async def close(self) -> None:
        """Stop running jobs, marking them interrupted (they can be re-queued)."""
        self._closing = True
        for watcher in (self._heartbeat, self._cancels):
            if watcher is not None:
                watcher.cancel()
        tasks = [j.task for j in self._jobs.values() if j.task is not None and not j.finished]
        for t in tasks:
            t.cancel()
        for t in tasks:
            with contextlib.suppress(BaseException):
                await t
        with contextlib.suppress(Exception), self.engine.begin() as conn:
            conn.execute(delete(instances).where(instances.c.id == self.instance))

    # -- reading -----------------------------------------------------------------------------
    def get(self, job_id: str, owner: str | object | None = ANY) -> Job | None:
        """The job (from this process, else from the database); None for an unknown id
        or, when ``owner`` is given, another owner's job."""
        job = self._jobs.get(job_id)
        if job is None:
            row = self._read(job_id)
            if row is None:
                return None
            job = Job.from_row(row)
        return job if owner is ANY or job.owner == owner else None

    async def follow(self, job: Job, after: int = 0, keepalive: float = 15.0
                     ) -> AsyncIterator[dict[str, Any] | None]:
        """:meth:`Job.follow`; for a job another server process runs (sharing the
        database), its row is read every :data:`REMOTE_POLL` seconds and each change is an
        event."""
        if job.id in self._jobs or job.finished:
            async for event in job.follow(after, keepalive):
                yield event
            return
        for event in list(job.events):
            if event["seq"] > after:
                yield event
        quiet = 0.0
        while not job.finished:
            await asyncio.sleep(REMOTE_POLL)
            row = await asyncio.to_thread(self._read, job.id)
            if row is None:
                return
            fresh = Job.from_row(row)
            if fresh.row() == job.row():
                quiet += REMOTE_POLL
                if quiet >= keepalive:
                    quiet = 0.0
                    yield None
                continue
            quiet = 0.0
            started = job.status == "queued" and fresh.status == "running"
            for name in ("status", "message", "started_at", "finished_at", "progress",
                         "result_status", "stored", "requeueable"):
                setattr(job, name, getattr(fresh, name))
            job.emit(job.status if job.finished else "started" if started else "progress")
            yield job.events[-1]

    def _read(self, job_id: str) -> Any:
        with self.engine.connect() as conn:
            return conn.execute(select(jobs).where(jobs.c.id == job_id)).mappings().first()

    def all(self, owner: str | None = None) -> list[Job]:
        """The owner's jobs, oldest first."""
        with self.engine.connect() as conn:
            rows = conn.execute(select(jobs).where(_owned(owner))
                                .order_by(jobs.c.created_at)).mappings().all()
        return [self._jobs.get(r["id"]) or Job.from_row(r) for r in rows]

    @property
    def active(self) -> int:
        """Queued or running jobs of this process."""
        return sum(not j.finished for j in self._jobs.values())

    def active_of(self, owner: str | None) -> int:
        """Queued or running jobs of ``owner`` in this process."""
        return sum(not j.finished and j.owner == owner for j in self._jobs.values())

    # -- writing -----------------------------------------------------------------------------
    def submit(self, kind: str, task: str, args: tuple[Any, ...], *, time_limit: float,
               result_id: str, owner: str | None = None,
               on_success: Callable[[Output], None] | None = None) -> Job:
        """Queue ``task(*args)`` (its result is stored under ``result_id``);
        ``on_success(output)`` runs when it succeeds, before the final event, after the
        kind's hook."""
        self._admit(owner)
        job = Job(id=new_id(), kind=kind, time_limit=time_limit, result_id=result_id,
                  task_name=task, owner=owner)
        job.requeueable = self._keep_args(job.id, args)
        self._insert(job)
        self._start(job, args, on_success)
        return job

    def _admit(self, owner: str | None) -> None:
        if self.active >= self.max_active:
            raise TooManyJobsError(f"{self.max_active} jobs are already queued or running; "
                                   "wait for one to finish or cancel one")
        if self.active_of(owner) >= self.max_per_owner:
            raise TooManyJobsError(f"you already have {self.max_per_owner} jobs queued or "
                                   "running (the limit per client); wait for one to finish "
                                   "or cancel one")

    def _start(self, job: Job, args: tuple[Any, ...],
               on_success: Callable[[Output], None] | None) -> None:
        self._jobs[job.id] = job
        job.emit("queued")
        job.task = asyncio.get_running_loop().create_task(self._run(job, args, on_success))
        self._prune()

    async def requeue(self, job: Job) -> Job:
        """Run an interrupted job again under the same id (and owner)."""
        if job.status != "interrupted" or not job.requeueable:
            raise NotRequeueableError(
                f"job {job.id} is {job.status}: only an interrupted job can be re-queued"
                if job.status != "interrupted" else
                f"job {job.id}'s arguments were not kept: submit it again")
        try:
            args = await asyncio.to_thread(self._load_args, job.id)
        except (OSError, pickle.UnpicklingError, EOFError, AttributeError, ImportError) as exc:
            raise NotRequeueableError(f"job {job.id}'s arguments cannot be read back "
                                      f"({type(exc).__name__}): submit it again") from exc
        self._admit(job.owner)
        fresh = Job(id=job.id, kind=job.kind, time_limit=job.time_limit,
                    result_id=job.result_id, task_name=job.task_name, owner=job.owner,
                    created_at=job.created_at, requeueable=True,
                    message="re-queued: waiting for a worker")
        self._save(fresh, instance=self.instance)
        with self.engine.begin() as conn:
            conn.execute(update(jobs).where(jobs.c.id == job.id).values(cancel_requested=False))
        self._start(fresh, args, None)
        return fresh

    async def cancel(self, job: Job) -> None:
        """Stop a queued or running job and wait until it is marked cancelled. A job that
        another server process runs is asked to stop through the database; this waits (a
        bounded while) for that process to mark it."""
        if job.finished:
            return
        if job.task is not None:
            self._stop(job)
            await asyncio.wait({job.task})
            return
        await asyncio.to_thread(self._request_cancel, job.id)
        for _ in range(40):  # ≤ 20 s: the other process looks every REMOTE_POLL seconds
            row = await asyncio.to_thread(self._read, job.id)
            if row is None or row["status"] in TERMINAL:
                break
            await asyncio.sleep(REMOTE_POLL)
        if row is not None:
            fresh = Job.from_row(row)
            for name in ("status", "message", "finished_at", "progress", "stored"):
                setattr(job, name, getattr(fresh, name))

    @staticmethod
    def _stop(job: Job) -> None:
        """A queued job's task is cancelled; a running one's is stopped (it may keep a
        partial result). Both with no await in between, so the status read holds."""
        if job.status == "running":
            job.stop.set()
        elif job.task is not None:
            job.task.cancel()

    def _request_cancel(self, job_id: str) -> None:
        with self.engine.begin() as conn:
            conn.execute(update(jobs).where(jobs.c.id == job_id).values(cancel_requested=True))

    async def _run(self, job: Job, args: tuple[Any, ...],
                   on_success: Callable[[Output], None] | None) -> None:
        def started() -> None:
            job.status, job.started_at, job.message = "running", time.time(), "running"
            job.emit("started")
            self._save(job)

        def progressed(data: dict[str, Any]) -> None:
            job.progress = data
            job.emit("progress")
            if time.monotonic() - job.persisted_at >= PERSIST_INTERVAL:
                self._save(job)

        try:
            out = await self.pool.run(job.task_name, *args, timeout=job.time_limit,
                                      on_start=started, on_progress=progressed,
                                      stop=job.stop)
            hook = self.hooks.get(job.kind)
            if hook is not None:
                hook(job, args, out)
            if on_success is not None:
                on_success(out)
            job.stored = await asyncio.to_thread(self.store.put, job.result_id, out, job.owner)
        except TaskStoppedError as exc:
            job.status, job.message = "cancelled", "cancelled by request"
            if exc.partial is not None:
                await self._keep_partial(job, exc.partial)
        except asyncio.CancelledError:
            if self._closing:
                job.message = ("interrupted: the server shut down while the job was "
                               f"{job.status}; POST /api/jobs/{job.id}/requeue runs it again")
                job.status = "interrupted"
            else:
                job.status, job.message = "cancelled", "cancelled by request"
        except TimeoutError:
            job.status = "failed"
            job.message = f"stopped: the job ran longer than its time limit of {job.time_limit} s"
        except TaskInputError as exc:
            job.status, job.message = "failed", f"invalid input: {exc}"
        except TaskFailedError as exc:
            job.status, job.message = "failed", f"the computation failed: {exc}"
        else:
            job.status = "succeeded"
            job.result_status = out.summary.get("status")
            job.message = out.summary.get("message", "done")
            if not job.stored:
                job.message += " (the result was too large to keep for download)"
        job.finished_at = time.time()
        if job.status != "interrupted":
            job.requeueable = False
            (self.directory / f"{job.id}.pickle").unlink(missing_ok=True)
        with contextlib.suppress(Exception):  # a database gone at shutdown loses no event
            self._save(job)
        job.emit(job.status)
        self._prune()

    async def _keep_partial(self, job: Job, out: Output) -> None:
        """Store what a stopped task computed (no success hooks run for it)."""
        try:
            job.stored = await asyncio.to_thread(self.store.put, job.result_id, out, job.owner)
        except Exception:  # the cancel stands; only the partial result is lost
            log.exception("job %s: its partial result could not be stored", job.id)
            return
        job.result_status = out.summary.get("status")
        if job.stored:
            job.message = f"cancelled by request; kept: {out.summary.get('message', '')}"

    def _insert(self, job: Job) -> None:
        with self.engine.begin() as conn:
            conn.execute(insert(jobs).values(**job.row(), instance=self.instance,
                                             cancel_requested=False))
        job.persisted_at = time.monotonic()

    def _save(self, job: Job, instance: str | None = None) -> None:
        values = job.row()
        if instance is not None:
            values["instance"] = instance
        with self.engine.begin() as conn:
            conn.execute(update(jobs).where(jobs.c.id == job.id).values(**values))
        job.persisted_at = time.monotonic()

    def _keep_args(self, job_id: str, args: tuple[Any, ...]) -> bool:
        try:
            data = pickle.dumps(args, protocol=pickle.HIGHEST_PROTOCOL)
        except Exception:  # not every argument pickles outside a worker pipe
            return False
        files.write_bytes(self.directory / f"{job_id}.pickle", data)
        return True

    def _load_args(self, job_id: str) -> tuple[Any, ...]:
        # Written by this server (submit), in its own data directory, never uploaded.
        return pickle.loads((self.directory / f"{job_id}.pickle").read_bytes())

    def _prune(self) -> None:
        finished = [j for j in self._jobs.values() if j.finished]
        for job in finished[:max(0, len(finished) - self.max_retained)]:
            del self._jobs[job.id]
        with self.engine.begin() as conn:
            done: Sequence[str] = conn.execute(select(jobs.c.id).where(jobs.c.status.in_(TERMINAL))
                                .order_by(jobs.c.created_at.desc())
                                .offset(self.max_retained)).scalars().all()
            if done:
                conn.execute(delete(jobs).where(jobs.c.id.in_(done)))
        for job_id in done:
            (self.directory / f"{job_id}.pickle").unlink(missing_ok=True)


def _owned(owner: str | None) -> Any:
    return jobs.c.owner.is_(None) if owner is None else jobs.c.owner == owner
