"""The API under test: one shared app for the modules that need no settings of their own,
and :func:`make_client` for those that do.

Every app keeps its data (database, results, libraries) in a temporary directory, never
in the user's, and is addressed as ``http://localhost`` (the host allow-list accepts the
local names only). ``TINY_LIBRARY`` stands in for the default primitive library where a
module does not plan (one primitive: it builds in well under a second).
"""

from __future__ import annotations

import tempfile
from dataclasses import replace

import pytest
from fastapi.testclient import TestClient

from gaitcore import LibrarySpec
from server import create_app
from server.settings import Settings

BASE_URL = "http://localhost"
TINY_LIBRARY = LibrarySpec(step_lengths=(0.3,), height_changes=(0.0,), shapes=((0.0, 0.0),),
                           grid=101)



#: A simulation job that outlasts any test by far: the stiff VHC gait (tiny integration
#: steps, about 5 ms a walking step compiled), 10 000 steps, about a minute. A passive
#: 10 000-step walk takes about half a second compiled: a test that cancels, lists or
#: times out a running job could see it finish first.
LONG_JOB = {"model": "goswami", "steps": 10_000, "start": {"on_constraint": True},
            "sample_dt": None,
            "controller": {"kind": "vhc", "constraint": {"kind": "gait", "name": "flat"},
                           "kp": 1e5, "kd": 1e3, "u_max": 1e5}}

def app_settings(**overrides: object) -> Settings:
    """Settings for a test app: no 3D view, a fresh data directory, the tiny library."""
    values: dict[str, object] = {"viz_enabled": False, "default_library": TINY_LIBRARY}
    values.update(overrides)
    if values.get("data_dir") is None:
        values["data_dir"] = tempfile.mkdtemp(prefix="gait-explorer-test-")
    return replace(Settings(), **values)  # type: ignore[arg-type]


def make_client(settings: Settings | None = None, **kwargs: object) -> TestClient:
    """A TestClient (use it in ``with``) of ``create_app(settings)`` at ``BASE_URL``."""
    return TestClient(create_app(app_settings() if settings is None else settings,
                                 **kwargs), base_url=BASE_URL)  # type: ignore[arg-type]


@pytest.fixture(scope="session")
def client():
    """One app for the session's stateless modules (dynamics, constraints, simulate, …)."""
    with make_client(app_settings(compute_workers=2, job_workers=1)) as c:
        yield c


@pytest.fixture(scope="session")
def postgres_url():
    """A throwaway PostgreSQL server's URL (skipped, saying why, where none can run)."""
    from tests.server.processes import postgres_cluster

    try:
        import psycopg  # noqa: F401
    except ImportError:
        pytest.skip("psycopg is not installed (pip install 'gait-explorer[postgres]')")
    try:
        with postgres_cluster() as url:
            yield url
    except LookupError as exc:
        pytest.skip(str(exc))
