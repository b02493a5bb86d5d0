"""docs/FORMATS.md "The console's JSON API" is the API: each endpoint's request keys are
the ones its service function accepts (a key outside them is a 422 naming it), and the
answer keys are the keys of a real answer."""

from __future__ import annotations

import re
from pathlib import Path

import pytest

DOC = Path(__file__).resolve().parents[2] / "docs" / "FORMATS.md"


def _table() -> dict[str, tuple[set[str], str]]:
    text = DOC.read_text().split("## The console's JSON API", 1)[1]
    rows = {}
    for line in text.splitlines():
        m = re.match(r"\| (?:`GET` or )?`(?:GET|POST) (/api/\w+)` \| (.*?) \| (.*?) \|$", line)
        if m:
            rows[m.group(1)] = (set(re.findall(r"`(\w+)`", m.group(2))), m.group(3))
    return rows


def test_every_route_is_documented(app):
    routes = {r.path for r in app.routes if getattr(r, "path", "").startswith("/api/")}
    assert set(_table()) == routes


@pytest.mark.parametrize("path", ["/api/describe", "/api/plan", "/api/solve", "/api/verify",
                                  "/api/safety", "/api/export"])
def test_request_keys(client, path):
    keys, _ = _table()[path]
    r = client.post(path, json={"no_such_key": 1})
    assert r.status_code == 422 and r.json()["field"] == "no_such_key", r.text
    accepted = re.search(r"expected some of ([\w, ]+)", r.json()["error"])
    assert accepted is not None, r.json()["error"]
    got = {k.strip() for k in accepted.group(1).split(",")}
    assert got == keys


def test_answer_keys(client, planned):
    rows = _table()
    def documented(path):
        return set(re.findall(r"`(\w+)`", rows[path][1]))
    assert set(client.get("/api/health").json()) == documented("/api/health")
    assert set(client.get("/api/describe").json()) == documented("/api/describe")
    assert set(planned) == documented("/api/plan")
    body = {"trajectory": planned["trajectory"], "mc": 20}
    assert set(client.post("/api/safety", json=body).json()) == documented("/api/safety")
    sol = client.post("/api/solve", json={"scenario": "default", "plan": planned["plan"],
                                          "waypoints": planned["waypoints"]})
    assert sol.status_code == 200, sol.text
    assert set(sol.json()) == documented("/api/solve")
    ver = client.post("/api/verify", json=body).json()
    assert {"mc", "seed", "wall_s"} <= set(ver) and "passed" in ver
