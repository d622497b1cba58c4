"""A stored walk of any walker plays in the 3D view: RABBIT on its optimal gait, shown by
``POST /api/simulate?show=<session>``, read back from the store and exported."""

import numpy as np
import pytest

pytest.importorskip("viser")

from gaitcore import HZDController, on_constraint_state, simulate, walker_preset
from server.viz.geometry import segment_name
from server.viz.viewer import stored_walk
from tests.server.conftest import app_settings, make_client
from tests.server.rabbit_gait import rabbit_gait
from tests.viz_helpers import WsClient, decode_recording, free_port, wait_for

GAINS = {"kp": 2500.0, "kd": 100.0}


@pytest.fixture(scope="module")
def client():
    settings = app_settings(viz_enabled=True, viz_port=free_port(), compute_workers=1,
                            job_workers=1)
    with make_client(settings) as c:
        yield c


@pytest.fixture(scope="module")
def body():
    _, constraint = rabbit_gait()
    return {"model": "rabbit", "steps": 3, "start": {"on_constraint": True},
            "controller": {"kind": "hzd", "constraint": constraint, **GAINS}}


@pytest.fixture(scope="module")
def walk_id(client, body):
    r = client.post("/api/simulate", json=body)
    assert r.status_code == 200, r.text
    return r.json()["result_id"]


def _segments(walker):
    from gaitcore.model.drawing import drawing_layout

    n = len(drawing_layout(walker).segment_side)
    return {f"/world/walker/{segment_name(j)}" for j in range(n)}


def test_the_stored_rabbit_walk_is_the_simulation(client, walk_id):
    """The store keeps the walk's arrays and the walker itself (rebuilt from its record:
    the same link tree, to the bit), whether read by name or from the result."""
    gait, _ = rabbit_gait()
    rabbit, vc = walker_preset("rabbit"), gait.constraint
    q0, dq0 = on_constraint_state(rabbit, vc, vc)
    sim = simulate(rabbit, q0, dq0, steps=3, controller=HZDController(rabbit, vc, **GAINS))
    store = client.app.state.services.store
    for walk in (store.walk(walk_id), stored_walk(store.get(walk_id))):
        for name in ("t", "q", "dq", "energy", "stance_foot", "step"):
            assert np.array_equal(getattr(walk.simulation, name), getattr(sim, name)), name
        assert walk.model.name == "rabbit" and walk.model.links == rabbit.links
        assert np.array_equal(walk.model.geom, rabbit.geom)
        assert walk.model.mirror == rabbit.mirror
        assert walk.model.mirror_offset == rabbit.mirror_offset


def test_simulate_with_show_plays_rabbit_in_the_pages_view(client, body):
    port = client.get("/api/viz").json()["port"]
    ws = WsClient(port, "/session/rabbit0123456789")
    try:
        wait_for(lambda: client.get("/api/viz").json()["clients"], what="a client")
        r = client.post("/api/simulate?show=rabbit0123456789", json=body)
        assert r.status_code == 200, r.text
        # The walker is drawn link by link: a capsule per segment of its drawing.
        wanted = _segments(walker_preset("rabbit"))
        wait_for(lambda: wanted <= {m.get("name") for m in ws.snapshot()},
                 what="RABBIT's segment nodes")
        impacts = {m["name"] for m in ws.snapshot()
                   if str(m.get("name", "")).startswith("/world/impacts/")}
        assert len(impacts) == len(r.json()["steps"]) == 3
    finally:
        ws.close()


def test_a_stored_rabbit_walk_is_shown_and_exported(client, walk_id):
    port = client.get("/api/viz").json()["port"]
    ws = WsClient(port)
    try:
        cid = wait_for(lambda: client.get("/api/viz").json()["clients"], what="a client")[0]
        r = client.post("/api/viz/show", json={"result_id": walk_id})
        assert r.status_code == 200 and r.json() == {"result_id": walk_id, "clients": [cid]}
        wait_for(lambda: _segments(walker_preset("rabbit")) <= {
            m.get("name") for m in ws.snapshot()}, what="RABBIT's segment nodes")
    finally:
        ws.close()
    r = client.get(f"/api/viz/export/{walk_id}.viser")
    assert r.status_code == 200
    rec = decode_recording(r.content)
    t = client.get(f"/api/results/{walk_id}.json").json()["trajectory"]["t"]
    assert rec["durationSeconds"] == pytest.approx(t[-1] - t[0])
    assert _segments(walker_preset("rabbit")) <= {m.get("name") for _, m in rec["messages"]}
