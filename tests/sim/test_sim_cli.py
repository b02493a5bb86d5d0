"""`intentguide simulate`: the files it writes (the README's command on a small plan) and
the bad-input rule (one line naming the flag, exit 2, nothing written; a plan that did not
converge is refused with exit 3)."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
from typer.testing import CliRunner

from intentguide.cli import app
from intentguide.seeds import SIM_RUN, run_seed
from intentguide.sim import read_runs, summary
from intentguide.sim.summary import TIMING_KEYS


def _run(*args: object):
    return CliRunner().invoke(app, [str(a) for a in args], catch_exceptions=False)


def test_simulate_writes_the_summary_the_table_and_the_figure(plan_dir, tmp_path):
    out = tmp_path / "sim"
    res = _run("simulate", plan_dir, "--runs", 2, "--seed", 1, "--replan", "none",
               "--thrust-scale-sigma", 0.01, "--out", out)
    assert res.exit_code == 0, res.stdout + res.stderr
    doc = json.loads((out / "simulation.json").read_text())
    assert doc["schema"] == "intentguide.simulation/1"
    assert (doc["runs"], doc["seed"], doc["replan"]) == (2, 1, "none")
    for key in ("koz_entries", "terminal_in_domain", "min_range_m", "dv_mps", "resolve_s",
                "resolve_failures", "worst_run", "per_run"):
        assert key in doc
    assert doc["per_run"] == "simulation_runs.parquet" and doc["resolve_failures"] == 0
    assert (out / "simulation.png").read_bytes()[:4] == b"\x89PNG"
    assert (out / "simulation_runs.parquet").stat().st_size > 0
    assert "worst run" in res.stdout and "2/2 runs" in res.stderr
    assert sorted(p.name for p in out.iterdir()) == ["simulation.json", "simulation.png",
                                                     "simulation_runs.parquet"]
    # the summary is recomputed from the per-run file alone
    table, info = read_runs(out / "simulation_runs.parquet")
    untimed = {k: v for k, v in doc.items() if k not in TIMING_KEYS + ("code_version",)}
    again = summary(table, info)
    assert untimed == {k: v for k, v in again.items() if k not in TIMING_KEYS}
    assert table.column("seed").to_pylist() == [run_seed(1, i, SIM_RUN) for i in range(2)]
    assert doc["worst_run"]["min_range_m"] == min(table.column("min_range_m").to_pylist())


@pytest.mark.parametrize("args,field", [
    (("--runs", 0), "--runs"), (("--runs", 100_001), "--runs"),
    (("--workers", 65), "--workers"), (("--replan", "sometimes"), "--replan"),
    (("--missed-burn", 99), "--missed-burn"), (("--missed-burn", "x"), "--missed-burn"),
    (("--thrust-scale-sigma", -1), "--thrust-scale-sigma"),
    (("--error-scale", "nan"), "--error-scale"), (("--backend", "ray"), "--backend"),
    (("--after-safe-mode", "later"), "--after-safe-mode"),
])
def test_bad_input_is_one_line_naming_the_flag(plan_dir, tmp_path, args, field):
    out = tmp_path / "sim"
    out.mkdir()
    res = _run("simulate", plan_dir, "--runs", 2, *args, "--out", out)
    assert res.exit_code == 2, res.stdout + res.stderr
    lines = res.stderr.splitlines()
    assert len(lines) == 1 and lines[0].startswith(f"error: {field}"), res.stderr
    assert list(out.iterdir()) == []


def test_a_missing_plan_folder_or_an_unconverged_plan_is_refused(plan_dir, tmp_path):
    res = _run("simulate", tmp_path / "nowhere", "--runs", 1)
    assert res.exit_code == 2 and res.stderr.startswith("error: PLANDIR")
    bad = tmp_path / "bad"
    bad.mkdir()
    traj = json.loads((Path(plan_dir) / "trajectory.json").read_text())
    (bad / "trajectory.json").write_text(json.dumps({**traj, "status": "infeasible"}))
    res = _run("simulate", bad, "--runs", 1)
    assert res.exit_code == 3 and len(res.stderr.splitlines()) == 1
    assert sorted(p.name for p in bad.iterdir()) == ["trajectory.json"]


@pytest.mark.slow
def test_the_readme_commands(tmp_path):
    """README, "Flying the plan in closed loop": its two commands, as written (the folder
    moved under tmp_path)."""
    import re
    import shlex

    readme = (Path(__file__).resolve().parents[2] / "README.md").read_text()
    section = readme.split("## Flying the plan in closed loop", 1)[1]
    block = re.search(r"```sh\n(.*?)```", section, re.S).group(1)
    lines = [ln for ln in block.strip().splitlines() if ln.strip()]
    assert len(lines) == 2
    for line in lines:
        argv = shlex.split(line.replace("out/plan", str(tmp_path / "plan")))
        assert argv[0] == ".venv/bin/intentguide"
        res = _run(*argv[1:])
        assert res.exit_code == 0, res.stdout + res.stderr
    doc = json.loads((tmp_path / "plan" / "simulation.json").read_text())
    assert doc["runs"] == 20 and doc["koz_entries"] == 0 and doc["resolve_failures"] == 0
