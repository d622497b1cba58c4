"""Parameter sweeps: many independent cases ``fn(**params)`` on any executor.

A sweep runs one function over a grid of parameters and collects the results into
arrays shaped like the grid. The grid is either a mapping ``name → 1-D array`` (the
Cartesian product, in ``numpy.meshgrid(..., indexing="ij")`` order) or an explicit list
of parameter dicts (a 1-D grid).

Work goes to a :class:`concurrent.futures.Executor`: by default a local
``ProcessPoolExecutor`` on every core, or any executor passed in. A Dask cluster is one
of those, through ``dask.distributed.Client(address).get_executor()`` (docs/dask.md);
gaitcore itself never imports dask. Cases are sent in tasks of ``chunksize`` cases, so
that scheduling overhead stays small against cases of a few milliseconds.

Expected outcomes are data, not exceptions: a case that raises is
resubmitted up to ``retries`` times and then recorded with its error message; a
cancelled sweep returns what finished, with :attr:`SweepStatus.CANCELLED`.
"""

from __future__ import annotations

import concurrent.futures as cf
import enum
import itertools
import math
import os
import threading
import traceback
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
import numpy.typing as npt

Progress = Callable[[int, int], None]
Cancel = threading.Event | Callable[[], bool]

#: How often a waiting sweep looks at its cancel flag when nothing completes [s].
_POLL = 0.1


class SweepStatus(enum.StrEnum):
    COMPLETED = "completed"
    CANCELLED = "cancelled"


@dataclass(frozen=True, eq=False)
class SweepResult:
    """The outcome of :func:`sweep`, every array shaped like the grid.

    Attributes:
        status, message: completed or cancelled, and a sentence saying how many cases
            failed.
        names: parameter names, in grid-axis order.
        axes: ``name → 1-D array`` for a Cartesian grid; ``None`` for an explicit list.
        params: the parameter dict of every case, a grid-shaped object array.
        values: ``key → array`` of shape ``grid_shape + value_shape``; a function that
            returns a scalar or an array gives the single key ``"value"``, one that
            returns a dict gives its keys. Cases without a result hold NaN.
        ok: which cases returned a value.
        errors: the last error message of each failed case (``""`` when ok,
            ``"cancelled"`` when it never ran).
        attempts: how many times each case was submitted.
    """

    status: SweepStatus
    message: str
    names: tuple[str, ...]
    axes: dict[str, np.ndarray] | None
    params: np.ndarray
    values: dict[str, np.ndarray]
    ok: np.ndarray
    errors: np.ndarray
    attempts: np.ndarray

    @property
    def shape(self) -> tuple[int, ...]:
        return self.ok.shape

    @property
    def value(self) -> np.ndarray:
        """The single result array of a function that returns one value per case."""
        if len(self.values) != 1:
            raise ValueError(f"this sweep has several values {sorted(self.values)}; "
                             "index .values by name")
        return next(iter(self.values.values()))


def expand_grid(grid: Mapping[str, npt.ArrayLike] | Sequence[Mapping[str, Any]]
                ) -> tuple[tuple[str, ...], dict[str, np.ndarray] | None, list[dict], tuple]:
    """``(names, axes, cases, shape)`` of a grid (see the module docstring)."""
    if isinstance(grid, Mapping):
        if not grid:
            raise ValueError("grid must name at least one parameter")
        axes = {}
        for name, values in grid.items():
            arr = np.asarray(values)
            if not isinstance(name, str) or not name.isidentifier():
                raise ValueError(f"grid keys must be parameter names, got {name!r}")
            if arr.ndim != 1 or arr.size < 1:
                raise ValueError(f"grid[{name!r}] must be a non-empty 1-D array, got shape "
                                 f"{arr.shape}")
            axes[name] = arr
        names = tuple(axes)
        cases = [dict(zip(names, (v.item() if hasattr(v, "item") else v for v in combo),
                          strict=True))
                 for combo in itertools.product(*axes.values())]
        return names, axes, cases, tuple(a.size for a in axes.values())
    cases = [dict(c) for c in grid]
    if not cases or not all(isinstance(c, dict) for c in grid):
        raise ValueError("grid must be a dict of 1-D arrays or a non-empty list of dicts")
    names = tuple(dict.fromkeys(k for c in cases for k in c))
    return names, None, cases, (len(cases),)


def _run_chunk(fn: Callable[..., Any], cases: list[tuple[int, int, dict]]
               ) -> list[tuple[int, bool, Any]]:
    """Worker side: ``(index, ok, value or error message)`` for each case
    ``(index, attempt, params)`` of a task. The attempt number is not used here: it makes
    a resubmitted case a new task for executors that name tasks by their arguments
    (Dask's, by default), which would otherwise hand back the first failure."""
    out = []
    for index, _attempt, params in cases:
        try:
            out.append((index, True, fn(**params)))
        except Exception as exc:  # a failed case is data: it is retried, then recorded
            out.append((index, False, _describe(exc)))
    return out


def _describe(exc: BaseException) -> str:
    text = "".join(traceback.format_exception_only(type(exc), exc)).strip()
    return text or type(exc).__name__


def _cancelled(cancel: Cancel | None) -> bool:
    if cancel is None:
        return False
    return cancel.is_set() if isinstance(cancel, threading.Event) else bool(cancel())


def sweep(fn: Callable[..., Any],
          grid: Mapping[str, npt.ArrayLike] | Sequence[Mapping[str, Any]], *,
          executor: cf.Executor | None = None, workers: int | None = None,
          retries: int = 1, progress: Progress | None = None, cancel: Cancel | None = None,
          chunksize: int | None = None) -> SweepResult:
    """Evaluate ``fn(**params)`` for every case of ``grid``.

    Args:
        fn: a picklable (module-level) function returning a number, an array of a fixed
            shape, or a dict of those.
        grid: ``name → 1-D array`` (Cartesian product) or a list of parameter dicts.
        executor: where to run; default a ``ProcessPoolExecutor`` of ``workers``
            processes, created and shut down here. An executor passed in is left open.
        workers: processes of the default pool, ≥ 1 (default every core).
        retries: resubmissions of a case that raised, ≥ 0.
        progress: called as ``progress(done, total)`` (cases) after each task.
        cancel: a ``threading.Event`` or a callable; when set, pending tasks are
            cancelled and the sweep returns what finished.
        chunksize: cases per task, ≥ 1 (default: about four tasks per worker).
    """
    if not callable(fn):
        raise ValueError(f"fn must be callable, got {fn!r}")
    if isinstance(retries, bool) or not isinstance(retries, int) or retries < 0:
        raise ValueError(f"retries must be an integer ≥ 0, got {retries!r}")
    if executor is not None and not isinstance(executor, cf.Executor):
        raise ValueError("executor must be a concurrent.futures.Executor (for Dask: "
                         f"Client(...).get_executor()), got {type(executor).__name__}")
    if workers is not None and (isinstance(workers, bool) or not isinstance(workers, int)
                                or workers < 1):
        raise ValueError(f"workers must be an integer ≥ 1, got {workers!r}")
    names, axes, cases, shape = expand_grid(grid)
    n_workers = workers or os.cpu_count() or 1
    if chunksize is None:
        chunksize = max(1, math.ceil(len(cases) / (4 * n_workers)))
    if isinstance(chunksize, bool) or not isinstance(chunksize, int) or chunksize < 1:
        raise ValueError(f"chunksize must be an integer ≥ 1, got {chunksize!r}")
    run = _Run(fn, cases, retries, progress, cancel, chunksize)
    if executor is None:
        with cf.ProcessPoolExecutor(max_workers=n_workers) as pool:
            run.execute(pool)
    else:
        run.execute(executor)
    return run.result(names, axes, shape)


class _Run:
    """The bookkeeping of one sweep: submissions, attempts, outcomes."""

    def __init__(self, fn, cases, retries, progress, cancel, chunksize):
        self.fn, self.cases, self.retries = fn, cases, retries
        self.progress, self.cancel, self.chunksize = progress, cancel, chunksize
        n = len(cases)
        self.outcome: list[Any] = [None] * n
        self.ok = np.zeros(n, dtype=bool)
        self.errors = np.full(n, "cancelled", dtype=object)
        self.attempts = np.zeros(n, dtype=int)
        self.done = 0
        self.was_cancelled = False

    def _submit(self, executor: cf.Executor, indices: list[int], pending: dict) -> None:
        for start in range(0, len(indices), self.chunksize):
            part = indices[start:start + self.chunksize]
            self.attempts[part] += 1
            chunk = [(i, int(self.attempts[i]), self.cases[i]) for i in part]
            pending[executor.submit(_run_chunk, self.fn, chunk)] = part

    def execute(self, executor: cf.Executor) -> None:
        pending: dict[cf.Future, list[int]] = {}
        self._submit(executor, list(range(len(self.cases))), pending)
        while pending:
            if _cancelled(self.cancel):
                self.was_cancelled = True
                for future in pending:
                    future.cancel()
                return
            finished, _ = cf.wait(pending, timeout=_POLL, return_when=cf.FIRST_COMPLETED)
            for future in finished:
                part = pending.pop(future)
                self._collect(executor, future, part, pending)

    def _collect(self, executor, future: cf.Future, part: list[int], pending: dict) -> None:
        try:
            rows = future.result()
        except Exception as exc:  # the task itself failed (worker died, pickling, …)
            rows = [(i, False, _describe(exc)) for i in part]
        again = []
        for index, ok, value in rows:
            if ok:
                self.outcome[index], self.ok[index], self.errors[index] = value, True, ""
            else:
                self.errors[index] = value
                if self.attempts[index] <= self.retries:
                    again.append(index)
                    continue
            self.done += 1
        if again:
            try:
                self._submit(executor, again, pending)
            except Exception as exc:  # e.g. a broken pool refuses new work
                for index in again:
                    self.errors[index] = f"{self.errors[index]} (resubmission failed: " \
                                         f"{_describe(exc)})"
                    self.done += 1
        if self.progress is not None:
            self.progress(self.done, len(self.cases))

    def result(self, names, axes, shape) -> SweepResult:
        values = _stack(self.outcome, self.ok)
        params = np.empty(len(self.cases), dtype=object)
        params[:] = self.cases
        failed = int((~self.ok).sum() - (self.errors == "cancelled").sum())
        status = SweepStatus.CANCELLED if self.was_cancelled else SweepStatus.COMPLETED
        message = (f"{status.value}: {int(self.ok.sum())} of {len(self.cases)} cases "
                   f"returned a value, {failed} failed")
        return SweepResult(status=status, message=message, names=names, axes=axes,
                           params=params.reshape(shape),
                           values={k: v.reshape(shape + v.shape[1:]) for k, v in values.items()},
                           ok=self.ok.reshape(shape), errors=self.errors.reshape(shape),
                           attempts=self.attempts.reshape(shape))


def _stack(outcome: list[Any], ok: np.ndarray) -> dict[str, np.ndarray]:
    """Case results → ``key → array (n, *value_shape)``, NaN (or None) where missing."""
    good = [o for o, k in zip(outcome, ok, strict=True) if k]
    if not good:
        return {"value": np.full(len(outcome), np.nan)}
    keys = list(good[0]) if isinstance(good[0], Mapping) else None
    out = {}
    for key in keys or ["value"]:
        samples = [np.asarray(o[key] if keys else o) for o in good]
        first = samples[0]
        if any(s.shape != first.shape for s in samples):
            raise ValueError(f"fn returned values of different shapes for {key!r}: every "
                             "case must return the same shape")
        numeric = all(np.issubdtype(s.dtype, np.number) or s.dtype == bool for s in samples)
        arr = (np.full((len(outcome), *first.shape), np.nan) if numeric
               else np.full((len(outcome), *first.shape), None, dtype=object))
        for i, o in enumerate(outcome):
            if ok[i]:
                arr[i] = o[key] if keys else o
        out[key] = arr
    return out


__all__ = ["SweepResult", "SweepStatus", "expand_grid", "sweep"]
