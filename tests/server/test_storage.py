"""Nothing a user made is lost on restart: the real server process is stopped (SIGTERM,
as a service manager does, or SIGKILL, a crash) between writing and reading, over SQLite
in the data directory and over a PostgreSQL server the tests start."""

from __future__ import annotations

import json
import signal
import threading
import time
from pathlib import Path

import pytest
from alembic import command
from alembic.autogenerate import compare_metadata
from alembic.config import Config
from alembic.migration import MigrationContext
from sqlalchemy import create_engine

from server.state.db import metadata, migrate
from tests.server.processes import STOPPED, ServerProcess, running, signal_name

START = {"convention": "drake", "x": [0.0, 0.0, 0.4, -2.0]}
SLOPE = {"kind": "slope", "angle": 0.0525}
WALK = {"state": START, "terrain": SLOPE, "steps": 5}
#: A passive walk of many seconds (the gait is stable): still running when stopped.
LONG = {"state": START, "terrain": SLOPE, "steps": 10_000, "sample_dt": None}
SMALL_LIBRARY = {"step_lengths": [0.3, 0.35], "height_changes": [0.0],
                 "shapes": [[-0.6, -0.45]], "grid": 101}


@pytest.fixture(params=["sqlite", "postgresql"])
def database_url(request):
    """None (SQLite in the data directory) or a fresh PostgreSQL database."""
    if request.param == "sqlite":
        return None
    url = request.getfixturevalue("postgres_url")
    engine = create_engine(url, isolation_level="AUTOCOMMIT")
    name = f"test_{time.monotonic_ns()}"
    with engine.connect() as conn:
        conn.exec_driver_sql(f"CREATE DATABASE {name}")
    engine.dispose()
    return url.rsplit("/", 1)[0] + "/" + name


def wait_status(server: ServerProcess, job_id: str, statuses: tuple[str, ...],
                tries: int = 1200) -> dict:
    for _ in range(tries):  # ≤ 120 s
        status, job = server.json("GET", f"/api/jobs/{job_id}")
        assert status == 200, job
        if job["status"] in statuses:
            return job
        time.sleep(0.1)
    raise AssertionError(f"job {job_id} stayed {job['status']}")


def test_results_libraries_and_finished_jobs_survive_a_restart(tmp_path, database_url):
    server = ServerProcess(tmp_path, database_url).start()
    status, walk = server.json("POST", "/api/simulate", WALK)
    assert status == 200, walk
    body = server.request("GET", f"/api/results/{walk['result_id']}.json")[1]
    csv = server.request("GET", f"/api/results/{walk['result_id']}.csv")[1]
    status, lib_job = server.json("POST", "/api/libraries", {"spec": SMALL_LIBRARY,
                                                              "name": "kept"})
    assert status == 202, lib_job
    status, job = server.json("POST", "/api/jobs/simulate", {**WALK, "steps": 20})
    assert status == 202, job
    lib_job = wait_status(server, lib_job["id"], ("succeeded", "failed"))
    job = wait_status(server, job["id"], ("succeeded", "failed"))
    assert (lib_job["status"], job["status"]) == ("succeeded", "succeeded")
    assert server.stop() in STOPPED, server.log

    server.start()
    try:
        assert server.request("GET", f"/api/results/{walk['result_id']}.json") == (200, body)
        assert server.request("GET", f"/api/results/{walk['result_id']}.csv") == (200, csv)
        assert server.json("GET", f"/api/jobs/{job['id']}") == (200, job)
        listed = server.json("GET", "/api/jobs")[1]
        assert [j["id"] for j in listed] == [lib_job["id"], job["id"]]
        libraries = server.json("GET", "/api/libraries")[1]
        assert [lib["name"] for lib in libraries][1:] == ["kept"]
        built = libraries[1]["id"]
        status, detail = server.json("GET", f"/api/libraries/{built}?limit=2")
        assert status == 200 and detail["size"] == 4, detail
        status, result = server.json("GET", f"/api/results/{job['result_id']}.json")
        assert status == 200 and len(result["steps"]) == 20
    finally:
        server.stop()


def test_every_answered_walk_survives_a_stop_right_after_it(tmp_path, database_url):
    # The store writes a synchronous result behind its response; a clean stop writes what
    # is still queued, so no id answered 200 is unknown after the restart.
    server = ServerProcess(tmp_path, database_url).start()
    bodies = {}
    for i in range(12):
        walk = {**WALK, "state": {**START, "x": [0.0, 0.0, 0.4 + 1e-3 * i, -2.0]}}
        status, raw = server.request("POST", "/api/simulate", walk)
        assert status == 200, raw
        bodies[json.loads(raw)["result_id"]] = raw
    assert server.stop() in STOPPED, server.log

    server.start()
    try:
        for result_id, raw in bodies.items():
            assert server.request("GET", f"/api/results/{result_id}.json") == (200, raw)
    finally:
        server.stop()


@pytest.mark.parametrize("sig", [signal.SIGTERM, signal.SIGKILL])
def test_a_running_job_cut_by_a_restart_is_interrupted_and_can_run_again(tmp_path,
                                                                        database_url, sig):
    server = ServerProcess(tmp_path, database_url).start()
    job = server.json("POST", "/api/jobs/simulate", LONG)[1]
    wait_status(server, job["id"], ("running",))
    code = server.stop(sig)
    assert code in (STOPPED if sig == signal.SIGTERM else (-signal.SIGKILL,)), signal_name(code)

    server.start()
    try:
        status, cut = server.json("GET", f"/api/jobs/{job['id']}")
        assert status == 200 and cut["status"] == "interrupted", cut
        assert "requeue" in cut["message"] and cut["finished_at"] is not None
        other = server.json("POST", f"/api/jobs/{job['id']}/requeue", client="someone-else")
        assert other[0] == 404
        status, again = server.json("POST", f"/api/jobs/{job['id']}/requeue")
        assert status == 202 and again["status"] == "queued", again
        assert again["id"] == job["id"] and again["time_limit"] == job["time_limit"]
        wait_status(server, job["id"], ("running",))
        assert server.json("POST", f"/api/jobs/{job['id']}/requeue")[0] == 409
        assert server.json("DELETE", f"/api/jobs/{job['id']}")[1]["status"] == "cancelled"
    finally:
        server.stop()


def private_tmp(tmp_path: Path) -> dict[str, str]:
    """A temporary directory of the server's own (TMPDIR), to see what it leaves there."""
    (tmp_path / "tmp").mkdir()
    return {"TMPDIR": str(tmp_path / "tmp")}


def test_sigterm_during_load_shuts_down_cleanly(tmp_path, database_url):
    env = private_tmp(tmp_path)
    server = ServerProcess(tmp_path / "data", database_url, env=env).start()
    answers: list[int] = []

    def load(i: int) -> None:
        try:
            path, body = (("/api/jobs/simulate", LONG) if i % 5 == 0
                          else ("/api/simulate", {**WALK, "steps": 30}))
            answers.append(server.request("POST", path, body, client=f"load-client-{i:03d}",
                                          timeout=30)[0])
        except OSError:
            answers.append(-1)  # the connection closed by the shutdown

    threads = [threading.Thread(target=load, args=(i,)) for i in range(25)]
    for t in threads:
        t.start()
    time.sleep(0.5)  # requests in flight, jobs queued and running
    assert server.stop(signal.SIGTERM) in STOPPED, server.log
    for t in threads:
        t.join(60)
    assert "Application shutdown complete" in server.log, server.log
    assert "Traceback" not in server.log and "shutdown failed" not in server.log, server.log
    assert not list((tmp_path / "tmp").glob("gait-explorer-*"))


def test_a_crash_leaves_no_temporary_folder_behind(tmp_path):
    # Before: kill -9 left a gait-explorer-libraries-* folder in the temporary directory.
    env = private_tmp(tmp_path)
    server = ServerProcess(tmp_path / "data", env=env).start()
    server.json("POST", "/api/simulate", WALK)
    server.stop(signal.SIGKILL)
    assert not list((tmp_path / "tmp").glob("gait-explorer-*"))
    # A result being written behind its response when the server died may leave its
    # temporary file; the next start sweeps it.
    ServerProcess(tmp_path / "data", env=env).start().stop()
    assert not list((tmp_path / "data").rglob(".tmp-*"))


def test_the_migrations_build_the_schema_the_code_uses(tmp_path, database_url):
    url = database_url or f"sqlite:///{tmp_path / 'db.sqlite3'}"
    engine = create_engine(url)
    migrate(engine)
    migrate(engine)  # idempotent: an upgraded server starts on the same database
    with engine.connect() as conn:
        diff = compare_metadata(MigrationContext.configure(conn), metadata)
        version = conn.exec_driver_sql("SELECT version_num FROM alembic_version").scalar()
    engine.dispose()
    assert diff == [] and version == "0002"


def test_an_upgrade_keeps_the_data_of_an_older_schema(tmp_path):
    # A database made by the first release (revision 0001), with a finished job in it.
    engine = create_engine(f"sqlite:///{tmp_path / 'gait-explorer.sqlite3'}")
    config = Config()
    config.set_main_option("script_location", "server.state:migrations")
    with engine.begin() as conn:
        config.attributes["connection"] = conn
        command.upgrade(config, "0001")
        conn.exec_driver_sql(
            "INSERT INTO jobs (id, kind, owner, instance, task, status, message, created_at, "
            "time_limit, result_id, stored, requeueable) VALUES ('j1', 'simulate', NULL, "
            "NULL, 'simulate', 'succeeded', 'completed 5 steps', 1.0, 60.0, 'r1', 0, 0)")
    engine.dispose()
    with running(tmp_path) as server:  # starts on it: upgrades to the newest revision
        status, job = server.json("GET", "/api/jobs/j1")
        assert status == 200 and job["status"] == "succeeded", job
        assert job["message"] == "completed 5 steps"


def test_results_are_written_atomically_and_named_by_the_database(tmp_path):
    server = ServerProcess(tmp_path).start()
    try:
        walk = server.json("POST", "/api/simulate", WALK)[1]
    finally:
        server.stop()
    names = sorted(p.name for p in (tmp_path / "results").iterdir())
    assert names == [f"{walk['result_id']}.json", f"{walk['result_id']}.npz"]
    assert json.loads((tmp_path / "results" / names[0]).read_text()) == walk
