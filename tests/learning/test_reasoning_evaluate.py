"""Held-out measures of the reasoner: recall@K of the label among the decision stage's
proposals agrees with an independent recomputation (rank 0 is the greedy answer, so
recall@1 is the exact-decision rate; recall grows with K)."""

from __future__ import annotations

import pytest
from typer.testing import CliRunner

from intentguide.cli import app
from intentguide.data.reasoning import scenario_from_row
from intentguide.learning.reasoning.evaluate import RECALL_K, evaluate_decoder, summarize
from intentguide.learning.reasoning.examples import read_examples
from intentguide.learning.reasoning.propose import propose

pytest.importorskip("torch")


@pytest.fixture(scope="module")
def grid_rows(tmp_path_factory):
    d = tmp_path_factory.mktemp("rgrid") / "g"
    res = CliRunner().invoke(app, ["reasoning-data", "--scenarios", "2", "--seed", "4",
                                   "--waypointer", "heuristic", "--max-iterations", "15",
                                   "--out", str(d)], catch_exceptions=False)
    assert res.exit_code == 0, res.stderr
    rows, _ = read_examples(d)
    return rows[::8]


def test_recall_at_k_is_the_labels_rank_among_the_proposals(grid_rows):
    from intentguide.learning.reasoning.reasoner import NeuralReasoner

    dec = NeuralReasoner().decoder
    rows = grid_rows[::2]                   # 3 or more examples: each ranked among 16
    res = evaluate_decoder(dec, rows, unconstrained=False)
    s = res["summary"]
    assert s["examples"] == len(rows) >= 3
    for r, rec in zip(rows, res["rows"], strict=True):
        sc = scenario_from_row(r, r["intent"])
        keys = [(tuple(p.plan.b_seq), p.plan.tf_s)
                for p in propose(dec, sc, r["intent"], max(RECALL_K)).proposals]
        want = (tuple(r["b_seq"]), r["tf_s"])
        assert rec["label_rank"] == (keys.index(want) if want in keys else None)
        assert (rec["label_rank"] == 0) == rec["exact_decision"]
    recall = [s[f"recall_at_{k}"] for k in RECALL_K]
    assert recall == sorted(recall) and recall[0] == s["exact_match_decision"]
    assert summarize(res["rows"]) == s
