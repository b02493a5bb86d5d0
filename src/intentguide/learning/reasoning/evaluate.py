"""Held-out evaluation of a reasoning model against the annotator's choices.

On the test split (scenarios never seen in training), for each example:
- constrained answer: exact match of b_seq with the annotator's, |t_f error|, exact
  match of the whole decision, admissibility (`check_answer`, 100 % by construction),
  latency; the reason's metrics (`style.extract_metrics`) against the intent's top two
  (the paper's "intent-reasoning match" 2/2, 1/2, 0/2);
- unconstrained greedy answer: how often it would have been admissible, and why not
  (malformed text or an inadmissible plan); `admissible_unconstrained` asks for the whole
  answer (well-formed, the JSON's reasoning equal to the think text, admissible decision),
  `decision_admissible_unconstrained` only for a parsable JSON with an admissible
  (b_seq, t_f);
- proposals (`propose.propose`, the decision stage's order): recall@K, how often the
  label (b_seq, t_f) is among the model's first K proposals, K in RECALL_K (with grid
  labels: is the grid-best among what `plan --search K` would solve?).
"""

from __future__ import annotations

import statistics
from collections.abc import Callable, Sequence
from typing import Any

from ...data.reasoning import scenario_from_row
from ...errors import InputError
from .decode import Decoder, check_answer
from .style import extract_metrics

EVAL_SAMPLE_SEED = 0
RECALL_K = (1, 2, 4, 8)


def sample_rows(rows: Sequence[dict[str, Any]], limit: int, seed: int = EVAL_SAMPLE_SEED
                ) -> list[dict[str, Any]]:
    """Up to `limit` rows in a seeded random order (spread over the held-out scenarios
    rather than the first few scenarios' 24 intents)."""
    import numpy as np

    order = np.random.default_rng(seed).permutation(len(rows))[:limit]
    return [rows[int(i)] for i in order]


def _pct(values: Sequence[float], q: float) -> float | None:
    if not values:
        return None
    s = sorted(values)
    return s[min(len(s) - 1, int(round(q * (len(s) - 1))))]


def evaluate_decoder(decoder: Decoder, rows: Sequence[dict[str, Any]], *,
                     unconstrained: bool = True, recall: bool = True,
                     progress: Callable[[int, int], None] | None = None) -> dict[str, Any]:
    """{"summary": ..., "rows": [...]} over example rows (module docstring)."""
    from .propose import propose

    out_rows = []
    for k, r in enumerate(rows):
        sc = scenario_from_row(r, r["intent"])
        d = decoder.decode(sc, r["intent"])
        try:
            check_answer(sc, d)
            admissible = True
        except InputError:
            admissible = False
        got = extract_metrics(d.reason)
        rec: dict[str, Any] = {
            "index": r["index"], "scenario_index": r["scenario_index"], "intent": r["intent"],
            "target_b_seq": list(r["b_seq"]), "target_tf_s": r["tf_s"],
            "b_seq": list(d.b_seq or ()), "tf_s": d.tf_s, "reason": d.reason,
            "exact_b_seq": list(d.b_seq or ()) == list(r["b_seq"]),
            "tf_abs_err_s": abs((d.tf_s or 0.0) - r["tf_s"]),
            "admissible": admissible, "latency_s": d.latency_s, "new_tokens": d.new_tokens,
            "reason_metrics": got,
            "reason_match": len(set(got) & set(r["intent"][:2]))}
        rec["exact_decision"] = rec["exact_b_seq"] and rec["tf_abs_err_s"] < 1e-6
        if recall:  # the label's rank among the first max(RECALL_K) proposals
            props = propose(decoder, sc, r["intent"], max(RECALL_K), greedy=d).proposals
            target = (tuple(r["b_seq"]), round(r["tf_s"] / sc.dt_s))
            rec["label_rank"] = next((p.rank for p in props if (
                tuple(p.plan.b_seq), round(p.plan.tf_s / sc.dt_s)) == target), None)
        if unconstrained:
            f = decoder.decode_free(sc, r["intent"])
            rec.update({"free_admissible": f.problem is None, "free_problem": f.problem,
                        "free_decision_admissible": f.extra["decision_admissible"],
                        "free_exact_b_seq": f.b_seq is not None
                        and list(f.b_seq) == list(r["b_seq"]),
                        "free_latency_s": f.latency_s, "free_text": f.text})
        out_rows.append(rec)
        if progress:
            progress(k + 1, len(rows))
    return {"summary": summarize(out_rows), "rows": out_rows}


def summarize(rows: Sequence[dict[str, Any]]) -> dict[str, Any]:
    n = len(rows)
    if n == 0:
        return {"examples": 0}

    def frac(key: str) -> float:
        return sum(bool(r[key]) for r in rows) / n

    lat = [r["latency_s"] for r in rows]
    err = [r["tf_abs_err_s"] for r in rows]
    out: dict[str, Any] = {
        "examples": n, "scenarios": len({r["scenario_index"] for r in rows}),
        "exact_match_b_seq": frac("exact_b_seq"), "exact_match_decision": frac("exact_decision"),
        "tf_abs_err_mean_s": statistics.fmean(err), "tf_abs_err_median_s": statistics.median(err),
        "admissible_constrained": frac("admissible"),
        "latency_median_s": statistics.median(lat), "latency_p90_s": _pct(lat, 0.9),
        "latency_mean_s": statistics.fmean(lat),
        "new_tokens_mean": statistics.fmean(r["new_tokens"] for r in rows),
        "reason_match_2of2": sum(r["reason_match"] == 2 for r in rows) / n,
        "reason_match_1of2": sum(r["reason_match"] == 1 for r in rows) / n,
        "reason_match_0of2": sum(r["reason_match"] == 0 for r in rows) / n,
    }
    if "label_rank" in rows[0]:
        for k in RECALL_K:
            out[f"recall_at_{k}"] = sum(r["label_rank"] is not None and r["label_rank"] < k
                                        for r in rows) / n
    out["by_top_priority"] = {}
    for m in sorted({r["intent"][0] for r in rows}):
        sub = [r for r in rows if r["intent"][0] == m]
        out["by_top_priority"][m] = {
            "examples": len(sub),
            "exact_match_b_seq": sum(r["exact_b_seq"] for r in sub) / len(sub),
            "exact_match_decision": sum(r["exact_decision"] for r in sub) / len(sub),
            "tf_abs_err_mean_s": statistics.fmean(r["tf_abs_err_s"] for r in sub)}
    if "free_admissible" in rows[0]:
        probs = [r["free_problem"] or "" for r in rows]
        flat = [r["free_latency_s"] for r in rows]
        out.update({
            "admissible_unconstrained": frac("free_admissible"),
            "decision_admissible_unconstrained": frac("free_decision_admissible"),
            "unconstrained_malformed": sum(p.startswith("malformed") for p in probs) / n,
            "unconstrained_inadmissible": sum(p.startswith("inadmissible") for p in probs) / n,
            "exact_match_b_seq_unconstrained": frac("free_exact_b_seq"),
            "latency_unconstrained_median_s": statistics.median(flat),
            "latency_unconstrained_p90_s": _pct(flat, 0.9)})
    return out


def baselines(train_rows: Sequence[dict[str, Any]], eval_rows: Sequence[dict[str, Any]],
              rollouts: dict[int, dict[str, Any]] | None = None) -> dict[str, Any]:
    """References for the exact match and the t_f error on the same examples, from
    decisions that ignore everything but a few inputs:
    - prior: the most frequent training b_seq, and the median training t_f, of examples
      with the same (mission, x0 domain, top priority);
    - random candidate (needs the rollouts): a uniformly random converged candidate of
      the example's own scenario (the expected exact match and |t_f error|)."""
    from collections import Counter, defaultdict

    from ...data.reasoning import candidates_of

    seqs: dict[tuple[Any, ...], Counter[tuple[str, ...]]] = defaultdict(Counter)
    tfs: dict[tuple[Any, ...], list[float]] = defaultdict(list)
    for r in train_rows:
        key = (r["mission"], r["domain"], r["intent"][0])
        seqs[key][tuple(r["b_seq"])] += 1
        tfs[key].append(r["tf_s"])
    hit, err = [], []
    for r in eval_rows:
        key = (r["mission"], r["domain"], r["intent"][0])
        if key in seqs:
            hit.append(seqs[key].most_common(1)[0][0] == tuple(r["b_seq"]))
            err.append(abs(statistics.median(tfs[key]) - r["tf_s"]))
    out: dict[str, Any] = {"prior": {
        "examples": len(hit), "exact_match_b_seq": statistics.fmean(hit) if hit else None,
        "tf_abs_err_mean_s": statistics.fmean(err) if err else None}}
    if rollouts is not None:
        hit2, err2 = [], []
        for r in eval_rows:
            cands = [c for c in candidates_of(rollouts[r["scenario_index"]])
                     if c["status"] == "converged"]
            hit2.append(statistics.fmean(c["b_seq"] == list(r["b_seq"]) for c in cands))
            err2.append(statistics.fmean(abs(c["tf_s"] - r["tf_s"]) for c in cands))
        out["random_candidate"] = {"examples": len(hit2),
                                   "exact_match_b_seq": statistics.fmean(hit2),
                                   "tf_abs_err_mean_s": statistics.fmean(err2)}
    return out
