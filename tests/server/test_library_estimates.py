"""A library build that cannot finish in its time limit is refused before it starts, with
the estimate and what to shrink; one that fits is queued. For a general walker the
estimate counts its optimal gaits (one per step length) as well as its primitives."""

import pytest

pytest.importorskip("fastapi")

from gaitcore import GaitLibrarySpec, LibrarySpec
from server.compute import estimates
from server.compute.estimates import RATES, library_job

#: 64 configurations × 8 shapes and 8 optimal gaits: far beyond any job limit's 300 s.
HUGE = {"step_lengths": [0.2, 0.25, 0.3, 0.35, 0.4, 0.45, 0.5, 0.55],
        "height_changes": [-0.05, -0.035, -0.02, -0.005, 0.005, 0.02, 0.035, 0.05],
        "shapes": [0.5, 0.75, 1.0, 1.25, 1.5, 1.75, 2.0, 2.25]}


def test_the_walker_estimate_counts_gaits_and_primitives():
    spec = GaitLibrarySpec()
    kind, units, what = library_job(spec)
    n = len(spec.configurations) ** 2 * len(spec.shapes)
    assert kind == "walker_library" and n == 675
    assert units == (len(spec.step_lengths) * estimates.GAIT_UNITS
                     + n * (spec.grid + estimates.PRIMITIVE_OVERHEAD))
    assert "3 optimal gaits" in what and "675 primitives" in what
    # A compass spec is counted as before: its primitives alone.
    compass = LibrarySpec()
    assert library_job(compass)[:2] == ("library", estimates.library_units(3600, compass.grid))


def test_the_default_rabbit_library_fits_the_default_job_limit_by_its_estimate():
    """The library a user gets from "build default library" (no walker_spec) is one the
    server accepts under its default 300 s limit, at the starting (conservative) rate."""
    seconds = RATES["walker_library"].estimate(library_job(GaitLibrarySpec())[1])
    assert 30.0 < seconds < 300.0


@pytest.mark.parametrize("body, words", [
    ({"model": "rabbit", "walker_spec": HUGE}, "8 optimal gaits, then 32768 primitives"),
    ({"model": "rabbit", "time_limit": 20.0}, "3 optimal gaits, then 675 primitives"),
])
def test_a_walker_library_beyond_its_time_limit_is_refused_with_the_estimate(client, body,
                                                                             words):
    before = client.get("/api/jobs").json()
    r = client.post("/api/libraries", json=body)
    assert r.status_code == 422, r.text
    message = r.json()["message"]
    assert "would take about" in message and words in message, message
    assert "fewer step lengths" in message and "time_limit" in message
    assert r.json()["detail"][0]["loc"] == ["body", "walker_spec"]
    assert client.get("/api/jobs").json() == before, "a refused build queues no job"


def test_a_compass_library_beyond_its_time_limit_is_still_refused_at_spec(client):
    r = client.post("/api/libraries", json={"model": "heavy_hip", "time_limit": 1.0,
                                            "spec": {"grid": 2001}})
    assert r.status_code == 422, r.text
    assert "3600 primitives on a grid of 2001" in r.json()["message"]
    assert r.json()["detail"][0]["loc"] == ["body", "spec"]


def test_the_default_rabbit_library_is_queued_under_the_default_limit(client):
    r = client.post("/api/libraries", json={"model": "rabbit"})
    assert r.status_code == 202, r.text
    job = r.json()
    assert job["kind"] == "library" and job["time_limit"] == 300.0
    cancelled = client.delete(f"/api/jobs/{job['id']}")
    assert cancelled.status_code == 200, cancelled.text
    assert cancelled.json()["status"] == "cancelled"
