"""Fixtures of the console API tests: one app (a real one-process worker pool, heuristic
stages so that no model is loaded) served through Starlette's in-process test client,
which names the app's bound address in its Host header as a browser does."""

from __future__ import annotations

from typing import Any

import pytest

from intentguide.schemas import default_scenario, dump

pytest.importorskip("starlette")
pytest.importorskip("httpx")

FAST = {"reasoning": "heuristic", "waypointer": "heuristic", "seed": 0}
JSON = {"Content-Type": "application/json"}


def _base_url() -> str:
    from intentguide.serve import ServeSettings

    s = ServeSettings()
    return f"http://{s.host}:{s.port}"


@pytest.fixture(scope="session")
def base_url() -> str:
    """The URL of a server with the default settings (the Host it answers to)."""
    return _base_url()


@pytest.fixture(scope="session")
def fast() -> dict[str, Any]:
    """Plan-request options of the tests: the heuristic stages (no model loading)."""
    return dict(FAST)


@pytest.fixture(scope="session")
def app():
    from intentguide.serve import ServeSettings, create_app

    return create_app(ServeSettings(workers=1, preload=False))


@pytest.fixture(scope="session")
def client(app):
    from starlette.testclient import TestClient

    with TestClient(app, base_url=_base_url(), raise_server_exceptions=False) as c:
        yield c


@pytest.fixture(scope="session")
def planned(client) -> dict[str, Any]:
    """One verified plan of the default scenario with the heuristic stages."""
    r = client.post("/api/plan", json={"scenario": "default", **FAST})
    assert r.status_code == 200, r.text
    return r.json()


@pytest.fixture
def scenario_dict() -> dict[str, Any]:
    return dump(default_scenario())


@pytest.fixture
def bad(client):
    """bad(path, body or raw bytes, field) -> the 422 message, after checking its shape."""

    def check(path: str, body: Any, field: str, status: int = 422) -> str:
        r = (client.post(path, content=body, headers=JSON) if isinstance(body, bytes)
             else client.post(path, json=body))
        assert r.status_code == status, (r.status_code, r.text)
        data = r.json()
        assert set(data) == {"field", "error"}, data
        assert data["field"] == field, data
        assert data["error"] and "\n" not in data["error"] and "Traceback" not in data["error"]
        return data["error"]

    return check
