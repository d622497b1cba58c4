"""The 3D view in the app (/api/viz…) and the browser UI served at /."""

import numpy as np
import pytest

pytest.importorskip("viser")

from gaitcore import CompassGait, Slope, from_drake, simulate
from server.viz.viewer import stored_walk
from tests.server.conftest import app_settings, make_client
from tests.viz_helpers import WsClient, decode_recording, free_port, wait_for

START = {"convention": "drake", "x": [0.0, 0.0, 0.4, -2.0]}
WALK = {"state": START, "steps": 3, "terrain": {"kind": "slope", "angle": 0.0525}}
WALKER = ("/world/walker/stance_leg", "/world/walker/swing_leg", "/world/walker/hip")


@pytest.fixture(scope="module")
def client():
    settings = app_settings(viz_enabled=True, viz_port=free_port(), compute_workers=1,
                            job_workers=1)
    with make_client(settings) as c:
        yield c


@pytest.fixture(scope="module")
def walk_id(client):
    r = client.post("/api/simulate", json=WALK)
    assert r.status_code == 200, r.text
    return r.json()["result_id"]


def test_the_view_runs_where_it_says(client):
    info = client.get("/api/viz").json()
    assert info["running"] and info["url"] == f"http://127.0.0.1:{info['port']}"
    assert info["clients"] == []


def test_a_stored_walk_is_the_simulation(client, walk_id):
    # The view replays the stored table: the same samples the simulator produced.
    sim = simulate(CompassGait.goswami(), *from_drake(START["x"]), terrain=Slope(0.0525),
                   steps=3)
    walk = stored_walk(client.app.state.services.store.get(walk_id))
    for name in ("t", "q", "dq", "energy", "stance_foot", "step"):
        assert np.array_equal(getattr(walk.simulation, name), getattr(sim, name)), name
    assert walk.terrain == Slope(0.0525) and walk.model == CompassGait.goswami()
    assert walk.simulation.status == "steps_done"


def test_the_store_reads_a_walk_as_its_arrays(client, walk_id):
    # ResultStore.walk reads the walk's arrays by name, the same as the in-memory result's.
    store = client.app.state.services.store
    read, fresh = store.walk(walk_id), stored_walk(store.get(walk_id))
    for name in ("t", "q", "dq", "energy", "stance_foot", "step"):
        assert np.array_equal(getattr(read.simulation, name), getattr(fresh.simulation, name))
    assert read.terrain == fresh.terrain and read.model == fresh.model
    assert store.walk("0" * 32) is None


def test_a_simulation_names_the_session_that_shows_it(client):
    port = client.get("/api/viz").json()["port"]
    ws = WsClient(port, "/session/page0123456789")
    try:
        wait_for(lambda: client.get("/api/viz").json()["clients"], what="a client")
        r = client.post("/api/simulate?show=page0123456789", json=WALK)
        assert r.status_code == 200, r.text
        # One request: the response is the walk, and the session's viewer is sent it.
        wait_for(lambda: set(WALKER) <= {m.get("name") for m in ws.snapshot()},
                 what="the walker's scene nodes")
        assert "show" not in r.json()["request"]  # the stored request reproduces the walk
        r = client.post("/api/simulate?show=no", json=WALK)
        assert r.status_code == 422 and "show" in r.text
    finally:
        ws.close()


def test_show_sends_the_walk_to_a_connected_viewer(client, walk_id):
    port = client.get("/api/viz").json()["port"]
    ws = WsClient(port)
    try:
        cid = wait_for(lambda: client.get("/api/viz").json()["clients"], what="a client")[0]
        r = client.post("/api/viz/show", json={"result_id": walk_id})
        assert r.status_code == 200 and r.json() == {"result_id": walk_id, "clients": [cid]}
        wait_for(lambda: set(WALKER) <= {m.get("name") for m in ws.snapshot()},
                 what="the walker's scene nodes")
        impacts = {m["name"] for m in ws.snapshot()
                   if str(m.get("name", "")).startswith("/world/impacts/")}
        assert len(impacts) == 3  # one marker per foot strike of the 3-step walk
        r = client.post("/api/viz/show", json={"result_id": walk_id, "client_id": cid + 999})
        assert r.status_code == 404 and "client_id" in r.json()["message"]
    finally:
        ws.close()


def test_exports_of_a_simulation(client, walk_id):
    r = client.get(f"/api/viz/export/{walk_id}.viser")
    assert r.status_code == 200
    rec = decode_recording(r.content)
    t = client.get(f"/api/results/{walk_id}.json").json()["trajectory"]["t"]
    assert rec["durationSeconds"] == pytest.approx(t[-1] - t[0])
    assert set(WALKER) <= {m.get("name") for _, m in rec["messages"]}
    r = client.get(f"/api/viz/export/{walk_id}.html")
    assert r.status_code == 200 and r.headers["content-type"].startswith("text/html")
    assert b"window.__VISER_EMBED_DATA__=" in r.content


def test_a_limit_cycle_is_shown_as_periods_from_its_fixed_point(client):
    body = {"model": "goswami", "terrain": {"kind": "slope", "angle": 0.0525},
            "guess": {"convention": "drake", "x": [-0.2, 0.3, 1.0, 0.4]}}
    cycle = client.post("/api/limit-cycle", json=body).json()
    assert cycle["converged"]
    out = client.app.state.services.store.get(cycle["result_id"])
    walk = stored_walk(out)
    # The shown walk starts at the fixed point and repeats it: every impact, one period.
    np.testing.assert_allclose(walk.simulation.q[0], cycle["q"], atol=1e-12)
    impacts = np.flatnonzero(np.diff(walk.simulation.step) > 0)
    assert impacts.size == 4
    np.testing.assert_allclose(np.diff(walk.simulation.t[impacts]), cycle["period"], atol=1e-6)
    r = client.post("/api/viz/show", json={"result_id": cycle["result_id"]})
    assert r.status_code == 200, r.text
    r = client.get(f"/api/viz/export/{cycle['result_id']}.html")
    assert r.status_code == 200 and b"window.__VISER_EMBED_DATA__=" in r.content
    # Its CSV is still the eigenvalue table.
    assert client.get(f"/api/results/{cycle['result_id']}.csv").text.startswith("index,re,")


def test_unknown_and_non_walk_results(client):
    for method, path in (("POST", "/api/viz/show"), ("GET", "/api/viz/export/abc.viser"),
                         ("GET", "/api/viz/export/abc.html")):
        r = client.request(method, path, json={"result_id": "abc"})
        assert r.status_code == 404 and "no stored result" in r.json()["message"]
    terrain = client.post("/api/terrain/generate", json={"terrain": {"generator": "flat"}})
    rid = terrain.json()["result_id"]
    r = client.post("/api/viz/show", json={"result_id": rid})
    assert r.status_code == 422 and "is a terrain, not a walk" in r.json()["message"]


def test_with_the_view_disabled_show_is_409_and_exports_still_work(tmp_path):
    with make_client(app_settings(viz_enabled=False, compute_workers=1,
                                        job_workers=1)) as c:
        assert c.get("/api/viz").json() == {"url": None, "port": None, "running": False,
                                            "clients": [], "session_url": None}
        rid = c.post("/api/simulate", json=WALK).json()["result_id"]
        r = c.post("/api/viz/show", json={"result_id": rid})
        assert r.status_code == 409 and "disabled" in r.json()["message"]
        assert "--no-viz" in r.json()["message"]
        assert c.get(f"/api/viz/export/{rid}.html").status_code == 200


# -- the browser UI --------------------------------------------------------------------------
@pytest.fixture(scope="module")
def ui(tmp_path_factory):
    root = tmp_path_factory.mktemp("ui")
    (root / "index.html").write_text("<!doctype html><title>gait explorer</title>")
    (root / "js").mkdir()
    (root / "js" / "app.js").write_text("export const ok = true;\n")
    (root / "404.html").write_text("<p>not here</p>")  # must not answer for /api paths
    (root / "api").mkdir()
    (root / "api" / "health").write_text("a file that the API route shadows")
    (root / "api" / "shadow.txt").write_text("never served")
    settings = app_settings(viz_enabled=False, static_dir=str(root), compute_workers=1,
                        job_workers=1)
    with make_client(settings) as c:
        yield c


def test_the_ui_is_served_at_the_root(ui):
    r = ui.get("/")
    assert r.status_code == 200 and "<title>gait explorer</title>" in r.text
    r = ui.get("/js/app.js")
    assert r.status_code == 200 and "javascript" in r.headers["content-type"]
    assert ui.get("/index.html").status_code == 200


def test_api_routes_keep_precedence_over_the_ui(ui):
    assert ui.get("/api/health").json() == {"status": "ok"}
    for path in ("/api/nothing-here", "/api/shadow.txt", "/api"):
        r = ui.get(path)
        assert r.status_code == 404 and r.json()["message"] == "Not Found", path
    r = ui.put("/api/health")
    assert r.status_code == 405 and r.headers["allow"] == "GET"
    r = ui.post("/index.html")
    assert r.status_code == 405 and r.headers["allow"] == "GET, HEAD"
    assert ui.get("/docs").status_code == 200 and "swagger" in ui.get("/docs").text.lower()
    assert ui.get("/openapi.json").json()["info"]["title"] == "Gait explorer"


def test_without_a_ui_the_root_says_so(tmp_path):
    settings = app_settings(viz_enabled=False, static_dir=str(tmp_path), compute_workers=1,
                        job_workers=1)
    with make_client(settings) as c:
        r = c.get("/")
        assert r.status_code == 404 and "browser UI is not installed" in r.json()["message"]
