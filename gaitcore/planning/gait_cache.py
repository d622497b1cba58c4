"""An on-disk cache of a walker library's optimal flat gaits.

The optimal gaits of a walker library (:func:`~gaitcore.planning.walker_library.optimal_gaits`,
one SLSQP search per step length) cost minutes for RABBIT; the primitives built on them
cost less on all cores. A second build of the same library reads the gaits back instead.

An entry is keyed by the SHA-256 of everything the gaits depend on: the walker's full
description (:func:`~gaitcore.planning.library.describe_walker`), the optimiser's inputs
(the step lengths in order, since each search is warm-started from the previous optimum,
the target speed, the limits, the Bézier degree), the sources of the optimiser and of
the walker's dynamics (an edit of either changes the gaits), the numpy and scipy
versions, and :data:`FORMAT`. What the optimiser does not read (the height changes,
shapes, lean, elevation, smoothing, intervals) is left out of the key: libraries that
differ only there share their gaits.

An entry holds its key, its format and a SHA-256 of its arrays; one whose file cannot be
read, whose key or format differs, whose arrays do not hash to the stored sum or do not
form valid constraints is a miss (and is overwritten), never trusted. Entries are
written to a temporary file and renamed, so concurrent builds never read half a file.
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
import os
import tempfile
import zipfile
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
import scipy

from gaitcore.model.walker import Walker
from gaitcore.planning.library import describe_walker
from gaitcore.vhc.outputs import VirtualConstraint

if TYPE_CHECKING:
    from gaitcore.planning.walker_library import GaitLibrarySpec

#: The entry layout's version: a change of layout or of what the key holds raises it.
FORMAT = 1
#: The packages whose sources the optimal gaits depend on (the optimiser, the closed
#: form of the zero dynamics, the walker's dynamics), relative to ``gaitcore/``.
SOURCES = ("vhc", "model")
_ARRAYS = ("H0", "c", "theta_plus", "theta_minus", "coefficients")


def _source_digest() -> str:
    root = Path(__file__).resolve().parent.parent
    h = hashlib.sha256()
    for package in SOURCES:
        for path in sorted((root / package).rglob("*.py")):
            h.update(str(path.relative_to(root)).encode())
            h.update(path.read_bytes())
    return h.hexdigest()


def gait_inputs(walker: Walker, spec: GaitLibrarySpec) -> dict:
    """Everything the optimal gaits of ``spec`` for ``walker`` depend on, as plain data."""
    return {"format": FORMAT, "walker": describe_walker(walker),
            "step_lengths": list(spec.step_lengths), "speed": spec.speed,
            "degree": spec.degree,
            # every field of the limits, a field added later included (a tuple of
            # torque limits is written as a list)
            "limits": dataclasses.asdict(spec.limits),
            "sources": _source_digest(), "numpy": np.__version__, "scipy": scipy.__version__}


def gait_key(walker: Walker, spec: GaitLibrarySpec) -> str:
    """The SHA-256 (hex) of :func:`gait_inputs`: the entry's file name."""
    text = json.dumps(gait_inputs(walker, spec), sort_keys=True, allow_nan=True)
    return hashlib.sha256(text.encode()).hexdigest()


def _checksum(arrays: dict[str, np.ndarray]) -> str:
    h = hashlib.sha256()
    for name in _ARRAYS:
        a = np.ascontiguousarray(arrays[name])
        h.update(name.encode())
        h.update(str((a.dtype.str, a.shape)).encode())
        h.update(a.tobytes())
    return h.hexdigest()


def entry_path(directory: str | os.PathLike, key: str) -> Path:
    return Path(directory) / f"gaits-{key}.npz"


def load_gaits(directory: str | os.PathLike, key: str) -> list[VirtualConstraint] | None:
    """The gaits stored under ``key``, or None when there is no valid entry."""
    path = entry_path(directory, key)
    try:
        with np.load(path, allow_pickle=False) as f:
            meta = json.loads(str(f["meta"]))
            arrays = {name: np.array(f[name]) for name in _ARRAYS}
    except FileNotFoundError:
        return None
    except (OSError, ValueError, KeyError, EOFError, zipfile.BadZipFile, json.JSONDecodeError):
        return None
    if not (isinstance(meta, dict) and meta.get("format") == FORMAT
            and meta.get("key") == key and meta.get("checksum") == _checksum(arrays)):
        return None
    try:
        return [VirtualConstraint(h0, c, float(tp), float(tm), a)
                for h0, c, tp, tm, a in zip(*(arrays[name] for name in _ARRAYS), strict=True)]
    except (ValueError, TypeError, IndexError):
        return None


def store_gaits(directory: str | os.PathLike, key: str,
                gaits: list[VirtualConstraint]) -> Path:
    """Write ``gaits`` under ``key`` (atomically: a temporary file, then a rename)."""
    if not gaits:
        raise ValueError("store_gaits: no gaits to store")
    if any(g.linear for g in gaits):
        raise ValueError("store_gaits: the gaits must be Bézier constraints")
    arrays = {"H0": np.stack([np.asarray(g.H0) for g in gaits]),
              "c": np.stack([np.asarray(g.c) for g in gaits]),
              "theta_plus": np.array([g.theta_plus for g in gaits], dtype=float),
              "theta_minus": np.array([g.theta_minus for g in gaits], dtype=float),
              "coefficients": np.stack([np.asarray(g.coefficients, dtype=float)
                                        for g in gaits])}
    meta = json.dumps({"format": FORMAT, "key": key, "checksum": _checksum(arrays)})
    members: dict[str, Any] = {"meta": np.array(meta), **arrays}
    directory = Path(directory)
    directory.mkdir(parents=True, exist_ok=True)
    path = entry_path(directory, key)
    fd, tmp = tempfile.mkstemp(dir=directory, prefix=".gaits-", suffix=".npz")
    try:
        with os.fdopen(fd, "wb") as out:
            np.savez(out, **members)
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise
    return path


__all__ = ["FORMAT", "entry_path", "gait_inputs", "gait_key", "load_gaits", "store_gaits"]
