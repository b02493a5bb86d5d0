"""The burn plan (scp.burns): one minimum impulse decides what is a burn in the exports,
the safety report, the metrics and the API; the impulses below it are removed, the kept
burns retargeted to the waypoints and the states re-propagated, and the result
re-verified.

References: the states of a burn plan are checked against the linear J2 model by
superposition of each burn's response (x_j = Phi(t_j, 0) x0 + sum of Phi(t_j, t_b) Gamma_b
u_b), not the node-to-node recursion the burn plan propagates with; the exports against
the files they write (OPM maneuver blocks, OEM segments, the burn CSV)."""

from __future__ import annotations

import csv
import json
from datetime import datetime, timedelta
from pathlib import Path

import numpy as np
import pytest
from typer.testing import CliRunner

from intentguide.astro.stm import control_matrix, stm_j2
from intentguide.cli import app
from intentguide.metrics.trajectory import measure
from intentguide.scenario.context import chief_elements
from intentguide.scenario.heuristics import heuristic_plan, heuristic_waypoints
from intentguide.schemas import default_scenario
from intentguide.scp.api import solve
from intentguide.scp.burns import (
    MIN_IMPULSE_DEFAULT_MPS,
    burn_plan,
    with_burn_plan,
)
from intentguide.scp.certify import trajectory_safety
from intentguide.scp.trajectory import Trajectory

EPOCH = "2026-12-15T12:00:00Z"
STATE_TOL_M = 1e-6     # the two linear propagations agree to round-off
MIB_MPS = 1e-4         # an operator's minimum impulse bit: the execution model's u_min


@pytest.fixture(scope="module")
def traj() -> Trajectory:
    """A converged heuristic solve of the default scenario, with an epoch (seed 3: about
    50 of its impulses lie below 1e-4 m/s)."""
    return _heuristic_solve(default_scenario(), 3)


def _heuristic_solve(sc, seed: int) -> Trajectory:
    sc = sc.model_copy(update={"epoch_utc": EPOCH})
    rng = np.random.default_rng(seed)
    plan = heuristic_plan(sc, rng)
    sol = measure(solve(sc, heuristic_waypoints(sc, plan, rng), plan))
    assert sol.status == "converged"
    return sol.trajectory()


def test_small_impulses_removed_states_propagated_waypoints_kept(traj):
    u = traj.dv_rtn_mps
    mag = np.linalg.norm(u, axis=1)
    assert burn_plan(traj).min_impulse_mps == MIN_IMPULSE_DEFAULT_MPS == 1e-6
    bp = burn_plan(traj, MIB_MPS)
    small = (mag > 0) & (mag < MIB_MPS)
    assert bp.removed == int(small.sum()) > 10
    assert np.all(bp.dv_rtn_mps[small] == 0.0)
    assert list(bp.nodes) == list(np.flatnonzero(mag >= MIB_MPS))
    assert np.all(np.linalg.norm(bp.dv_rtn_mps[bp.nodes], axis=1) >= MIB_MPS)
    # dynamically consistent: the linear J2 model from x0 with the burn plan's impulses, by
    # superposition (x_j = Phi(t_j, 0) x0 + sum over b < j of Phi(t_j, t_b) Gamma_b u_b)
    sc = default_scenario()
    chief = chief_elements(sc.chief)
    t = bp.t_s
    x = np.einsum("jab,b->ja", stm_j2(chief, 0.0, t), np.asarray(sc.x0_roe_m))
    gam = control_matrix(chief, t[:-1])
    for b in bp.nodes:
        later = np.arange(b + 1, t.size)
        x[later] += np.einsum("jab,b->ja", stm_j2(chief, t[b], t[later]),
                              gam[b] @ bp.dv_rtn_mps[b])
    np.testing.assert_allclose(bp.roe_m, x, atol=STATE_TOL_M)
    nodes = traj.waypoint_nodes
    want = np.array([roe for _, roe in traj.waypoint_pairs])
    assert bp.retargeted
    np.testing.assert_allclose(x[nodes], want, atol=STATE_TOL_M)
    assert bp.passed and bp.problem() is None
    assert {c.name.split(",")[0] for c in bp.verification.checks} >= {
        "dynamics residual [m]", "waypoint residual [m]", "passive safety"}


@pytest.fixture(scope="module")
def fragile() -> Trajectory:
    """A converged heuristic solve of a sampled circumnavigation (scenario 27 of seed 3,
    plan seed 27) whose 50 impulses below 1e-4 m/s cannot simply be removed."""
    from intentguide.scenario.sampling import sample_scenario
    from intentguide.schemas import Scenario

    return _heuristic_solve(Scenario.model_validate(sample_scenario(3, 27)), 27)


def test_removal_alone_would_fail_here(fragile):
    """Why the retargeting follows the solve's states: zeroing the small impulses and
    meeting the waypoints by the smallest correction leaves c > 0 on the fine grid, the
    retargeting keeps it."""
    from intentguide.scp import burns

    assert burns.burn_plan(fragile, MIB_MPS).passed
    traj = fragile

    calls = []
    real = burns._retargets

    def first_only(*args, **kwargs):
        for cand in real(*args, **kwargs):
            calls.append(1)
            yield cand
            return

    burns._retargets = first_only
    try:
        bp = burns.burn_plan(traj, MIB_MPS)
    finally:
        burns._retargets = real
    assert calls and not bp.passed
    assert "passive safety" in bp.problem()


def test_zero_keeps_every_impulse_and_a_large_one_is_refused(traj):
    keep_all = burn_plan(traj, 0.0)
    assert keep_all.removed == 0 and keep_all.verification is None
    np.testing.assert_array_equal(keep_all.dv_rtn_mps, traj.dv_rtn_mps)
    big = burn_plan(traj, 1e-3)  # removes real manoeuvres: the plan no longer holds
    assert big.removed > 0 and not big.passed
    assert big.problem().startswith(f"with the {big.removed} impulses below the minimum "
                                    "impulse 0.001 m/s removed the trajectory fails")


def _write(tmp_path: Path, traj: Trajectory, name: str = "t.json") -> Path:
    p = tmp_path / name
    p.write_text(json.dumps(traj.to_json()))
    return p


def _run(*args) -> object:
    return CliRunner().invoke(app, [str(a) for a in args], catch_exceptions=False)


def test_every_count_and_the_burn_table_use_the_burn_plan(traj, tmp_path):
    mag = np.linalg.norm(traj.dv_rtn_mps, axis=1)
    assert with_burn_plan(traj)[0].records["burn_plan"]["n_burns"] == int(np.sum(mag >= 1e-6))
    rec, bp = with_burn_plan(traj, MIB_MPS)  # recorded: the exports' and counts' default
    assert np.array_equal(rec.dv_rtn_mps, traj.dv_rtn_mps)   # the solve stays as solved
    assert rec.records["burn_plan"]["n_burns"] == bp.nodes.size
    f = _write(tmp_path, rec)
    n = int(bp.nodes.size)
    res = _run("export", f, "--format", "burns-csv", "--out", tmp_path / "b.csv")
    assert res.exit_code == 0, res.stderr
    rows = list(csv.DictReader((tmp_path / "b.csv").open()))
    assert [int(r["node"]) for r in rows] == list(bp.nodes)
    t_first = float(bp.t_s[bp.nodes[0]])  # UTC = the epoch + t (no leap second in between)
    when = datetime(2026, 12, 15, 12) + timedelta(seconds=t_first)
    assert rows[0]["epoch_utc"] == when.strftime("%Y-%m-%dT%H:%M:%S.%fZ")
    assert float(rows[0]["t_s"]) == t_first
    np.testing.assert_allclose([[float(r[k]) for k in ("dv_r_mps", "dv_t_mps", "dv_n_mps")]
                                for r in rows], bp.dv_rtn_mps[bp.nodes], rtol=1e-15)
    np.testing.assert_allclose([float(r["dv_mps"]) for r in rows],
                               np.linalg.norm(bp.dv_rtn_mps[bp.nodes], axis=1), rtol=1e-15)
    # the same count in the safety report and the metrics
    rep = trajectory_safety(rec, mc=0, truth=False)
    assert rep.n_burns == n and rep.burn_min_mps == 1e-4
    assert rep.burn_plan is not None
    assert rep.burn_plan["n_burns"] == n and rep.burn_plan["passed"]
    got = json.loads(_run("metrics", f, "--json").stdout)
    assert (got["burns"], got["min_impulse_mps"]) == (n, 1e-4)


@pytest.mark.slow
def test_opm_maneuvers_and_oem_segments_are_the_burn_plans(traj, tmp_path):
    rec, bp = with_burn_plan(traj, MIB_MPS)
    f = _write(tmp_path, rec)
    n = int(bp.nodes.size)
    res = _run("export", f, "--format", "opm", "--out", tmp_path / "m.opm",
               "--samples-per-step", 1)
    assert res.exit_code == 0, res.stderr
    opm = (tmp_path / "m.opm").read_text()
    assert opm.count("MAN_EPOCH_IGNITION") == n
    assert f"COMMENT burns: {n} (minimum impulse 0.0001 m/s: {bp.removed} smaller" in opm
    dv1 = [float(ln.split("=")[1].split()[0]) * 1e3 for ln in opm.splitlines()
           if ln.startswith("MAN_DV_1")]
    np.testing.assert_allclose(dv1, bp.dv_rtn_mps[bp.nodes, 0], rtol=0, atol=1e-12)
    res = _run("export", f, "--format", "oem", "--out", tmp_path / "d.oem",
               "--samples-per-step", 1)
    assert res.exit_code == 0, res.stderr
    later = int(np.sum(bp.t_s[bp.nodes] > 0))  # a burn at t = 0 opens the first segment
    assert (tmp_path / "d.oem").read_text().count("META_START") == later + 1


def test_the_setting_recorded_by_solve_is_the_exports_default(traj, tmp_path):
    rec, bp = with_burn_plan(traj, MIB_MPS)
    f = _write(tmp_path, rec)
    res = _run("export", f, "--format", "burns-csv", "--out", tmp_path / "b.csv")
    assert res.exit_code == 0, res.stderr
    assert len(list(csv.DictReader((tmp_path / "b.csv").open()))) == bp.nodes.size
    fine = burn_plan(traj).nodes.size  # the default, 1e-6 m/s
    assert fine > bp.nodes.size
    res = _run("export", f, "--format", "burns-csv", "--out", tmp_path / "c.csv",
               "--min-impulse-mps", "1e-6")
    assert len(list(csv.DictReader((tmp_path / "c.csv").open()))) == fine


def test_a_burn_plan_that_fails_is_refused_unless_asked(traj, tmp_path):
    f = _write(tmp_path, traj)
    out = tmp_path / "b.csv"
    res = _run("export", f, "--format", "burns-csv", "--out", out, "--min-impulse-mps", "1e-3")
    assert res.exit_code == 3 and not out.exists()
    assert res.stderr.count("\n") == 1
    assert res.stderr.startswith("error: min_impulse_mps: with the ")
    res = _run("export", f, "--format", "burns-csv", "--out", out, "--min-impulse-mps", "1e-3",
               "--allow-unverified")
    assert res.exit_code == 0
    assert out.read_text().startswith("# WARNING: NOT A VALID PLAN: with the ")


@pytest.mark.parametrize("value", ["0.5", "-1e-5", "nan"])
def test_bad_minimum_impulse_is_one_line(traj, tmp_path, value):
    f = _write(tmp_path, traj)
    for verb in (["export", f, "--format", "csv", "--out", tmp_path / "x.csv"],
                 ["metrics", f]):
        res = _run(*verb, f"--min-impulse-mps={value}")
        assert res.exit_code == 2 and res.stderr.count("\n") == 1
        assert res.stderr.startswith("error: --min-impulse-mps: must be a number of m/s in "
                                     "[0, 0.001]")
    assert not (tmp_path / "x.csv").exists()


@pytest.mark.slow
def test_default_burn_plans_of_sampled_cases_reverify():
    """The default minimum impulse removes only what does not matter: every converged
    heuristic solve of 20 scenarios of the paper's distribution (seed 2027) at 3 orbits of
    drift, waypoints free in their domains, keeps a valid burn plan (measured: 20 of 20;
    at 1e-4 m/s, 13 of 20, docs/CONCEPTS.md)."""
    from intentguide.scenario.sampling import sample_scenario
    from intentguide.scp.solver import operator_settings

    cfg = operator_settings("separation", "all", False)
    solved = 0
    for i in range(20):
        sc = sample_scenario(2027, i).model_copy(update={"drift_orbits": 3.0})
        rng = np.random.default_rng([2027, i])
        plan = heuristic_plan(sc, rng)
        sol = measure(solve(sc, heuristic_waypoints(sc, plan, rng), plan, cfg))
        if sol.status != "converged":
            continue
        solved += 1
        bp = burn_plan(sol.trajectory())
        assert bp.retargeted and bp.passed, (i, bp.summary())
    assert solved >= 15
