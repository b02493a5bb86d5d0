"""The one case runner: outcomes, metrics recomputed from the written trajectory, recorded
errors, and the error-rate guard that makes a broken run fail loudly."""

from __future__ import annotations

import numpy as np
import pytest

import intentguide.data.case as case_mod
from intentguide.data import DatagenConfig, generate_dataset
from intentguide.data.case import (
    DIAGNOSIS_MAX_CHARS,
    UNEXPECTED_ERRORS_KEY,
    ErrorRateGuard,
    solve_case,
)
from intentguide.errors import InputError
from intentguide.metrics import metrics_from_trajectory
from intentguide.metrics.trajectory import solution_trajectory
from intentguide.scenario.heuristics import heuristic_plan, heuristic_waypoints
from intentguide.scenario.sampling import sample_scenario
from intentguide.scp.solver import SCPSettings

SETTINGS = SCPSettings(max_iterations=15)


def _case(i: int = 0):
    sc = sample_scenario(5, i)
    rng = np.random.default_rng(i)
    plan = heuristic_plan(sc, rng)
    return sc, plan, heuristic_waypoints(sc, plan, rng)


def test_a_solved_case_carries_its_solution_and_metrics():
    sc, plan, wps = _case()
    res = solve_case(sc, plan, lambda _s, _p: wps, SETTINGS)
    assert not res.raised and not res.unexpected and res.waypoints is wps
    assert res.status == res.solution.status and res.iterations == res.solution.result.iterations
    # the metrics equal those recomputed from the trajectory file alone
    again = metrics_from_trajectory(solution_trajectory(res.solution))
    assert res.metrics == pytest.approx(again, rel=1e-12, abs=1e-12)


def test_outcome_errors_and_bugs_are_recorded_apart():
    sc, plan, _ = _case()

    def refuses(_s, _p):
        raise InputError("plan.b_seq", "cannot serve this plan")

    def broken(_s, _p):
        raise TypeError("x" * 2000)

    a = solve_case(sc, plan, refuses)
    assert a.status == "solver_error" and a.raised and not a.unexpected
    assert a.diagnosis == "exception: InputError: plan.b_seq: cannot serve this plan"
    b = solve_case(sc, plan, broken)
    assert b.status == "solver_error" and b.unexpected and b.metrics is None
    assert b.diagnosis.startswith("exception: TypeError: xxx")
    assert len(b.diagnosis) == DIAGNOSIS_MAX_CHARS


def test_error_rate_guard():
    g = ErrorRateGuard("test")
    rows = [{"i": k, UNEXPECTED_ERRORS_KEY: int(k == 3)} for k in range(100)]
    g.add(rows)  # 1 of 100: a rare bug is recorded, the run goes on
    assert all(UNEXPECTED_ERRORS_KEY not in r for r in rows) and g.errors == 1
    g.add([{UNEXPECTED_ERRORS_KEY: 1}])  # 2 of 101: at the 2 % rate
    with pytest.raises(RuntimeError, match="3 of 102 cases raised an unexpected exception"):
        g.add([{UNEXPECTED_ERRORS_KEY: 1}])
    with pytest.raises(RuntimeError):
        ErrorRateGuard("t").add([{UNEXPECTED_ERRORS_KEY: 1} for _ in range(2)])


def test_a_run_whose_solves_raise_fails_loudly(tmp_path, monkeypatch):
    def bug(*args, **kwargs):
        raise TypeError("a bug in the solver")

    monkeypatch.setattr(case_mod, "solve", bug)
    with pytest.raises(RuntimeError, match="unexpected exception"):
        generate_dataset(tmp_path / "ds", DatagenConfig(count=3, seed=1, shard_size=3))
