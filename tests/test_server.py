"""The HTTP layer's first routes, against direct gaitcore calls."""

import pytest

pytest.importorskip("fastapi")
from fastapi.testclient import TestClient

from gaitcore import CompassGait, __version__
from server import create_app


@pytest.fixture(scope="module")
def client():
    with TestClient(create_app()) as c:
        yield c


def test_health_and_version(client):
    assert client.get("/api/health").json() == {"status": "ok"}
    assert client.get("/api/version").json() == {"version": __version__}


def test_presets_are_the_core_presets(client):
    body = {p["name"]: p["parameters"] for p in client.get("/api/presets").json()}
    assert body["seed"] == CompassGait.seed().to_dict()
    assert body["goswami"] == CompassGait.goswami().to_dict()


def test_unknown_route_is_404(client):
    assert client.get("/api/nothing-here").status_code == 404
