"""A small end-to-end evaluation runs, resumes, its tables agree with its per-case file,
each row's choice follows its pool definition, and the neural-waypointer rows' wins
recompute from the reference pool's outcomes stored beside them."""

import json
import shutil

import pyarrow.parquet as pq
import pytest

from intentguide.decision.select import scored, strict_best
from intentguide.errors import InputError
from intentguide.eval.e2e import (
    PIPELINES,
    READINGS,
    REFERENCES,
    ROWS,
    SEARCH_K,
    SEARCHES,
    _col,
    evaluate_e2e,
    intent_wins,
    summarize,
)

CASES = 2
METRIC_COLS = ("fuel_mps", "time_s", "observation", "safety_margin_m")


@pytest.fixture(scope="module")
def run(tmp_path_factory):
    out = tmp_path_factory.mktemp("e2e")
    res = evaluate_e2e(CASES, seed=8, out=out, shard_size=1)
    d = pq.read_table(out / "per_case.parquet").to_pydict()
    return out, res, d


def _chosen(d, r, i):
    return {"status": d[_col(r, "status")][i],
            "metrics": {k: d[_col(r, k)][i] for k in METRIC_COLS}}


def _pool(d, i):
    return [{"status": d["pool_status"][i][j],
             "metrics": {k: d[f"pool_{k}"][i][j] for k in METRIC_COLS}}
            for j in range(len(d["pool_status"][i]))]


def _key(d, r, i):
    return tuple(d[_col(r, "b_seq")][i]), d[_col(r, "tf_s")][i]


def _pool_keys(d, i):
    return list(zip(map(tuple, d["pool_b_seq"][i]), d["pool_tf_s"][i], strict=True))


def test_tables_match_per_case_file(run):
    out, res, d = run
    table = pq.read_table(out / "per_case.parquet")
    assert table.num_rows == CASES
    stored = json.loads((out / "e2e_eval.json").read_text())["rows"]
    assert json.loads(json.dumps({rd: summarize(table, rd) for rd in READINGS})) == stored
    md = (out / "e2e_eval.md").read_text()
    assert "Strict reading" in md and "Tolerance reading" in md
    assert (out / "e2e_wins.png").stat().st_size > 1000


def test_each_row_follows_its_pool_definition(run):
    _, _, d = run
    for i in range(CASES):
        intent = d["intent"][i]
        pool, keys = _pool(d, i), _pool_keys(d, i)
        assert len(pool) == 4
        # oracle: the strict best of the pool (paper R_o); random: a pool member
        assert _key(d, "oracle/neural", i) == keys[strict_best(scored(pool), intent, "paper")]
        assert _key(d, "random/neural", i) in keys
        assert d[_col("oracle/neural", "evaluated")][i] == 4
        # searches evaluate at most K proposals; exhaustive: the grid plus the pool
        for r in SEARCHES:
            assert 1 <= d[_col(r, "evaluated")][i] <= SEARCH_K
        assert d[_col("exhaustive/neural", "evaluated")][i] >= 4
        # supersets choose at least as well (lexicographically, strict, paper R_o):
        # exhaustive >= oracle; each search >= its own K = 1 plan (its rank 0)
        for big, small in (("exhaustive/neural", "oracle/neural"),
                           ("neural+search/neural", "neural/neural"),
                           ("heuristic+search/neural", "heuristic/neural")):
            a, b = _chosen(d, big, i), _chosen(d, small, i)
            if b["status"] == "converged":
                assert a["status"] == "converged"
                assert strict_best(scored([a, b]), intent, "paper") == 0, (big, small, i)
        # the same decision goes to both waypointers
        assert d[_col("neural/neural", "b_seq")][i] == d[_col("neural/heuristic", "b_seq")][i]
        assert d[_col("neural/neural", "feasible")][i] is True


def test_wins_recompute_from_the_pool(run):
    _, _, d = run
    for i in range(CASES):
        intent, pool, keys = d["intent"][i], _pool(d, i), _pool_keys(d, i)
        for r in ("heuristic/neural", "neural/neural", *SEARCHES, *REFERENCES):
            k = _key(d, r, i)
            alts = [c for c, kk in zip(pool, keys, strict=True) if kk != k][:3]
            ch = _chosen(d, r, i) if d[_col(r, "feasible")][i] else None
            for reading, sfx in (("strict", ""), ("tolerance", "_tol")):
                got = (d[_col(r, f"it_top1{sfx}")][i], d[_col(r, f"it_top2{sfx}")][i])
                assert got == intent_wins(ch, alts, intent, reading), (r, i, reading)
        for r in ROWS:
            if d[_col(r, "status")][i] != "converged":
                assert not d[_col(r, "it_top1")][i] and not d[_col(r, "it_top2")][i]
            # a tolerance win is a strict win
            for n in ("it_top1", "it_top2"):
                assert not d[_col(r, f"{n}_tol")][i] or d[_col(r, n)][i]
    for r in PIPELINES:
        assert all(m in (0, 1, 2) for m in d[_col(r, "match")])


def test_rerun_resumes_and_gives_the_same_result(run):
    out, res, _ = run
    again = evaluate_e2e(CASES, seed=8, out=out, shard_size=1)
    assert again["meta"]["content_hash"] == res["meta"]["content_hash"]


def test_partial_tabulates_the_finished_shards_without_running(run):
    out, res, _ = run
    part = evaluate_e2e(CASES, seed=8, out=out, shard_size=1, partial=True)
    assert part["rows"] == res["rows"] and part["meta"]["partial"] is True
    assert part["meta"]["indices"] == f"0-{CASES - 1}"
    assert "finished shards of an unfinished" in (out / "e2e_eval.md").read_text()
    with pytest.raises(InputError, match="different config"):
        evaluate_e2e(CASES + 1, seed=8, out=out, shard_size=1, partial=True)


def test_a_retrained_model_in_the_same_directory_is_not_resumed(run, monkeypatch, tmp_path):
    """The run's config holds the models' content hashes, not only their directories."""
    from intentguide.eval import e2e
    from intentguide.learning.reasoning.model import reasoner_sha256, shipped_model_dir

    out, res, _ = run
    cfg = json.loads((out / "cases" / "manifest.json").read_text())["config"]
    assert cfg["model_sha256"] == e2e.models_sha256({})
    copy = tmp_path / "reasoner"
    shutil.copytree(shipped_model_dir(), copy)
    assert reasoner_sha256(copy) == cfg["model_sha256"]["reasoner"]
    (copy / "model_card.json").write_text((copy / "model_card.json").read_text() + " ")
    assert reasoner_sha256(copy) != cfg["model_sha256"]["reasoner"]
    retrained = {**cfg["model_sha256"], "reasoner": reasoner_sha256(copy)}
    monkeypatch.setattr(e2e, "models_sha256", lambda dirs: retrained)
    with pytest.raises(InputError, match="different config"):
        evaluate_e2e(CASES, seed=8, out=out, shard_size=1, partial=True)


def test_region_waypoints_are_a_different_run_of_the_same_rows(run):
    """--waypoint-regions learned: the paper's safety row with the waypoints free to move
    inside their domain boxes; recorded in the config, so it never resumes a pinned run,
    and a bad value is refused naming the field."""
    from intentguide.eval.e2e import evaluate_case, settings_for

    out, _, d = run
    s = settings_for("learned")
    assert (s.safety_model, s.waypoint_regions) == ("paper", "learned")
    assert settings_for("none").waypoint_regions == "none"
    with pytest.raises(InputError, match="waypoint_regions"):
        settings_for("all")
    with pytest.raises(InputError, match="different config"):
        evaluate_e2e(CASES, seed=8, out=out, shard_size=1, partial=True,
                     waypoint_regions="learned")
    row = evaluate_case(8, 0, {}, regions="learned")
    # the same inputs and pool; the exhaustive row solved with moved waypoints uses no
    # more fuel for the same candidate than pinned where both converge
    assert row["pool_b_seq"] == d["pool_b_seq"][0]
    for r in ("exhaustive/neural", "neural+search/neural"):
        assert _col(r, "status") in row
    pinned = dict(zip(map(tuple, d["pool_b_seq"][0]), d["pool_fuel_mps"][0], strict=True))
    moved = dict(zip(map(tuple, row["pool_b_seq"]), row["pool_fuel_mps"], strict=True))
    both = [k for k in pinned if pinned[k] is not None and moved[k] is not None]
    assert both and all(moved[k] <= pinned[k] * (1 + 1e-6) for k in both)
