"""The win and match computations of the end-to-end table on hand-made cases: the strict
and the tolerance readings, the comparison set, the exhaustive grid, the summary."""

import math

import pyarrow as pa
import pytest

from intentguide.eval.e2e import (
    _FIELDS,
    _POOL_FIELDS,
    GRID_TF_VALUES,
    ROWS,
    SEARCH_K,
    SPEC,
    _col,
    _reason_flags,
    comparison_set,
    grid_answers,
    intent_wins,
    markdown,
    match_count,
    reason_wins,
    summarize,
    wilson,
    wins_strict,
)
from intentguide.learning.reasoning.propose import admissible_answers
from intentguide.metrics.ranking import wins_metric
from intentguide.scenario.sampling import sample_scenario


def cand(fuel, time, obs, safety, status="converged"):
    return {"status": status, "metrics": {"fuel_mps": fuel, "time_s": time,
                                          "observation": obs, "safety_margin_m": safety,
                                          "observation_steps": 3 if obs else 0}}


def test_match_count():
    intent = ["fuel", "safety_margin", "time", "observation"]
    assert match_count(["fuel", "safety_margin"], intent) == 2
    assert match_count(["safety_margin", "fuel"], intent) == 2   # order does not matter
    assert match_count(["fuel", "time"], intent) == 1
    assert match_count(["observation"], intent) == 0
    assert match_count([], intent) == 0


CHOSEN = cand(0.10, 36000, -20.0, 30.0)
ALTS = [cand(0.115, 36000, -25.0, 10.0),           # fuel worse by 0.015 > tol 0.01
        cand(0.105, 45000, -40.0, 20.0),           # fuel worse by 0.005: within tolerance
        cand(0.01, 900, 0.0, 99.0, "infeasible")]  # failed: counts as beaten


@pytest.mark.parametrize(("metric", "strict", "tolerance"), [
    ("fuel", True, False),          # strictly lower fuel than both, but 0.005 < tol 0.01
    ("time", False, False),         # 36000 vs 36000: a tie, in both readings
    ("observation", True, True),    # -20 > -25 > -40 (by 5 and 20 > tol 1)
    ("safety_margin", True, True),  # 30 vs 10 and 20 (by 10 > tol 5)
])
def test_strict_and_tolerance_readings(metric, strict, tolerance):
    assert wins_strict(CHOSEN, ALTS, metric) is strict
    assert wins_metric(CHOSEN, ALTS, metric) is tolerance


def test_strict_reading_edge_cases():
    assert not wins_strict(cand(0.1, 900, 0.0, 1.0, "max_iterations"), ALTS, "fuel")
    assert wins_strict(CHOSEN, [], "fuel")                  # nothing converged to beat
    assert wins_strict(CHOSEN, [ALTS[2]], "time")           # only a failed alternative
    # a margin of 1e-9 is a strict win, no win in the tolerance reading
    assert wins_strict(cand(0.1, 900, -1.0, 20.0 + 1e-9), [cand(0.1, 900, -1.0, 20.0)],
                       "safety_margin")
    assert not wins_metric(cand(0.1, 900, -1.0, 20.0 + 1e-9), [cand(0.1, 900, -1.0, 20.0)],
                           "safety_margin")
    # the paper's R_o: a plan that never observes (R_o = 0) beats every observing plan
    assert wins_strict(cand(0.1, 900, 0.0, 20.0), [CHOSEN], "observation")


def test_reason_and_intent_wins_in_both_readings():
    named = ["fuel", "safety_margin"]
    assert reason_wins(CHOSEN, ALTS, named, "strict") == (True, True)
    assert reason_wins(CHOSEN, ALTS, named, "tolerance") == (False, True)
    assert reason_wins(CHOSEN, ALTS[:1] + ALTS[2:], named, "tolerance") == (True, True)
    assert reason_wins(CHOSEN, ALTS, [], "strict") == (None, None)
    assert reason_wins(CHOSEN, ALTS, ["time"], "strict") == (False, None)
    intent = ["fuel", "observation", "time", "safety_margin"]
    assert intent_wins(CHOSEN, ALTS, intent, "strict") == (True, True)
    assert intent_wins(CHOSEN, ALTS, intent, "tolerance") == (False, True)
    assert intent_wins(None, ALTS, intent, "strict") == (False, False)


def test_comparison_set_is_the_first_three_others():
    pool = [(("a",), 10), (("b",), 20), (("a",), 30), (("c",), 40)]
    assert comparison_set(pool, pool[1]) == [pool[0], pool[2], pool[3]]
    assert comparison_set(pool, (("z",), 5)) == pool[:3]   # a choice outside the pool


def test_grid_answers_spread_over_each_sequence():
    sc = sample_scenario(8, 0)
    grid = grid_answers(sc)
    answers = {(tuple(a.spec.b_seq), a.n_steps) for a in admissible_answers(sc)}
    assert set(grid) <= answers and len(set(grid)) == len(grid)
    for seq in {s for s, _ in answers}:
        ns = sorted(n for s, n in answers if s == seq)
        got = sorted(n for s, n in grid if s == seq)
        assert got[0] == ns[0] and got[-1] == ns[-1]          # both ends of the range
        assert len(got) == min(GRID_TF_VALUES, len(ns))


def test_search_k_is_the_shipped_default():
    from intentguide.limits import DEFAULT_SEARCH
    assert SEARCH_K == DEFAULT_SEARCH


def test_wilson_interval():
    lo, hi = wilson(90, 500)
    assert lo < 18.0 < hi and hi - lo == pytest.approx(6.8, abs=0.3)   # about +-3.4 points
    assert wilson(0, 10)[0] == pytest.approx(0.0, abs=1e-9)
    assert all(math.isnan(v) for v in wilson(0, 0))


def test_reason_flags():
    assert _reason_flags(True, True) == (True, False)
    assert _reason_flags(True, False) == (False, True)
    assert _reason_flags(False, False) == (False, False)
    assert _reason_flags(True, None) == (False, True)


def _row(i, **over):
    row = {"index": i, "mission": "flyby", "intent": ["fuel", "time", "observation",
                                                      "safety_margin"]}
    row.update({n: [] for n, _ in _POOL_FIELDS})
    defaults = {"b_seq": ["drift_minus_v"], "tf_s": 9000.0, "feasible": True,
                "status": "converged", "fuel_mps": 0.1, "time_s": 9000.0, "observation": 0.0,
                "observation_steps": 0, "safety_margin_m": 20.0, "reason": "", "named": [],
                "match": 0, "evaluated": 1, "operator_differs": False}
    for r in ROWS:
        for n, _ in _FIELDS:
            row[_col(r, n)] = defaults.get(n, False if n.startswith("it_") else None)
    row.update(over)
    return row


def test_summary_is_consistent_with_the_per_case_table():
    r = "neural/neural"
    rows = [_row(0, **{_col(r, "it_top1"): True, _col(r, "it_top2"): True,
                       _col(r, "it_top1_tol"): True,
                       _col(r, "named"): ["fuel", "time"], _col(r, "match"): 2,
                       _col(r, "rt_top1"): True, _col(r, "rt_top2"): False,
                       _col(r, "rt_top1_tol"): False, _col(r, "rt_top2_tol"): False}),
            _row(1, **{_col(r, "it_top1"): True, _col(r, "status"): "infeasible",
                       _col(r, "named"): ["fuel"], _col(r, "match"): 1,
                       _col(r, "rt_top1"): True, _col(r, "rt_top1_tol"): True}),
            _row(2, **{_col(r, "feasible"): False, _col(r, "status"): "infeasible_plan"}),
            _row(3, **{_col(r, "it_top2_tol"): True})]
    table = pa.Table.from_pylist(rows, schema=SPEC.schema)
    s = summarize(table, "strict")[r]
    assert s["scp_success"]["pct"] == 50.0
    assert s["feasibility"]["pct"] == 75.0
    assert s["it_dual"]["k"] == 1 and s["it_single"]["k"] == 1
    assert s["it_top"]["k"] == 2 and s["it_top1"]["k"] == 2
    assert (s["match_2"]["k"], s["match_1"]["k"], s["match_0"]["k"]) == (1, 1, 2)
    # reason-trajectory only over cases whose reason names a metric (0 and 1)
    assert s["rt_dual"]["n"] == 2 and s["rt_dual"]["k"] == 0 and s["rt_single"]["k"] == 2
    t = summarize(table, "tolerance")[r]
    assert t["it_dual"]["k"] == 0 and t["it_single"]["k"] == 2 and t["it_top1"]["k"] == 1
    assert t["rt_single"]["k"] == 1 and t["rt_dual"]["k"] == 0
    assert t["scp_success"] == s["scp_success"]      # the choice is the same in both
    assert summarize(table)["heuristic/heuristic"]["rt_dual"] is None
    with pytest.raises(Exception, match="reading"):
        summarize(table, "lenient")
    md = markdown({"strict": summarize(table, "strict"),
                   "tolerance": summarize(table, "tolerance")},
                  {"cases": 4, "seed": 8, "version": "x"})
    assert "Strict reading" in md and "Tolerance reading" in md and "fuel [m/s] 0.01" in md
    assert all(f"| {row} |" in md for row in ROWS)
