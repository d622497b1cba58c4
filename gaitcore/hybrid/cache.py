"""Keep numba's on-disk cache of the simulator's kernels consistent with their sources.

numba keys a cached kernel by its own source file only. A kernel that calls a kernel of
another module carries a compiled copy of it, so after an edit of ``integrator.py`` the
cache of ``kernel.py`` would still hold the old integrator, and in one process the first
copy loaded wins. :func:`refresh` therefore stamps the cache with a hash of every kernel
module and drops the kernels' cache files when the hash changes. It runs when
:mod:`gaitcore.hybrid.kernel` is imported, before any kernel is loaded.
"""

from __future__ import annotations

import hashlib
from pathlib import Path

from numba.core import config
from numba.core.caching import UserProvidedCacheLocator

#: The modules whose compiled functions call one another.
MODULES = ("batch", "clearance_bound", "compass_kernel", "controllers", "events_kernel",
           "integrator", "kernel", "terrain_kernel", "walker_kernel")
#: Kernels of other packages compiled into these (their edits drop these caches too).
CALLED = ("../model/kernels.py", "../vhc/hzd_kernel.py")
_STAMP = "gaitcore-kernels.sha256"


def _digest(here: Path) -> str:
    h = hashlib.sha256()
    for name in MODULES:
        try:
            h.update((here / f"{name}.py").read_bytes())
        except OSError:
            h.update(name.encode())
    for rel in CALLED:
        try:
            h.update((here / rel).read_bytes())
        except OSError:
            h.update(rel.encode())
    return h.hexdigest()


def cache_dirs(here: Path) -> list[Path]:
    """Where numba keeps these modules' cache: next to the sources, and under
    ``NUMBA_CACHE_DIR`` when that is set."""
    dirs = [here / "__pycache__"]
    cache_dir = getattr(config, "CACHE_DIR", "")
    if cache_dir:
        sub = UserProvidedCacheLocator.get_suitable_cache_subpath(str(here / "kernel.py"))
        dirs.append(Path(cache_dir) / sub)
    return dirs


def refresh() -> None:
    """Drop the kernels' cache files where they were compiled from other sources."""
    here = Path(__file__).resolve().parent
    digest = _digest(here)
    for d in cache_dirs(here):
        stamp = d / _STAMP
        try:
            if stamp.read_text() == digest:
                continue
        except OSError:
            pass
        if not d.is_dir():
            continue
        try:
            for f in d.iterdir():
                if f.suffix in (".nbi", ".nbc") and f.name.split(".")[0] in MODULES:
                    f.unlink(missing_ok=True)
            stamp.write_text(digest)
        except OSError:  # a read-only install: its cache was built from these sources
            continue
