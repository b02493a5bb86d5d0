"""A small end-to-end evaluation runs, resumes, and its tables agree with its per-case file."""

import json

import pyarrow.parquet as pq
import pytest

from intentguide.eval.e2e import PIPELINES, ROWS, _col, evaluate_e2e, summarize


@pytest.fixture(scope="module")
def run(tmp_path_factory):
    out = tmp_path_factory.mktemp("e2e")
    res = evaluate_e2e(3, seed=8, out=out, shard_size=2)
    return out, res


def test_tables_match_per_case_file(run):
    out, res = run
    table = pq.read_table(out / "per_case.parquet")
    assert table.num_rows == 3
    again = summarize(table)
    stored = json.loads((out / "e2e_eval.json").read_text())["rows"]
    assert json.loads(json.dumps(again)) == stored
    md = (out / "e2e_eval.md").read_text()
    assert "Intent-trajectory dual-metric win" in md
    assert (out / "e2e_wins.png").stat().st_size > 1000


def test_cases_are_consistent(run):
    out, _ = run
    d = pq.read_table(out / "per_case.parquet").to_pydict()
    for i in range(3):
        # the neural reasoner's answers are admissible by construction
        assert d[_col("neural/neural", "feasible")][i] is True
        # the same decision goes to both waypointers
        assert d[_col("neural/neural", "b_seq")][i] == d[_col("neural/heuristic", "b_seq")][i]
        for r in ROWS:
            if d[_col(r, "status")][i] != "converged":
                assert not d[_col(r, "it_top1")][i] and not d[_col(r, "it_top2")][i]
    for r in PIPELINES:
        assert all(m in (0, 1, 2) for m in d[_col(r, "match")])


def test_rerun_resumes_and_gives_the_same_result(run):
    out, res = run
    again = evaluate_e2e(3, seed=8, out=out, shard_size=2)
    assert again["meta"]["content_hash"] == res["meta"]["content_hash"]
