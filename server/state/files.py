"""Files in the data directory, written atomically: a temporary file in the same folder,
flushed (and, when ``durable``, fsynced), then renamed over the target, so a reader (or a
restart after ``kill -9``) sees the old file or the new one, never half of one.

``durable=False`` skips the fsync: the file survives a crash or restart of the server
(the rename is atomic and the data sits in the operating system's cache), but the
newest such files can be lost if the machine itself loses power within the OS's
write-back delay (seconds) — the guarantee SQLite gives in WAL mode with
``synchronous=NORMAL`` (:mod:`server.state.db`). Stored results use it; jobs and
libraries are fsynced."""

from __future__ import annotations

import contextlib
import os
import tempfile
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import IO

#: Prefix of the temporary files; :func:`sweep` removes strays a crash left behind.
TMP_PREFIX = ".tmp-"


@contextlib.contextmanager
def atomic_writer(path: Path, durable: bool = True) -> Iterator[IO[bytes]]:
    """A binary file that becomes ``path`` when the block ends without an exception."""
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=TMP_PREFIX, suffix=path.suffix, dir=path.parent)
    try:
        with os.fdopen(fd, "wb") as f:
            yield f
            f.flush()
            if durable:
                os.fsync(f.fileno())
        os.replace(tmp, path)
    except BaseException:
        with contextlib.suppress(OSError):
            os.unlink(tmp)
        raise


def write_bytes(path: Path, data: bytes, durable: bool = True) -> None:
    with atomic_writer(path, durable) as f:
        f.write(data)


def write_with(path: Path, fill: Callable[[IO[bytes]], None], durable: bool = True) -> None:
    """``fill(file)`` writes the content (e.g. ``numpy.savez``) of ``path``, atomically."""
    with atomic_writer(path, durable) as f:
        fill(f)


def commit(tmp: Path, path: Path) -> None:
    """Move a finished temporary file (written by a worker) into place."""
    with contextlib.suppress(OSError), open(tmp, "rb") as f:
        os.fsync(f.fileno())
    os.replace(tmp, path)


def temp_path(path: Path) -> Path:
    """A unique temporary name beside ``path`` for a worker to write into."""
    fd, tmp = tempfile.mkstemp(prefix=TMP_PREFIX, suffix=path.suffix, dir=path.parent)
    os.close(fd)
    return Path(tmp)


def sweep(directory: Path) -> int:
    """Remove temporary files left by an interrupted write; the number removed."""
    removed = 0
    if directory.is_dir():
        for stray in directory.glob(TMP_PREFIX + "*"):
            with contextlib.suppress(OSError):
                stray.unlink()
                removed += 1
    return removed
