"""The win and match computations of the end-to-end table on hand-made cases."""

import math

import pyarrow as pa
import pytest

from intentguide.eval.e2e import (
    ROWS,
    SPEC,
    _col,
    _reason_flags,
    match_count,
    reason_wins,
    summarize,
    wilson,
)


def cand(fuel, time, obs, safety, status="converged"):
    return {"status": status, "metrics": {"fuel_mps": fuel, "time_s": time,
                                          "observation": obs, "safety_margin_m": safety}}


def test_match_count():
    intent = ["fuel", "safety_margin", "time", "observation"]
    assert match_count(["fuel", "safety_margin"], intent) == 2
    assert match_count(["safety_margin", "fuel"], intent) == 2   # order does not matter
    assert match_count(["fuel", "time"], intent) == 1
    assert match_count(["observation"], intent) == 0
    assert match_count([], intent) == 0


def test_reason_wins_with_ties_and_failures():
    chosen = cand(0.10, 36000, -20.0, 30.0)
    alts = [cand(0.115, 36000, -25.0, 10.0),           # fuel worse by 0.015 > tol 0.01
            cand(0.105, 45000, -40.0, 20.0),           # fuel within tolerance: a tie
            cand(0.01, 900, 0.0, 99.0, "infeasible")]  # failed: counts as beaten
    assert reason_wins(chosen, alts, ["fuel", "safety_margin"]) == (False, True)
    assert reason_wins(chosen, alts[:1] + alts[2:], ["fuel", "safety_margin"]) == (True, True)
    assert reason_wins(chosen, alts, []) == (None, None)
    assert reason_wins(chosen, alts, ["time"]) == (False, None)   # 36000 vs 36000 tie
    failed = cand(0.0, 0.0, 0.0, 0.0, "max_iterations")
    assert reason_wins(failed, alts, ["fuel", "time"]) == (False, False)


def test_reason_flags():
    assert _reason_flags(True, True) == (True, False)
    assert _reason_flags(True, False) == (False, True)
    assert _reason_flags(False, False) == (False, False)
    assert _reason_flags(True, None) == (False, True)


def test_wilson_interval():
    lo, hi = wilson(90, 500)
    assert lo < 18.0 < hi and hi - lo == pytest.approx(6.8, abs=0.3)   # about +-3.4 points
    assert wilson(0, 10)[0] == pytest.approx(0.0, abs=1e-9)
    assert all(math.isnan(v) for v in wilson(0, 0))


def _row(i, **over):
    row = {"index": i, "mission": "flyby", "intent": ["fuel", "time", "observation",
                                                      "safety_margin"]}
    for r in ROWS:
        row.update({_col(r, "b_seq"): ["drift_minus_v"], _col(r, "tf_s"): 9000.0,
                    _col(r, "feasible"): True, _col(r, "status"): "converged",
                    _col(r, "fuel_mps"): 0.1, _col(r, "time_s"): 9000.0,
                    _col(r, "observation"): 0.0, _col(r, "safety_margin_m"): 20.0,
                    _col(r, "reason"): "", _col(r, "named"): [], _col(r, "match"): 0,
                    _col(r, "rt_top1"): None, _col(r, "rt_top2"): None,
                    _col(r, "it_top1"): False, _col(r, "it_top2"): False})
    row.update(over)
    return row


def test_summary_is_consistent_with_the_per_case_table():
    r = "neural/neural"
    rows = [_row(0, **{_col(r, "it_top1"): True, _col(r, "it_top2"): True,
                       _col(r, "named"): ["fuel", "time"], _col(r, "match"): 2,
                       _col(r, "rt_top1"): True, _col(r, "rt_top2"): False}),
            _row(1, **{_col(r, "it_top1"): True, _col(r, "status"): "infeasible",
                       _col(r, "named"): ["fuel"], _col(r, "match"): 1,
                       _col(r, "rt_top1"): True}),
            _row(2, **{_col(r, "feasible"): False, _col(r, "status"): "infeasible_plan"}),
            _row(3)]
    s = summarize(pa.Table.from_pylist(rows, schema=SPEC.schema))[r]
    assert s["scp_success"]["pct"] == 50.0
    assert s["feasibility"]["pct"] == 75.0
    assert s["it_dual"]["k"] == 1 and s["it_single"]["k"] == 1
    assert (s["match_2"]["k"], s["match_1"]["k"], s["match_0"]["k"]) == (1, 1, 2)
    # reason-trajectory only over cases whose reason names a metric (0 and 1)
    assert s["rt_dual"]["n"] == 2 and s["rt_dual"]["k"] == 0 and s["rt_single"]["k"] == 2
    assert summarize(pa.Table.from_pylist(rows, schema=SPEC.schema))["heuristic/heuristic"][
        "rt_dual"] is None
