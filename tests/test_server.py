"""The app itself: meta routes, offline docs, OpenAPI examples, CORS, HTTP errors."""

import re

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


def test_unknown_route_is_404_and_wrong_method_405_with_allow(client):
    r = client.get("/api/nothing-here")
    assert r.status_code == 404 and r.json()["message"] == "Not Found"
    r = client.put("/api/jobs/abc")
    assert r.status_code == 405 and r.headers["allow"] == "DELETE, GET"


def test_docs_load_with_no_external_request(client):
    for page in ("/docs", "/redoc"):
        html = client.get(page).text
        urls = re.findall(r"""(?:src|href)=["']([^"']+)["']|url: ?["']([^"']+)["']""", html)
        urls = [u for pair in urls for u in pair if u]
        assert urls, page
        for url in urls:
            assert not re.match(r"(https?:)?//", url), (page, url)  # same origin only
            if url != "/openapi.json":
                assert client.get(url).status_code == 200, url
        assert "validatorUrl" not in html or '"validatorUrl": null' in html


def test_every_operation_has_an_example(client):
    schema = client.get("/openapi.json").json()
    for path, item in schema["paths"].items():
        for method, op in item.items():
            body = op.get("requestBody")
            if body is None:
                continue
            content = body["content"]["application/json"]
            assert content.get("examples"), f"{method.upper()} {path} has no example"


def test_examples_in_the_schema_succeed(client):
    schema = client.get("/openapi.json").json()
    for path, item in schema["paths"].items():
        for method, op in item.items():
            body = op.get("requestBody")
            if body is None:
                continue
            for name, example in body["content"]["application/json"]["examples"].items():
                r = client.request(method, path, json=example["value"])
                assert r.status_code in (200, 202), (path, name, r.text)


def test_cors_is_off_by_default_and_configurable():
    preflight = {"Origin": "http://example.test", "Access-Control-Request-Method": "POST"}
    with TestClient(create_app()) as c:
        r = c.options("/api/dynamics", headers=preflight)
        assert "access-control-allow-origin" not in r.headers
    with TestClient(create_app(cors_origins=["http://example.test"])) as c:
        r = c.options("/api/dynamics", headers=preflight)
        assert r.headers["access-control-allow-origin"] == "http://example.test"
