"""Server settings: limits and switches, from ``create_app`` arguments or the environment."""

from __future__ import annotations

import json
import os
from dataclasses import dataclass, field, fields, replace
from pathlib import Path
from typing import Any

from gaitcore import LibrarySpec

#: Prefix of the environment variables read by :meth:`Settings.from_env`.
ENV_PREFIX = "GAIT_EXPLORER_"


#: Host names served by default: this machine's (a DNS-rebinding page names its own host).
LOCAL_HOSTS = ("localhost", "127.0.0.1", "::1")


def default_data_dir() -> Path:
    """A per-user data directory (XDG): ``$XDG_DATA_HOME/gait-explorer`` or
    ``~/.local/share/gait-explorer``."""
    base = os.environ.get("XDG_DATA_HOME") or os.path.join(os.path.expanduser("~"), ".local",
                                                           "share")
    return Path(base) / "gait-explorer"


def _cpu_count() -> int:
    return max(1, len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity")
               else (os.cpu_count() or 1))


@dataclass(frozen=True)
class Settings:
    """What the server allows and how much it keeps.

    Attributes:
        cors_origins: origins allowed by CORS; empty (the default) turns CORS off.
        max_body_bytes: largest request body [bytes]; larger ones get 413.
        compute_workers: worker processes for synchronous requests (default: one per core).
        request_time_limit: wall-clock limit of one synchronous computation [s].
        max_pending_requests: synchronous computations queued or running at once; more
            get 503 with ``Retry-After``.
        job_workers: jobs that run at the same time (one process each).
        max_active_jobs: jobs queued or running at once; more get 429.
        max_retained_jobs: finished jobs kept for ``GET /api/jobs/{id}``; oldest go first.
        job_time_limit: default and largest wall-clock limit of one job [s].
        plan_time_limit: largest ``time_limit`` of one POST /api/plan (and of each
            replanning in an execution) [s].
        result_cache_bytes: total size of the stored results (JSON + table); least
            recently used go first.
        viz_enabled: run the live 3D view (viser, its own port); exports work either way.
        viz_host, viz_port: where the 3D view listens (port 0: any free port; a taken port
            moves to the next free one).
        static_dir: directory of the browser UI served at ``/`` (default: the ``static/``
            shipped with the package, or the source checkout's).
        data_dir: where everything is kept between starts (default:
            :func:`default_data_dir`): the SQLite database, stored results, built
            libraries, job arguments, and the default primitive library (built once, read
            again while its walker and spec match).
        database_url: a SQLAlchemy URL of the database (e.g.
            ``postgresql+psycopg://user:pass@host/db`` for several server processes);
            default: SQLite in ``data_dir``.
        allowed_hosts: host names the server answers (the ``Host`` header; ``*`` allows
            any); others get 400. Default: the local names.
        auth_token: when set, every API request must carry it
            (``Authorization: Bearer <token>``, or the cookie a browser gets from
            ``/?token=<token>``); the health check is exempt.
        max_jobs_per_owner: jobs one client may have queued or running at once.
        body_timeout: longest time to receive a request body [s]; slower ones get 408.
        default_library: the spec of the default library (heavy_hip walker); default
            :class:`gaitcore.LibrarySpec` (3600 primitives). From the environment: a JSON
            object of LibrarySpec fields (``GAIT_EXPLORER_DEFAULT_LIBRARY``).
        max_libraries: libraries built by POST /api/libraries kept at once; the oldest
            goes first (the default library never).
    """

    cors_origins: tuple[str, ...] = ()
    max_body_bytes: int = 1 << 20
    compute_workers: int = field(default_factory=_cpu_count)
    request_time_limit: float = 30.0
    max_pending_requests: int = 64
    job_workers: int = 2
    max_active_jobs: int = 8
    max_retained_jobs: int = 64
    job_time_limit: float = 300.0
    plan_time_limit: float = 10.0
    result_cache_bytes: int = 256 << 20
    viz_enabled: bool = True
    viz_host: str = "127.0.0.1"
    viz_port: int = 8080
    static_dir: str | None = None
    data_dir: str | None = None
    default_library: LibrarySpec | None = None
    max_libraries: int = 8
    database_url: str | None = None
    allowed_hosts: tuple[str, ...] = LOCAL_HOSTS
    auth_token: str | None = None
    max_jobs_per_owner: int = 4
    body_timeout: float = 30.0

    def __post_init__(self) -> None:
        for name in ("max_body_bytes", "compute_workers", "max_pending_requests", "job_workers",
                     "max_active_jobs", "max_retained_jobs", "result_cache_bytes",
                     "max_libraries", "max_jobs_per_owner"):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, int) or value < 1:
                raise ValueError(f"{name} must be an integer ≥ 1, got {value!r}")
        for name in ("request_time_limit", "job_time_limit", "plan_time_limit",
                     "body_timeout"):
            value = getattr(self, name)
            if not isinstance(value, (int, float)) or not 0 < value <= 86_400:
                raise ValueError(f"{name} must be a number of seconds in (0, 86400], "
                                 f"got {value!r}")
        if (isinstance(self.viz_port, bool) or not isinstance(self.viz_port, int)
                or not 0 <= self.viz_port <= 65535):
            raise ValueError(f"viz_port must be an integer in [0, 65535], got {self.viz_port!r}")
        if not isinstance(self.viz_enabled, bool):
            raise ValueError(f"viz_enabled must be true or false, got {self.viz_enabled!r}")
        if not (self.default_library is None or isinstance(self.default_library, LibrarySpec)):
            raise ValueError(f"default_library must be a gaitcore.LibrarySpec or None, got "
                             f"{type(self.default_library).__name__}")
        if self.auth_token is not None and (not isinstance(self.auth_token, str)
                                            or len(self.auth_token) < 16):
            raise ValueError("auth_token must be a string of at least 16 characters")
        object.__setattr__(self, "cors_origins", tuple(self.cors_origins))
        object.__setattr__(self, "allowed_hosts", tuple(h.strip().lower()
                                                        for h in self.allowed_hosts))

    @property
    def library_spec(self) -> LibrarySpec:
        return LibrarySpec() if self.default_library is None else self.default_library

    @property
    def library_dir(self) -> Path:
        """The data directory (the default library is kept at its top)."""
        return default_data_dir() if self.data_dir is None else Path(self.data_dir)

    @property
    def db_url(self) -> str:
        if self.database_url:
            return self.database_url
        return f"sqlite:///{self.library_dir / 'gait-explorer.sqlite3'}"

    @classmethod
    def from_env(cls, environ: dict[str, str] | None = None, **overrides: Any) -> Settings:
        """Settings from ``GAIT_EXPLORER_<NAME>`` variables (``CORS_ORIGINS`` comma-separated,
        ``VIZ_ENABLED`` 1/0, true/false, yes/no), then ``overrides``."""
        env = os.environ if environ is None else environ
        values: dict[str, Any] = {}  # parsed per field; the dataclass checks each
        for f in fields(cls):
            raw = env.get(ENV_PREFIX + f.name.upper())
            if raw is None:
                continue
            if f.name == "default_library":
                values[f.name] = _library_spec(raw)
            elif f.name in ("cors_origins", "allowed_hosts"):
                values[f.name] = tuple(o.strip() for o in raw.split(",") if o.strip())
            elif f.name in ("viz_host", "static_dir", "data_dir", "database_url", "auth_token"):
                values[f.name] = raw
            elif f.name == "viz_enabled":
                values[f.name] = _flag(ENV_PREFIX + f.name.upper(), raw)
            else:
                kind = float if f.name.endswith(("time_limit", "timeout")) else int
                try:
                    values[f.name] = kind(raw)
                except ValueError as exc:
                    raise ValueError(f"{ENV_PREFIX}{f.name.upper()} must be a number, "
                                     f"got {raw!r}") from exc
        return replace(cls(**values), **overrides)


def _tuples(value: Any) -> Any:
    return tuple(_tuples(v) for v in value) if isinstance(value, list) else value


def _library_spec(raw: str) -> LibrarySpec:
    name = ENV_PREFIX + "DEFAULT_LIBRARY"
    try:
        fields_ = json.loads(raw)
        if not isinstance(fields_, dict):
            raise TypeError("not a JSON object")
        return LibrarySpec(**{k: _tuples(v) for k, v in fields_.items()})
    except (ValueError, TypeError) as exc:
        raise ValueError(f"{name} must be a JSON object of LibrarySpec fields: {exc}") from exc


def _flag(name: str, raw: str) -> bool:
    value = raw.strip().lower()
    if value in ("1", "true", "yes", "on"):
        return True
    if value in ("0", "false", "no", "off"):
        return False
    raise ValueError(f"{name} must be 1/0, true/false, yes/no or on/off, got {raw!r}")
