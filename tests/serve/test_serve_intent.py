"""The API's intent forms: `/api/intent` parses words (422 naming `intent.text` on an
abstention), `/api/plan` takes `"intent"` as a list, an intent object or `{"text": ...}`,
and the words give the same intent as the `intent` verb."""

from __future__ import annotations

import json

import pytest
from typer.testing import CliRunner

from intentguide.cli import app

TEXT = "safety first, then fuel; at most 3 cm/s; done within 12 hours"


def test_api_intent_parses_as_the_cli(client):
    r = client.post("/api/intent", json={"text": TEXT})
    assert r.status_code == 200, r.text
    got = r.json()
    cli = CliRunner().invoke(app, ["intent", TEXT, "--json"], catch_exceptions=False)
    assert got["intent"] == json.loads(cli.stdout)
    assert any(line.startswith("limits.max_dv_mps") for line in got["understood"])


def test_api_intent_abstains_with_422(bad):
    err = bad("/api/intent", {"text": "dock with the target"}, "intent.text")
    assert "dock" in err
    bad("/api/intent", {"words": "x"}, "words")


def test_api_plan_with_words(client, fast):
    r = client.post("/api/plan", json={"scenario": "default", "intent": {"text": TEXT},
                                       "search": 1, "verify": False, "safety": False,
                                       **fast})
    assert r.status_code == 200, r.text
    ans = r.json()
    assert ans["intent"]["limits"]["max_dv_mps"] == 0.03 and ans["understood"]
    m = ans["trajectory"]["metrics"]
    if ans["status"] == "converged":
        assert m["fuel_mps"] <= 0.03 and m["time_s"] <= 43200
    else:
        assert ans["decision"]["reason"].startswith(("no plan satisfies", "None of the"))
    assert ans["candidates"]["intent"] == ["safety_margin", "fuel", "time", "observation"]


def test_api_plan_bad_intent_object(bad):
    bad("/api/plan", {"scenario": "default", "intent": {"schema": "intentguide.intent/1",
                                                        "priority": ["speed"]}},
        "intent.priority[0]")


@pytest.mark.slow
def test_api_and_cli_words_give_the_same_plan(client, fast, tmp_path):
    """Parity: the same words and settings through the API and through `plan`."""
    body = {"scenario": "default", "intent": {"text": TEXT}, "search": 2, "verify": False,
            "safety": False, **fast}
    api = client.post("/api/plan", json=body).json()
    out = tmp_path / "run"
    CliRunner().invoke(app, ["plan", "--scenario", "default", "--intent-text", TEXT,
                             "--reasoning", "heuristic", "--waypointer", "heuristic",
                             "--seed", "0", "--search", "2", "--no-verify", "--mc", "0",
                             "--out", str(out)], catch_exceptions=False)
    plan = json.loads((out / "plan.json").read_text())
    assert (plan["b_seq"], plan["tf_s"]) == (api["plan"]["b_seq"], api["plan"]["tf_s"])
    assert plan["reasoning"] == api["decision"]["reason"]
