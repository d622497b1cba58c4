"""Worker processes for CPU-heavy work, so the event loop never computes physics.

The simulator is pure Python on floats (it holds the GIL), so threads would share one
core; processes use them all. Each worker is a long-lived process that runs one task at
a time from :data:`server.compute.tasks.walks.TASKS` and talks over a pipe: ``("progress", data)``
messages while it works, then ``("done", result)``, ``("input_error", text)`` or
``("error", text)``. A task that overruns its time limit, or whose caller is cancelled,
is stopped by killing its worker, which is replaced at once — the only way to stop
compiled scipy code mid-call, and it leaves no half-finished state behind.

A task named in :data:`server.compute.tasks.walks.STOPPABLE` can instead be *stopped*: it
takes a ``cancel()`` callable, looks at it between parts of its work and then returns what
it has so far. :meth:`WorkerPool.run` with a ``stop`` event asks for that, waits up to
:data:`STOP_GRACE` seconds for the partial result and raises :class:`TaskStoppedError`
carrying it (or None: the task was not stoppable, or did not answer in time and its worker
was killed).

Processes are forked from a forkserver that has imported gaitcore (and the tasks), so a
replacement starts in milliseconds, and no process is forked from the threaded server.

The server reads a worker's messages without blocking (:class:`_Frames`): a result of a
few hundred kilobytes (a walk's JSON body and table) arrives in pieces while the worker
writes it, and a blocking read would hold the event loop until the worker — on a busy
machine, descheduled between pieces — had written the last one.
"""

from __future__ import annotations

import asyncio
import contextlib
import gc
import logging
import multiprocessing as mp
import os
import signal
import struct
import time
from collections.abc import Awaitable, Callable
from dataclasses import dataclass
from multiprocessing.connection import Connection
from multiprocessing.reduction import ForkingPickler
from typing import Any

log = logging.getLogger("server.compute.workers")

_CONTEXT = mp.get_context("forkserver")
_CONTEXT.set_forkserver_preload(["server.compute.tasks.walks"])

#: Each worker runs one task at a time and the pool supplies the parallelism, so the BLAS
#: libraries get one thread each: idle OpenBLAS threads spin and, with 2 cores and 4
#: workers, halved the throughput of short simulations.
_SINGLE_THREADED = {"OPENBLAS_NUM_THREADS": "1", "OMP_NUM_THREADS": "1",
                    "MKL_NUM_THREADS": "1"}


def _limit_threads() -> None:
    # Read by the forkserver when it starts (on the first worker), before it imports numpy.
    for name, value in _SINGLE_THREADED.items():
        os.environ.setdefault(name, value)


class TaskInputError(ValueError):
    """The task's gaitcore call rejected its input (gaitcore's ValueError sentence)."""


class TaskFailedError(RuntimeError):
    """The task raised something else, or its worker died."""


class TaskStoppedError(Exception):
    """The task was stopped on request; ``partial`` is what it returned (None: nothing)."""

    def __init__(self, partial: Any = None):
        super().__init__("stopped on request")
        self.partial = partial


#: Longest wait for a stopped task to hand back its partial result [s]; it looks at its
#: cancel flag between parts of its work (a basin's blocks: a few seconds each).
STOP_GRACE = 30.0


class ClientGoneError(Exception):
    """The client of a synchronous request disconnected; its task was stopped."""


#: Tasks of the server itself (not gaitcore work), found by module and name in a worker.
SERVER_TASKS = {"write_csv": ("server.state.results", "write_csv"),
                "viz_export": ("server.compute.exports", "export_walk")}


@dataclass(frozen=True)
class Prepared:
    """A task's arguments made in the worker: ``build(*inputs)`` returns them (a gaitcore
    ``ValueError`` raised there is the task's input error). For a request whose
    arguments take CPU to make — a walker's model and its checks from the validated
    request — so that the event loop only hands the request over. ``build`` must be
    picklable (a module-level function or a class's method)."""

    build: Callable[..., tuple[Any, ...]]
    inputs: tuple[Any, ...]


@dataclass(frozen=True)
class Keep:
    """A task whose :class:`server.api.convert.Output` the worker stores itself: it writes
    the result's files into the result store's ``directory``
    (:func:`server.state.results.written`) and hands back a
    :class:`server.state.results.Written` — the body, and the row the store's writer
    commits — so that neither the arrays nor their writing pass through the server
    process. ``args`` are the task's arguments (one :class:`Prepared`, or plain)."""

    args: tuple[Any, ...]
    directory: str
    result_id: str
    max_bytes: int

    def store(self, output: Any) -> Any:
        from server.state.results import written

        return written(self.directory, self.result_id, output, self.max_bytes)


def _arguments(args: tuple[Any, ...]) -> tuple[Any, ...]:
    if len(args) == 1 and isinstance(args[0], Prepared):
        return tuple(args[0].build(*args[0].inputs))
    return args


def _task(name: str, cancel: Callable[[], bool]) -> Callable[..., Any]:
    import functools

    from server.compute.tasks.walks import STOPPABLE, TASKS

    if name in SERVER_TASKS:
        import importlib

        module, attr = SERVER_TASKS[name]
        fn = getattr(importlib.import_module(module), attr)
        return lambda *args, progress: fn(*args)
    if name in STOPPABLE:
        return functools.partial(TASKS[name], cancel=cancel)
    return TASKS[name]


def _worker_main(conn: Connection, stop: Any) -> None:
    from pydantic import ValidationError

    # The imported modules (and, after the warm-up, the compiled kernels) live as long as
    # the process: frozen out of the collector's view, its full collections — which a
    # walk's response, thousands of small lists, triggers — no longer traverse them
    # (about 0.8 ms a 10-step walk, on average).
    gc.freeze()

    # Ctrl-C or a SIGTERM to the process group stops the server, which stops us (SIGKILL,
    # after marking our job interrupted); if the server dies, our pipe closes and we exit.
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    signal.signal(signal.SIGTERM, signal.SIG_IGN)

    def progress(data: dict[str, Any]) -> None:
        conn.send(("progress", data))

    while True:
        try:
            name, args = conn.recv()
        except (EOFError, OSError):
            return
        keep = args[0] if len(args) == 1 and isinstance(args[0], Keep) else None
        try:
            result = _task(name, stop.is_set)(*_arguments(args if keep is None else keep.args),
                                              progress=progress)
            if keep is not None:
                result = keep.store(result)
        except ValidationError as exc:
            conn.send(("error", f"ValidationError: {exc}"))
        except ValueError as exc:
            conn.send(("input_error", str(exc)))
        except Exception as exc:  # reported to the caller, the worker carries on
            conn.send(("error", f"{type(exc).__name__}: {exc}"))
        else:
            conn.send(("done", result))
            if name == "warm_up":
                gc.freeze()


class _Frames:
    """Messages of a :class:`multiprocessing.connection.Connection`, cut from the bytes as
    they arrive: each is a 4-byte big-endian length (-1: an 8-byte length follows) and a
    pickle — the framing ``Connection.send`` writes."""

    def __init__(self) -> None:
        self._buffer = bytearray()

    def feed(self, data: bytes) -> list[Any]:
        """The messages completed by ``data``."""
        buf = self._buffer
        buf += data
        out, start = [], 0
        while True:
            if len(buf) - start < 4:
                break
            (size,) = struct.unpack_from("!i", buf, start)
            head = 4
            if size == -1:
                if len(buf) - start < 12:
                    break
                (size,) = struct.unpack_from("!Q", buf, start + 4)
                head = 12
            if len(buf) - start - head < size:
                break
            body = memoryview(buf)[start + head:start + head + size]
            try:
                out.append(ForkingPickler.loads(body))
            finally:
                body.release()
            start += head + size
        del buf[:start]
        return out


#: Most bytes read from a worker's pipe per wake-up of the event loop.
_READ_CHUNK = 1 << 20


class _Worker:
    def __init__(self) -> None:
        self.conn, child = _CONTEXT.Pipe()
        #: Set by the server to ask a stoppable task for its partial result.
        self.stop = _CONTEXT.Event()
        self.process = _CONTEXT.Process(target=_worker_main, args=(child, self.stop),
                                        daemon=True)
        self.process.start()
        child.close()

    async def call(self, name: str, args: tuple[Any, ...],
                   on_progress: Callable[[dict[str, Any]], None] | None) -> Any:
        loop = asyncio.get_running_loop()
        inbox: asyncio.Queue[tuple[str, Any]] = asyncio.Queue()
        fd = self.conn.fileno()
        frames = _Frames()

        def readable() -> None:
            try:
                data = os.read(fd, _READ_CHUNK)
            except BlockingIOError:
                return
            except OSError:
                data = b""
            if not data:  # end of file: the worker is gone
                loop.remove_reader(fd)
                inbox.put_nowait(("died", f"worker process exited "
                                          f"(code {self.process.exitcode})"))
                return
            for message in frames.feed(data):
                inbox.put_nowait(message)

        self.stop.clear()
        try:
            os.set_blocking(fd, True)  # the task's arguments go out whole
            self.conn.send((name, args))
            os.set_blocking(fd, False)
        except OSError as exc:  # the worker died (or the pool closed) before the task
            raise TaskFailedError(f"worker process unavailable ({exc})") from exc
        loop.add_reader(fd, readable)
        try:
            while True:
                kind, payload = await inbox.get()
                if kind == "progress":
                    if on_progress is not None:
                        on_progress(payload)
                    continue
                if kind == "done":
                    return payload
                if kind == "input_error":
                    raise TaskInputError(payload)
                raise TaskFailedError(payload)
        finally:
            loop.remove_reader(fd)

    def kill(self) -> None:
        with contextlib.suppress(OSError):
            self.process.kill()
        self.process.join(5)
        with contextlib.suppress(OSError):
            self.conn.close()

    @property
    def alive(self) -> bool:
        return self.process.is_alive()


class WorkerPool:
    """``size`` worker processes; :meth:`run` waits (FIFO) for an idle one.

    Args:
        size: number of processes.
        name: for log messages.
    """

    def __init__(self, size: int, name: str):
        self.size, self.name = size, name
        self._idle: asyncio.Queue[_Worker] = asyncio.Queue()
        self._all: set[_Worker] = set()
        self._tasks: set[asyncio.Task[None]] = set()
        #: Replacement workers being started (:meth:`close` waits for them).
        self._starting: set[asyncio.Future[_Worker]] = set()
        self.waiting = 0
        self.busy = 0
        #: Exponentially weighted mean of recent task durations [s] (warm-up excluded).
        self.mean_duration = 0.0

    def expected_wait(self) -> float:
        """Seconds a task submitted now would wait for a worker: the tasks ahead of it
        beyond the free workers, each taking the recent mean duration, shared by the
        workers."""
        ahead = self.waiting + self.busy - self.size + 1
        return max(0, ahead) * self.mean_duration / self.size

    def _record(self, seconds: float) -> None:
        self.mean_duration = (seconds if self.mean_duration == 0.0
                              else 0.8 * self.mean_duration + 0.2 * seconds)

    async def start(self) -> None:
        """Start the processes and run the warm-up task on each."""
        _limit_threads()
        workers = await asyncio.gather(*(asyncio.to_thread(_Worker) for _ in range(self.size)))
        for w in workers:
            self._all.add(w)
        await asyncio.gather(*(w.call("warm_up", (), None) for w in workers))
        for w in workers:
            self._idle.put_nowait(w)

    async def run(self, name: str, *args: Any, timeout: float | None = None,
                  on_start: Callable[[], None] | None = None,
                  on_progress: Callable[[dict[str, Any]], None] | None = None,
                  stop: asyncio.Event | None = None) -> Any:
        """Run task ``name`` in a worker; :class:`TimeoutError` after ``timeout`` seconds
        of running (queueing not counted). ``on_start`` is called when a worker takes it,
        ``on_progress`` with each progress report. Once ``stop`` is set the task is
        stopped (:class:`TaskStoppedError`, module docstring)."""
        self.waiting += 1
        try:
            worker = await self._idle.get()
        finally:
            self.waiting -= 1
        self.busy += 1
        t0 = time.monotonic()
        try:
            if on_start is not None:
                on_start()
            async with asyncio.timeout(timeout):
                result = await self._call(worker, name, args, on_progress, stop)
        except (TaskInputError, TaskFailedError, TaskStoppedError) as exc:
            if isinstance(exc, TaskStoppedError) and exc.partial is None:
                self._background(self._replace(worker))
                raise
            self._record(time.monotonic() - t0)
            self._release(worker)
            raise
        except BaseException as exc:  # time limit or cancellation: the worker is mid-task
            if isinstance(exc, TimeoutError):  # it took at least this long
                self._record(time.monotonic() - t0)
            self._background(self._replace(worker))
            raise
        finally:
            self.busy -= 1
        self._record(time.monotonic() - t0)
        self._release(worker)
        return result

    async def _call(self, worker: _Worker, name: str, args: tuple[Any, ...],
                    on_progress: Callable[[dict[str, Any]], None] | None,
                    stop: asyncio.Event | None) -> Any:
        """``worker.call``, or, once ``stop`` is set, :class:`TaskStoppedError` with the
        partial result of a stoppable task (None: the worker must be replaced)."""
        if stop is None:  # no task of its own to race against: one fewer per request
            return await worker.call(name, args, on_progress)
        call = asyncio.ensure_future(worker.call(name, args, on_progress))
        asked = asyncio.ensure_future(stop.wait())
        try:
            await asyncio.wait({call, asked}, return_when=asyncio.FIRST_COMPLETED)
        except BaseException:
            call.cancel()
            raise
        finally:
            asked.cancel()
        if call.done():
            return call.result()
        from server.compute.tasks.walks import STOPPABLE

        if name in STOPPABLE:
            worker.stop.set()
            with contextlib.suppress(TimeoutError, TaskInputError, TaskFailedError):
                raise TaskStoppedError(await asyncio.wait_for(asyncio.shield(call),
                                                              STOP_GRACE))
        call.cancel()
        with contextlib.suppress(BaseException):
            await call
        raise TaskStoppedError(None)

    def _release(self, worker: _Worker) -> None:
        if worker.alive:
            self._idle.put_nowait(worker)
        else:
            self._background(self._replace(worker))

    def _background(self, coro: Any) -> None:
        task = asyncio.get_running_loop().create_task(coro)
        self._tasks.add(task)
        task.add_done_callback(self._tasks.discard)

    async def _replace(self, worker: _Worker) -> None:
        self._all.discard(worker)
        await asyncio.to_thread(worker.kill)
        # Shielded: a close() meanwhile waits for this worker and stops it. Dropped half-
        # started, its process would look for the stop event the server had just removed.
        starting = asyncio.ensure_future(asyncio.to_thread(_Worker))
        self._starting.add(starting)
        starting.add_done_callback(self._starting.discard)
        try:
            fresh = await asyncio.shield(starting)
        except Exception:  # pragma: no cover - the pool shrinks rather than crash
            log.exception("%s: could not start a replacement worker", self.name)
            return
        self._all.add(fresh)
        self._idle.put_nowait(fresh)

    async def close(self) -> None:
        for task in list(self._tasks):
            task.cancel()
        started = await asyncio.gather(*self._starting, return_exceptions=True)
        self._all.update(w for w in started if isinstance(w, _Worker))
        workers, self._all = list(self._all), set()
        await asyncio.gather(*(asyncio.to_thread(w.kill) for w in workers),
                             return_exceptions=True)


async def run_watched(pool: WorkerPool, name: str, *args: Any, timeout: float | None,
                      gone: Callable[[], Awaitable[None]] | None = None) -> Any:
    """:meth:`WorkerPool.run`, stopped (:class:`ClientGoneError`) as soon as ``gone()``
    returns — the client disconnected, so nobody waits for the result."""
    if gone is None:
        from server.api.access import disconnected

        gone = disconnected
    run = asyncio.ensure_future(pool.run(name, *args, timeout=timeout))
    watch = asyncio.ensure_future(gone())
    try:
        await asyncio.wait({run, watch}, return_when=asyncio.FIRST_COMPLETED)
    except BaseException:
        run.cancel()
        raise
    finally:
        watch.cancel()
    if run.done():
        return run.result()
    run.cancel()
    with contextlib.suppress(BaseException):
        await run
    raise ClientGoneError(name)

