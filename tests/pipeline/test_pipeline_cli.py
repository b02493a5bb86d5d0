"""`intentguide plan`: outputs, run.json, overrides, and the bad-input rule (exit 2, one
line naming the field, nothing written)."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
from typer.testing import CliRunner

from intentguide.cli import app
from intentguide.pipeline import HeuristicWaypointer, plan_from_behaviors
from intentguide.schemas import Plan, Trajectory, default_scenario, dump

SEQ = "drift_minus_v,station_keeping,drift_minus_v"
PNG_MAGIC = b"\x89PNG\r\n\x1a\n"


def _cli(*args):
    return CliRunner().invoke(app, [str(a) for a in args], catch_exceptions=False)


def _bad(result, field: str, out: Path) -> str:
    assert result.exit_code == 2, (result.exit_code, result.stdout, result.stderr)
    lines = result.stderr.splitlines()
    assert len(lines) == 1, result.stderr
    assert lines[0].startswith(f"error: {field}"), lines[0]
    assert result.stdout == ""
    assert not out.exists() or list(out.iterdir()) == []
    return lines[0]


def _write(path: Path, obj) -> Path:
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps(obj))
    return path


def test_plan_default_writes_everything(tmp_path):
    out = tmp_path / "out"
    res = _cli("plan", "--scenario", "default", "--out", out, "--seed", 3, "--html")
    assert res.exit_code == 0, res.stderr
    names = {"plan.json", "waypoints.json", "trajectory.json", "trajectory.png",
             "trajectory.html", "run.json", "candidates.json", "safety.json", "safety.png"}
    assert {p.name for p in out.iterdir()} == names
    traj = json.loads((out / "trajectory.json").read_text())
    Trajectory.model_validate(traj)
    assert traj["verification"]["passed"] in (True, False)
    assert (out / "trajectory.png").read_bytes()[:8] == PNG_MAGIC
    assert "<svg" in (out / "trajectory.html").read_text()
    run = json.loads((out / "run.json").read_text())
    assert run["seed"] == 3 and run["intent"] == default_scenario().intent
    assert run["stages"] == {"reasoner": "neural", "waypointer": "neural",
                             "solver": "scp"}
    assert run["overrides"] == {"behaviors": None, "plan": None, "waypoints": None}
    assert run["code_version"].startswith("intentguide ")
    for word in ("behaviours", "t_f", "reason", "waypoints", "fuel", "status",
                 "verification"):
        assert word in res.stdout
    # same seed, same plan and waypoints
    again = tmp_path / "again"
    assert _cli("plan", "--scenario", "default", "--out", again, "--seed", 3, "--mc", 0,
                "--no-verify", "--no-figures").exit_code == 0
    assert not (again / "trajectory.png").exists() and not (again / "safety.png").exists()
    assert set(json.loads((again / "run.json").read_text())["files"]) == \
        {"plan", "waypoints", "trajectory", "candidates", "safety", "run"}
    for name in ("plan.json", "waypoints.json"):
        assert (out / name).read_text() == (again / name).read_text()


def test_plan_search_writes_the_candidates(tmp_path):
    from intentguide.decision.evaluate import Candidate, Solved
    from intentguide.decision.explain import check, explain
    from intentguide.decision.propose import Proposal
    from intentguide.schemas import Candidates

    out = tmp_path / "out"
    intent = "observation,safety_margin,fuel,time"
    res = _cli("plan", "--scenario", "default", "--out", out, "--search", 6, "--intent",
               intent, "--mc", 0, "--no-verify", "--no-figures")
    assert res.exit_code == 0, res.stderr
    doc = Candidates.model_validate(json.loads((out / "candidates.json").read_text()))
    assert len(doc.candidates) == 6 and doc.intent == intent.split(",")
    cands = [c.model_dump() for c in doc.candidates]
    chosen = cands[doc.chosen]
    traj = json.loads((out / "trajectory.json").read_text())
    plan = Plan.model_validate(json.loads((out / "plan.json").read_text()))
    assert traj["metrics"] == chosen["metrics"]
    assert (plan.b_seq, plan.tf_s) == (chosen["b_seq"], chosen["tf_s"])
    # the written reason is the sentence of the claims made on the file's numbers, and
    # every claim is true of them
    typed = [Candidate(Proposal(plan.model_copy(update={"b_seq": c["b_seq"], "tf_s": c["tf_s"]}),
                                c["rank"], c["score"]),
                       Solved(c["status"], c["metrics"], c["diagnosis"])) for c in cands]
    why = explain(typed, doc.chosen, doc.intent)
    assert why.text() == plan.reasoning
    assert check(why, typed, doc.chosen, doc.intent) == []
    assert "candidates (top 5 of 6 evaluated" in res.stdout
    run = json.loads((out / "run.json").read_text())
    assert run["search"] == 6 and run["decision"]["chosen"] == doc.chosen
    # --search 1: the paper's single answer, still a candidates file of one
    one = tmp_path / "one"
    assert _cli("plan", "--scenario", "default", "--out", one, "--search", 1, "--intent",
                intent, "--mc", 0, "--no-verify", "--no-figures").exit_code == 0
    doc1 = json.loads((one / "candidates.json").read_text())
    assert len(doc1["candidates"]) == 1 and doc1["candidates"][0]["rank"] == 0
    assert doc1["candidates"][0]["b_seq"] == cands[0]["b_seq"]


def test_plan_with_operator_overrides(tmp_path):
    sc = default_scenario()
    plan = plan_from_behaviors(sc, SEQ.split(","))
    wps = HeuristicWaypointer(9).waypoints(sc, plan)
    wfile = _write(tmp_path / "in" / "w.json", dump(wps))
    out = tmp_path / "out"
    res = _cli("plan", "--scenario", "default", "--behaviors", SEQ, "--waypoints", wfile,
               "--intent", "fuel,time,observation,safety_margin", "--out", out,
               "--mc", 0, "--no-verify", "--no-figures")
    status = json.loads((out / "trajectory.json").read_text())["status"]
    assert res.exit_code == (0 if status == "converged" else 3), res.stderr
    got = Plan.model_validate(json.loads((out / "plan.json").read_text()))
    assert got.source == "operator" and ",".join(got.b_seq) == SEQ
    assert json.loads((out / "waypoints.json").read_text()) == dump(wps)
    run = json.loads((out / "run.json").read_text())
    assert run["stages"]["reasoner"] == "operator"
    assert run["stages"]["waypointer"] == "operator"
    assert run["overrides"]["behaviors"] == SEQ.split(",")
    assert run["intent"] == ["fuel", "time", "observation", "safety_margin"]
    # a plan file works the same way
    pfile = _write(tmp_path / "in" / "p.json", dump(plan))
    out2 = tmp_path / "out2"
    res = _cli("plan", "--scenario", "default", "--plan", pfile, "--out", out2, "--mc", 0,
               "--no-verify", "--no-figures")
    assert res.exit_code in (0, 3), res.stderr
    assert json.loads((out2 / "plan.json").read_text()) == dump(plan)


def test_plan_figures_are_those_drawn_inline(tmp_path, monkeypatch):
    """The figures `plan` renders in its forked worker (jobs.background) are byte-equal to
    the inline path's and to what plot_trajectory / plot_safety draw from the files."""
    from intentguide.jobs.background import INLINE_ENV
    from intentguide.plotting import plot_trajectory
    from intentguide.safety.figure import plot_safety
    from intentguide.scp.certify import trajectory_safety
    from intentguide.scp.trajectory import Trajectory

    args = ("plan", "--scenario", "default", "--behaviors", SEQ, "--seed", 2, "--mc", 50)
    assert _cli(*args, "--out", tmp_path / "fork").exit_code in (0, 3)
    monkeypatch.setenv(INLINE_ENV, "1")
    assert _cli(*args, "--out", tmp_path / "inline").exit_code in (0, 3)
    for name in ("trajectory.png", "safety.png"):
        got = (tmp_path / "fork" / name).read_bytes()
        assert got[:8] == PNG_MAGIC
        assert got == (tmp_path / "inline" / name).read_bytes(), name
    traj = Trajectory.from_json(json.loads((tmp_path / "fork" / "trajectory.json").read_text()))
    ref = plot_trajectory(traj, tmp_path / "ref.png").read_bytes()
    assert ref == (tmp_path / "fork" / "trajectory.png").read_bytes()
    rep = trajectory_safety(traj, mc=50, seed=2)
    ref = plot_safety(rep, tmp_path / "ref-safety.png").read_bytes()
    assert ref == (tmp_path / "fork" / "safety.png").read_bytes()


@pytest.fixture
def files(tmp_path):
    sc = default_scenario()
    plan = plan_from_behaviors(sc, SEQ.split(","))
    wps = dump(HeuristicWaypointer(9).waypoints(sc, plan))
    bad_steps = json.loads(json.dumps(wps))
    bad_steps["waypoints"][1]["steps"] = 99
    bad_plan = dump(plan)
    bad_plan["b_seq"][1] = "drift_plus_v"
    no_intent = dump(sc)
    no_intent["intent"] = None
    d = tmp_path / "in"
    return {"wps": _write(d / "w.json", wps), "bad_steps": _write(d / "ws.json", bad_steps),
            "bad_plan": _write(d / "p.json", bad_plan),
            "no_intent": _write(d / "s.json", no_intent)}


@pytest.mark.parametrize(("args", "field", "words"), [
    (["--behaviors", "drift_minus_v,warp_drive,drift_minus_v"], "--behaviors[1]",
     "unknown behaviour 'warp_drive'"),
    (["--behaviors", "station_keeping,station_keeping,drift_minus_v"], "--behaviors[0]",
     "'station_keeping' is not admissible from domain 'b'"),
    (["--behaviors", "drift_minus_v,station_keeping"], "--behaviors", "is incomplete"),
    (["--plan", "{bad_plan}"], "plan.b_seq[1]", "'drift_plus_v' is not admissible"),
    (["--behaviors", SEQ, "--plan", "{bad_plan}"], "--plan", "not both"),
    (["--behaviors", SEQ, "--waypoints", "{bad_steps}"], "waypoints.waypoints[1].steps",
     "expected 19 to 30 steps"),
    (["--waypoints", "{wps}", "--seed", "1"], "waypoints.waypoints",
     "give --behaviors or --plan matching the waypoints"),
    (["--intent", "fuel,fuel,time,observation"], "--intent", "permutation"),
    (["--reasoning", "oracle"], "--reasoning", "expected one of heuristic, neural"),
    (["--waypointer", "magic"], "--waypointer", "expected one of heuristic, neural"),
    (["--seed", "-1"], "--seed", "non-negative"),
    (["--search", "0"], "--search", "positive integer"),
    (["--workers", "0"], "--workers", "positive integer"),
    (["--waypoints", "{missing}"], "waypoints", "cannot read file"),
])
def test_plan_bad_input(tmp_path, files, args, field, words):
    out = tmp_path / "out"
    subst = {**{k: str(v) for k, v in files.items()}, "missing": str(tmp_path / "nope.json")}
    args = [a.format(**subst) for a in args]
    line = _bad(_cli("plan", "--scenario", "default", "--out", out, *args), field, out)
    assert words in line


def test_search_clipped_to_the_admissible_answers_says_so(tmp_path):
    """dt_s = 3 h leaves the default scenario four admissible (sequence, N) answers:
    --search 16 evaluates the four and prints one line saying so."""
    sc = dump(default_scenario())
    sc["dt_s"] = 10800.0
    path = _write(tmp_path / "sc.json", sc)
    out = tmp_path / "out"
    res = _cli("plan", "--scenario", path, "--out", out, "--reasoning", "heuristic",
               "--waypointer", "heuristic", "--search", 16, "--mc", 0, "--no-verify",
               "--no-figures")
    assert res.exit_code in (0, 3), res.stderr
    notes = [ln for ln in res.stderr.splitlines() if ln.startswith("note: --search")]
    assert notes == ["note: --search 16 clipped to 4: the reasoner found 4 distinct "
                     "admissible plans"]
    assert len(json.loads((out / "candidates.json").read_text())["candidates"]) == 4
    res = _cli("plan", "--scenario", path, "--out", tmp_path / "one", "--reasoning",
               "heuristic", "--waypointer", "heuristic", "--search", 4, "--mc", 0,
               "--no-verify", "--no-figures")
    assert "note:" not in res.stderr


def test_plan_needs_an_intent(tmp_path, files):
    out = tmp_path / "out"
    line = _bad(_cli("plan", "--scenario", files["no_intent"], "--out", out), "--intent", out)
    assert "the scenario has no intent" in line


def test_candidates_table_explains_its_columns():
    """The terminal's candidates table says what each column means and names the
    behaviours behind the ids it shows (only those)."""
    from types import SimpleNamespace

    from intentguide.cli.pipeline import CANDIDATE_COLUMNS, candidates_caption
    from intentguide.vocab import BEHAVIOR_IDS

    class Dec:
        candidates = [SimpleNamespace(plan=SimpleNamespace(b_seq=b))
                      for b in (["drift_minus_v", "station_keeping"], ["drift_plus_v"])]

        def display_order(self):
            return [1, 0]

    text = candidates_caption(Dec())
    for b in ("drift_minus_v", "station_keeping", "drift_plus_v"):
        assert f"{BEHAVIOR_IDS[b]} {b}" in text
    assert "log-likelihood" in text and "proposal rank" in text and "R_o" in text
    assert "score" not in CANDIDATE_COLUMNS and "logL" in CANDIDATE_COLUMNS
    assert "Table-2" not in text
