"""`intentguide solve`, `verify` and `plot` on sampled heuristic cases."""

from __future__ import annotations

import dataclasses
import json

import pytest

from intentguide.schemas import Trajectory
from intentguide.vocab import STATUSES

PNG_MAGIC = b"\x89PNG\r\n\x1a\n"
SEED = 7


@pytest.fixture(scope="module")
def cases(tmp_path_factory):
    """Cases 0..3 of seed 7 with heuristic plans and waypoints."""
    from typer.testing import CliRunner

    from intentguide.cli import app

    d = tmp_path_factory.mktemp("cases")
    res = CliRunner().invoke(app, ["sample", "--seed", str(SEED), "--count", "4", "--out",
                                   str(d / "c"), "--with-heuristics"])
    assert res.exit_code == 0, res.stderr
    return d / "c"


def _solve_args(cases, i, out, plan=True):
    args = ["solve", "--scenario", cases / f"{i:05d}.scenario.json", "--waypoints",
            cases / f"{i:05d}.waypoints.json", "--out", out]
    return args + (["--plan", cases / f"{i:05d}.plan.json"] if plan else [])


@pytest.mark.parametrize(("i", "plan"), [(0, True), (3, True), (3, False)])
def test_solve_writes_trajectory(cli, cases, out_dir, i, plan):
    out = out_dir / "t.json"
    res = cli(*_solve_args(cases, i, out, plan), "--plot", out_dir / "t.png")
    assert res.exit_code == 0, res.stderr
    traj = json.loads(out.read_text())
    Trajectory.model_validate(traj)
    assert traj["status"] in STATUSES
    assert traj["status"] in res.stdout
    wps = json.loads((cases / f"{i:05d}.waypoints.json").read_text())
    assert traj["waypoints"] == wps
    assert (traj["plan"] is not None) == plan
    n = sum(w["steps"] for w in wps["waypoints"])
    assert len(traj["t_s"]) == n + 1 and len(traj["dv_rtn_mps"]) == n
    assert (out_dir / "t.png").read_bytes()[:8] == PNG_MAGIC
    assert sorted(p.name for p in out_dir.iterdir()) == ["t.json", "t.png"]
    # metrics recomputed from the file alone equal the stored ones
    res = cli("metrics", out, "--json")
    got = json.loads(res.stdout)
    # the burn count is the burn plan's (trajectory.json's burn_plan record)
    assert got.pop("burns") == traj["burn_plan"]["n_burns"]
    assert got.pop("min_impulse_mps") == traj["burn_plan"]["min_impulse_mps"]
    assert got == pytest.approx(traj["metrics"], rel=1e-12, abs=1e-12)


def test_solve_not_converged_still_writes(cli, cases, out_dir, monkeypatch):
    """A run that does not converge writes its file with its status and exits 3."""
    import intentguide.scp.api as api

    real = api.solve

    def failing(*args, **kwargs):
        sol = real(*args, **kwargs)
        res = dataclasses.replace(sol.result, status="max_iterations",
                                  diagnosis="diagnosis from the test")
        return dataclasses.replace(sol, result=res)

    monkeypatch.setattr(api, "solve", failing)
    out = out_dir / "t.json"
    res = cli(*_solve_args(cases, 3, out))
    assert res.exit_code == 3, res.stderr
    assert json.loads(out.read_text())["status"] == "max_iterations"
    assert "diagnosis from the test" in res.stdout


def test_verify_and_plot(cli, cases, out_dir):
    out = out_dir / "t.json"
    assert cli(*_solve_args(cases, 0, out)).exit_code == 0
    res = cli("verify", out, "--json", "--mc", 50)
    assert res.exit_code in (0, 3), res.stderr
    report = json.loads(res.stdout)
    assert res.exit_code == (0 if report["passed"] else 3)
    assert report["safety"]["schema"].startswith("intentguide.safety")
    assert report["checks"] and {"name", "passed", "value", "limit", "detail"} <= set(
        report["checks"][0])
    res = cli("verify", out, "--mc", 20, "--seed", 3)
    assert res.exit_code == (0 if "PASSED" in res.stdout else 3)
    assert "Monte Carlo" in res.stdout
    png = out_dir / "fig.png"
    res = cli("plot", out, "--out", png)
    assert res.exit_code == 0, res.stderr
    assert png.read_bytes()[:8] == PNG_MAGIC


def test_verify_plot_bad_input(cli, write_json, out_dir, assert_bad_input):
    bad = write_json("bad.json", {"schema": "intentguide.trajectory/1"})
    assert_bad_input(cli("verify", bad), "trajectory.", out_dir)
    assert_bad_input(cli("plot", bad, "--out", out_dir / "f.png"), "trajectory.", out_dir)
    assert_bad_input(cli("verify", bad, "--mc", -1), "--mc", out_dir)
