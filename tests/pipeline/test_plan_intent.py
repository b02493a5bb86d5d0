"""`plan --intent-text` / `--intent-file` end to end: the plan meets the limits it was
given, or the run says which it cannot meet (exit 3); a limit that no admissible answer
can meet is bad input naming it (exit 2, nothing written); the API's forms."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
from typer.testing import CliRunner

from intentguide.cli import app

TEXT = "safety first, then fuel; at most 3 cm/s; done within 12 hours"
FAST = ("--reasoning", "heuristic", "--waypointer", "heuristic", "--search", "2",
        "--no-verify", "--mc", "0", "--no-figures")


def _cli(*args):
    return CliRunner().invoke(app, [str(a) for a in args], catch_exceptions=False)


def _check_within(out: Path, res, max_dv: float, max_tf: float) -> None:
    traj = json.loads((out / "trajectory.json").read_text())
    m = traj["metrics"]
    if res.exit_code == 0:
        assert traj["status"] == "converged"
        assert m["fuel_mps"] <= max_dv and m["time_s"] <= max_tf
    else:  # says which limit it cannot meet
        assert res.exit_code == 3
        assert "no plan satisfies" in res.stdout.replace("\n", " ") or \
            traj["status"] != "converged"
    assert traj["plan"]["tf_s"] <= max_tf   # known before solving: never proposed beyond


def test_plan_intent_text_heuristic(tmp_path):
    out = tmp_path / "run"
    res = _cli("plan", "--scenario", "default", "--intent-text", TEXT, "--out", out, *FAST)
    assert res.stdout.startswith("understood as:"), res.stdout[:200]
    _check_within(out, res, 0.03, 43200.0)
    cands = json.loads((out / "candidates.json").read_text())
    assert cands["intent"] == ["safety_margin", "fuel", "time", "observation"]
    assert all(c["tf_s"] <= 43200 for c in cands["candidates"])
    for c in cands["candidates"]:  # every converged plan above the limit says so
        if c["status"] == "converged" and c["metrics"]["fuel_mps"] > 0.03:
            assert c["diagnosis"].startswith("misses max_dv_mps")


@pytest.mark.slow
def test_plan_intent_text_shipped_models(tmp_path):
    out = tmp_path / "run"
    res = _cli("plan", "--scenario", "default", "--intent-text", TEXT, "--out", out)
    _check_within(out, res, 0.03, 43200.0)


@pytest.mark.slow
def test_plan_no_plan_satisfies_exits_3(tmp_path):
    spec = {"schema": "intentguide.intent/1", "priority": ["fuel"],
            "limits": {"max_dv_mps": 1e-4}}
    f = tmp_path / "intent.json"
    f.write_text(json.dumps(spec))
    out = tmp_path / "run"
    res = _cli("plan", "--scenario", "default", "--intent-file", f, "--out", out, *FAST)
    assert res.exit_code == 3, res.stdout
    run = json.loads((out / "run.json").read_text())
    assert run["status"] == "no plan satisfies"
    plan = json.loads((out / "plan.json").read_text())
    assert plan["reasoning"].startswith("no plan satisfies: max_dv_mps <= 0.0001 m/s")
    assert "misses max_dv_mps by" in plan["reasoning"]


@pytest.mark.parametrize(("args", "field"), [
    (("--intent-text", "circumnavigate within 2 hours"), "intent.limits.max_tf_s"),
    (("--intent-text", "dock with the target"), "intent.text"),
    (("--intent-text", "fuel first", "--intent", "fuel,time,observation,safety_margin"),
     "--intent"),
])
def test_plan_intent_bad_input(tmp_path, args, field):
    out = tmp_path / "run"
    res = _cli("plan", "--scenario", "default", "--out", out, *args, *FAST)
    assert res.exit_code == 2, res.stdout
    lines = res.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith(f"error: {field}"), res.stderr
    assert res.stdout == ""
    assert not out.exists() or not any(out.iterdir())
    if field.endswith("max_tf_s"):
        assert "takes" in lines[0]


def test_plan_intent_file_bad_field(tmp_path):
    f = tmp_path / "intent.json"
    f.write_text(json.dumps({"schema": "intentguide.intent/1", "priority": ["fuel"],
                             "limits": {"max_dv_mps": "3 cm/s"}}))
    res = _cli("plan", "--scenario", "default", "--intent-file", f, "--out",
               tmp_path / "run", *FAST)
    assert res.exit_code == 2 and "intent.limits.max_dv_mps" in res.stderr
