"""Verification and the safety report of an in-memory solution (`verify_solution`,
`solution_safety`) are those of its trajectory file (`verify_trajectory`,
`trajectory_safety`, through real JSON text), and they catch a tampered solution."""

from __future__ import annotations

import json
from dataclasses import replace

import numpy as np
import pytest

from intentguide.metrics.trajectory import measure
from intentguide.safety.report import report_json
from intentguide.schemas import Waypoints, default_scenario
from intentguide.scp.api import solve
from intentguide.scp.certify import solution_safety, trajectory_safety
from intentguide.scp.verify import verify_solution, verify_trajectory

MC, SEED = 100, 3


@pytest.fixture(scope="module")
def measured():
    wp = Waypoints.model_validate({"dt_s": 900.0, "waypoints": [
        {"behavior": "drift_minus_v", "domain": "a", "roe_m": [0, 0, 0, 50, 0, 50], "steps": 20},
        {"behavior": "station_keeping", "domain": "a", "roe_m": [0, 1, 0, 50, 0, 50],
         "steps": 20},
        {"behavior": "drift_plus_v", "domain": "b", "roe_m": [0, 180, 0, 50, 0, 50],
         "steps": 20}]})
    ms = measure(solve(default_scenario(), wp))
    assert ms.status == "converged"
    return ms


def _file(ms):
    return json.loads(json.dumps(ms.to_json(), allow_nan=False))


def test_verify_solution_is_the_file_verification(measured):
    typed = verify_solution(measured.solution, mc=MC, seed=SEED,
                            fuel_mps=measured.metrics["fuel_mps"])
    filed = verify_trajectory(_file(measured), mc=MC, seed=SEED)
    assert typed.passed and typed.to_dict() == filed.to_dict()
    names = [c.name for c in typed.checks]
    assert "waypoint residual [m]" in names and "fuel recomputed (relative)" in names
    assert any(n.startswith("Monte Carlo") for n in names)
    # without a stored metric there is no fuel check, as for a file without metrics
    bare = verify_solution(measured.solution, truth=False)
    assert "fuel recomputed (relative)" not in [c.name for c in bare.checks]


def test_solution_safety_is_the_file_safety_report(measured):
    def strip(rep):
        return {k: v for k, v in report_json(rep).items() if k != "timing_s"}

    typed = solution_safety(measured.solution, mc=MC, seed=SEED)
    filed = trajectory_safety(_file(measured), mc=MC, seed=SEED)
    assert strip(typed) == strip(filed)
    assert solution_safety(measured.solution, mc=0, drift_orbits=2.0)["drift_orbits"] == 2.0


def test_verify_solution_catches_a_tampered_solution(measured):
    sol = measured.solution
    x = sol.result.x.copy()
    x[7, 1] += 0.5                                   # 0.5 m off the dynamics at node 7
    bad = replace(sol, result=replace(sol.result, x=x))
    rep = verify_solution(bad, truth=False, fuel_mps=measured.metrics["fuel_mps"])
    failed = {c.name for c in rep.checks if not c.passed}
    assert not rep.passed and "dynamics residual [m]" in failed
    wrong_fuel = verify_solution(sol, truth=False,
                                 fuel_mps=measured.metrics["fuel_mps"] * (1 + 1e-6))
    assert [c.name for c in wrong_fuel.checks if not c.passed] == ["fuel recomputed (relative)"]
    assert np.array_equal(sol.result.x, measured.roe_m)   # the original is untouched
