"""The passive-safety horizons the README promises: `plan --scenario default` with the
shipped stages converges and verifies over 3 orbits (the README's example) and over a day
(16 orbits at the ISS-like chief), with a missed burn certified too, and the safety report
says so in its guarantee (its Monte Carlo in the nonlinear truth). The default suite runs
3 orbits with the missed-burn rows; the day (16 orbits, about 40 s alone) is a slow test."""

from __future__ import annotations

import json

import pytest


@pytest.mark.parametrize("orbits,extra", [
    ("3", ("--missed-burn-safe",)),
    pytest.param("16", ("--missed-burn-safe",), marks=pytest.mark.slow)])
def test_default_plan_is_certified_for_the_horizon(cli, tmp_path, orbits, extra):
    out = tmp_path / f"h{orbits}"
    res = cli("plan", "--scenario", "default", "--drift-orbits", orbits, "--out", out,
              "--mc", "40", "--workers", "2", "--no-figures", *extra)
    assert res.exit_code == 0, res.stdout + res.stderr
    traj = json.loads((out / "trajectory.json").read_text())
    safety = json.loads((out / "safety.json").read_text())
    assert traj["status"] == "converged" and traj["verification"]["passed"]
    assert traj["solver"]["drift_orbits"] == float(orbits)
    assert safety["chance_constraint_holds"] and safety["monte_carlo"]["model"] == (
        "nonlinear J2 truth")
    assert safety["worst_after_burn"]["min_range_m"] > 30.0
    assert f"{orbits} orbits of free drift after any burn" in safety["guarantee"]
    assert "guarantee" in res.stdout and "separating-plane model" in safety["guarantee"]
    if extra:
        assert safety["chance_constraint_holds_missed"]
        assert "and if any burn is missed" in safety["guarantee"]
        assert safety["worst_missed_burn"]["min_range_m"] > 30.0
        assert any("any burn missed" in c["name"]
                   for c in traj["verification"]["checks"])
