"""CLI hardening and the passive-safety wiring: output paths checked
before any work, plan's --force, exit codes 0/3/2/1 without tracebacks, run.json
provenance, plan --drift-orbits/--mc writing safety.json, verify --out."""

from __future__ import annotations

import dataclasses
import hashlib
import json
import subprocess
import sys
from importlib import metadata
from pathlib import Path

import pytest

from intentguide.cli.common import DEBUG_ENV
from intentguide.gitinfo import git_describe

FAST = ["--reasoning", "heuristic", "--waypointer", "heuristic", "--search", "1",
        "--mc", "20", "--no-verify"]


def _plan(cli, out, *extra):
    return cli("plan", "--scenario", "default", "--out", out, *FAST, *extra)


NO_FIGURES = "--no-figures"  # where a test reads no PNG (tests/pipeline draw and compare them)


def _not_converged(monkeypatch):
    """Make every SCP solve report max_iterations (the iterate is kept)."""
    import intentguide.scp.api as api

    real = api.solve

    def failing(*args, **kwargs):
        sol = real(*args, **kwargs)
        res = dataclasses.replace(sol.result, status="max_iterations",
                                  diagnosis="diagnosis from the test", pinned=None)
        return dataclasses.replace(sol, result=res)

    monkeypatch.setattr(api, "solve", failing)


# --- plan: safety report, provenance, exit codes ---------------------------------------
def test_plan_writes_safety_and_provenance(cli, tmp_path):
    out = tmp_path / "run"
    res = _plan(cli, out, "--drift-orbits", "2", "--seed", "4")
    assert res.exit_code == 0, res.stderr
    names = {p.name for p in out.iterdir()}
    assert {"plan.json", "waypoints.json", "trajectory.json", "candidates.json",
            "safety.json", "safety.png", "trajectory.png", "run.json"} == names
    safety = json.loads((out / "safety.json").read_text())
    traj = json.loads((out / "trajectory.json").read_text())
    assert safety["drift_orbits"] == 2.0 and traj["scenario"]["drift_orbits"] == 2.0
    assert safety["monte_carlo"]["draws_per_burn"] == 20
    assert safety["monte_carlo"]["seed"] == 4
    assert "2 orbits of free drift" in " ".join(res.stdout.split())
    run = json.loads((out / "run.json").read_text())
    assert run["drift_orbits"] == 2.0 and run["monte_carlo_draws"] == 20
    pk = run["environment"]["packages"]
    for name in ("numpy", "scipy", "clarabel", "cvxpy", "torch", "transformers"):
        assert pk[name] == metadata.version(name)
    assert run["environment"]["git"] == git_describe()
    assert git_describe() in traj["version"]
    assert run["models"] == {"reasoner": None, "waypointer": None}  # heuristic stages


def test_plan_records_the_sha256_of_each_model(cli, tmp_path):
    out = tmp_path / "run"
    res = cli("plan", "--scenario", "default", "--out", out, "--search", "1", "--mc", "0",
              "--no-verify", NO_FIGURES)
    assert res.exit_code in (0, 3), res.stderr
    models = json.loads((out / "run.json").read_text())["models"]
    for stage in ("reasoner", "waypointer"):
        d = Path(models[stage]["path"])
        files = models[stage]["files"]
        assert "model.safetensors" in files
        for name, sha in files.items():
            assert sha == hashlib.sha256((d / name).read_bytes()).hexdigest()


def test_versions_are_read_without_importing_torch():
    code = ("import sys; from intentguide.pipeline.record import environment; "
            "e = environment(); assert e['packages']['torch']; "
            "assert 'torch' not in sys.modules, 'torch imported'")
    res = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         timeout=120)
    assert res.returncode == 0, res.stderr


def test_git_describe_without_git(monkeypatch):
    import intentguide.gitinfo as gi

    def no_git(*a, **k):
        raise FileNotFoundError("git")

    gi.git_describe.cache_clear()
    monkeypatch.setattr(gi.subprocess, "run", no_git)
    try:
        assert gi.git_describe() == "unknown"
        assert gi.code_version().endswith("(unknown)")
    finally:
        gi.git_describe.cache_clear()


def test_plan_not_converged_exits_3_without_fake_results(cli, tmp_path, monkeypatch):
    _not_converged(monkeypatch)
    out = tmp_path / "run"
    res = _plan(cli, out, NO_FIGURES)
    assert res.exit_code == 3, (res.stdout, res.stderr)
    assert json.loads((out / "trajectory.json").read_text())["status"] == "max_iterations"
    assert (out / "safety.json").exists() and (out / "run.json").exists()
    text = " ".join(res.stdout.split())
    assert "fuel │ - (not converged)" in text and "reward │ - (not converged)" in text
    assert "m/s" not in text.split("fuel │")[1].split("│")[0]
    assert "no passive-safety guarantee" in text
    assert "0.0 (0)" not in text  # the candidates table shows no numbers either


def test_plan_failed_verification_exits_3(cli, tmp_path, monkeypatch):
    import intentguide.scp.verify as verification

    real = verification.verify

    def failing(*a, **k):
        rep = real(*a, **k)
        rep.passed = False
        rep.checks[0].passed = False
        return rep

    monkeypatch.setattr(verification, "verify", failing)
    out = tmp_path / "run"
    args = [a for a in FAST if a != "--no-verify"]
    res = cli("plan", "--scenario", "default", "--out", out, *args, NO_FIGURES)
    assert res.exit_code == 3, (res.stdout, res.stderr)
    assert "FAILED" in res.stdout


def test_solve_not_converged_exits_3(cli, tmp_path, monkeypatch, fast_plan):
    first = fast_plan
    _not_converged(monkeypatch)
    out = tmp_path / "t.json"
    res = cli("solve", "--scenario", "default", "--waypoints", first / "waypoints.json",
              "--out", out)
    assert res.exit_code == 3, res.stderr
    assert json.loads(out.read_text())["status"] == "max_iterations"
    assert "not converged" in res.stdout and "diagnosis from the test" in res.stdout


def test_solve_drift_orbits(cli, tmp_path, out_dir, assert_bad_input, fast_plan):
    first = fast_plan
    out = tmp_path / "t.json"
    res = cli("solve", "--scenario", "default", "--waypoints", first / "waypoints.json",
              "--out", out, "--drift-orbits", "1.5")
    assert res.exit_code in (0, 3), res.stderr
    assert json.loads(out.read_text())["scenario"]["drift_orbits"] == 1.5
    for bad in ("0", "-1", "33", "nan"):
        res = cli("solve", "--scenario", "default", "--waypoints", first / "waypoints.json",
                  "--out", out_dir / "t.json", "--drift-orbits", bad)
        assert "drift-orbits" in assert_bad_input(res, "--drift-orbits", out_dir)


@pytest.fixture(scope="module")
def fast_plan(tmp_path_factory):
    """One FAST plan of the default scenario for the verify and solve tests (built once)."""
    from typer.testing import CliRunner

    from intentguide.cli import app

    first = tmp_path_factory.mktemp("fast") / "first"
    res = CliRunner().invoke(app, ["plan", "--scenario", "default", "--out", str(first),
                                   *FAST, NO_FIGURES], catch_exceptions=False)
    assert res.exit_code == 0, res.stderr
    return first


def test_verify_writes_the_safety_report(cli, tmp_path, fast_plan):
    first = fast_plan
    rep_dir = tmp_path / "report"
    res = cli("verify", first / "trajectory.json", "--mc", "30", "--out", rep_dir)
    assert res.exit_code == (0 if "PASSED" in res.stdout else 3), res.stderr
    assert {p.name for p in rep_dir.iterdir()} == {"safety.json", "safety.png"}
    safety = json.loads((rep_dir / "safety.json").read_text())
    assert safety["monte_carlo"]["draws_per_burn"] == 30
    assert "guarantee:" in res.stdout


def test_verify_fails_with_exit_3(cli, tmp_path, fast_plan):
    first = fast_plan
    traj = json.loads((first / "trajectory.json").read_text())
    traj["roe_m"][3][1] += 500.0  # breaks the dynamics
    bad = tmp_path / "bad.json"
    bad.write_text(json.dumps(traj))
    res = cli("verify", bad, "--mc", "0")
    assert res.exit_code == 3 and "FAILED" in res.stdout


def test_mc_defaults():
    import inspect

    from intentguide.cli.pipeline import plan_cmd
    from intentguide.cli.verify import verify_cmd
    from intentguide.scp.certify import MC_DRAWS_PLAN, MC_DRAWS_VERIFY

    assert inspect.signature(plan_cmd).parameters["mc"].default.default == MC_DRAWS_PLAN
    assert inspect.signature(verify_cmd).parameters["mc"].default.default == MC_DRAWS_VERIFY


# --- plan --out: never a mixed folder --------------------------------------------------
def test_plan_refuses_a_non_empty_folder_and_force_clears_the_old_run(cli, tmp_path,
                                                                      assert_bad_input):
    out = tmp_path / "run"
    out.mkdir()
    (out / "trajectory.html").write_text("stale")
    (out / "notes.txt").write_text("mine")
    res = _plan(cli, out)
    assert res.exit_code == 2 and res.stderr.count("\n") == 1
    assert res.stderr.startswith("error: --out: ") and "--force" in res.stderr
    assert {p.name for p in out.iterdir()} == {"trajectory.html", "notes.txt"}
    res = _plan(cli, out, "--force", NO_FIGURES)
    assert res.exit_code == 0, res.stderr
    names = {p.name for p in out.iterdir()}
    assert "trajectory.html" not in names and "notes.txt" in names
    assert "trajectory.json" in names


# --- internal errors: one line, exit 1 -------------------------------------------------
def test_internal_error_is_one_line_exit_1(cli, tmp_path, monkeypatch):
    import intentguide.scenario.inputs as inputs

    def boom(*a, **k):
        raise RuntimeError("simulated bug\nsecond line")

    monkeypatch.setattr(inputs, "load_scenario", boom)
    monkeypatch.delenv(DEBUG_ENV, raising=False)
    res = cli("propagate", "--scenario", "default", "--out", tmp_path / "t.json")
    assert res.exit_code == 1
    lines = res.stderr.splitlines()
    assert len(lines) == 1 and lines[0].startswith("error: internal error (RuntimeError: "
                                                   "simulated bug second line")
    assert "Traceback" not in res.stderr and not (tmp_path / "t.json").exists()
    monkeypatch.setenv(DEBUG_ENV, "1")
    with pytest.raises(RuntimeError, match="simulated bug"):
        cli("propagate", "--scenario", "default", "--out", tmp_path / "t.json")


def test_help_states_the_exit_codes(cli):
    for verb in ("plan", "solve", "verify"):
        text = " ".join(cli(verb, "--help").stdout.split())
        assert "Exit codes: 0" in text and "3" in text and "2 bad input" in text
        assert "1 internal error" in text


# --- sizes -----------------------------------------------------------------------------
def test_case_names_are_wide_enough():
    from intentguide.data.cases import CASE_FILE, name_digits

    assert name_digits(1) == 5 and name_digits(100_000) == 5
    assert name_digits(100_001) == 6 and name_digits(10**7) == 7
    assert CASE_FILE.match("1234567.scenario.json")


def test_sample_reports_progress_on_long_runs(capsys):
    from intentguide.cli.sample import PROGRESS_EVERY, _progress

    _progress(5, 10)
    assert capsys.readouterr().err == ""
    _progress(PROGRESS_EVERY, 3 * PROGRESS_EVERY)
    assert f"{PROGRESS_EVERY}/{3 * PROGRESS_EVERY}" in capsys.readouterr().err
