"""A URDF walker in a job request is parsed in a worker, never in the event loop.

The server process's URDF loader is replaced by one that records that it ran; the worker
processes were started from the forkserver before the replacement, so they keep the real
one. A request whose walker is a URDF must get gaitcore's answer (a 422 naming the
element, or the job) without the server process ever parsing the document.
"""

from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("fastapi")

from gaitcore.model.presets import rabbit_urdf_path
from server.api.schemas import walker as walker_schema

RABBIT_URDF = Path(rabbit_urdf_path()).read_text(encoding="utf-8")
#: gaitcore's sentence for this document names the link and the element.
BAD_MASS = RABBIT_URDF.replace('<mass value="12"/>', '<mass value="nan"/>')


@pytest.fixture
def loop_parses(monkeypatch):
    """The calls of the URDF loader in this (the server's) process."""
    calls: list[int] = []
    real = walker_schema.load_urdf

    def recording(*args, **kwargs):
        calls.append(1)
        return real(*args, **kwargs)

    monkeypatch.setattr(walker_schema, "load_urdf", recording)
    return calls


def test_a_bad_urdf_library_request_is_422_naming_the_element_parsed_in_a_worker(
        client, loop_parses):
    r = client.post("/api/libraries", json={"model": {"kind": "urdf", "urdf": BAD_MASS}})
    assert r.status_code == 422, r.text
    assert "link 'torso': <inertial> needs a finite mass" in r.json()["message"]
    assert r.json()["detail"][0]["loc"] == ["body", "model"]
    assert loop_parses == [], "the event loop parsed the URDF document"


def test_the_size_check_stays_up_front(client, loop_parses):
    wide = "é" * (walker_schema.MAX_URDF_BYTES // 2 + 1)
    r = client.post("/api/libraries", json={"model": {"kind": "urdf", "urdf": wide}})
    assert r.status_code == 422 and "bytes" in r.json()["message"]
    assert loop_parses == []


def test_a_urdf_gait_job_is_built_in_a_worker(client, loop_parses):
    r = client.post("/api/gaits/optimize", json={"model": {"kind": "urdf", "urdf": BAD_MASS}})
    assert r.status_code == 422, r.text
    assert "finite mass" in r.json()["message"]
    assert r.json()["detail"][0]["loc"] == ["body", "model"]
    assert loop_parses == []


def test_a_urdf_walker_library_beyond_its_limit_is_refused_after_a_worker_built_it(
        client, loop_parses):
    r = client.post("/api/libraries", json={"model": {"kind": "urdf", "urdf": RABBIT_URDF},
                                            "time_limit": 20.0})
    assert r.status_code == 422, r.text
    assert "would take about" in r.json()["message"]
    assert r.json()["detail"][0]["loc"] == ["body", "walker_spec"]
    assert loop_parses == []


def test_a_bad_urdf_dynamics_request_is_422_naming_the_element_parsed_in_a_worker(
        client, loop_parses):
    r = client.post("/api/dynamics", json={
        "model": {"kind": "urdf", "urdf": BAD_MASS},
        "state": {"convention": "seed", "q": [1.5708, 0.0, -3.1416, 3.1416, 0.0],
                  "dq": [0.0] * 5}})
    assert r.status_code == 422, r.text
    assert "link 'torso': <inertial> needs a finite mass" in r.json()["message"]
    assert r.json()["detail"][0]["loc"] == ["body", "model"]
    assert loop_parses == [], "the event loop parsed the URDF document"


def test_a_urdf_walkers_dynamics_come_from_a_walker_built_in_a_worker(client, loop_parses):
    """The answer is the URDF walker's (its 5 coordinates, RABBIT's mass matrix: the
    same document as the preset), and the server process never parsed it."""
    state = {"convention": "seed", "q": [1.5708, 0.0, -3.1416, 3.1416, 0.0],
             "dq": [0.5, 0.0, 0.0, 0.0, 0.0]}
    r = client.post("/api/dynamics", json={"model": {"kind": "urdf", "urdf": RABBIT_URDF},
                                           "state": state, "u": 0.0})
    assert r.status_code == 200, r.text
    assert loop_parses == [], "the event loop parsed the URDF document"
    preset = client.post("/api/dynamics", json={"model": "rabbit", "state": state, "u": 0.0})
    assert preset.status_code == 200, preset.text
    # The same document as the preset's: the same matrix to rounding (1e-9 relative).
    m, m_preset = np.array(r.json()["mass_matrix"]), np.array(preset.json()["mass_matrix"])
    assert m.shape == (5, 5)
    np.testing.assert_allclose(m, m_preset, rtol=1e-9, atol=1e-12)
