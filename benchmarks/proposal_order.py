"""Does the order of the proposals, or K, move the search's dual win? Checked on a second
seed, so that the shipped choice (diverse order, spread 0.1, K = 8) is not tuned to the
e2e table's seed alone.

For each input i of each seed (`sample_scenario(seed, i)`, its intent, its reference pool
P, exactly as `eval.e2e`): the neural reasoner scores every admissible answer once
(`propose` with k = all: the same log-likelihoods as the decision stage), then each order
picks its first K answers (rank 0 the greedy answer in all of them):
- "diverse S": `propose.diverse_order` with spread S (S = 0.1 is the shipped
  `propose.SPREAD`: every sequence's best answer, then by likelihood skipping answers
  within ceil(S x N range) steps of a proposal of the same sequence);
- "likelihood": the plain log-likelihood order (`propose.likelihood_order`, the
  decision stage's `order="likelihood"`).
The strict best of the K (paper R_o, as the e2e row) is compared with the first three
members of P that differ from it (`eval.e2e.comparison_set`): strict wins on the intent's
top two metrics. Every (b_seq, N) of an input is solved once (the e2e's `_CaseCache`).
Seed 8 is the e2e table's (its "diverse 0.1", K = 8 cell is the neural+search/neural row);
seed 21 is used by no dataset, table or other benchmark.

    OMP_NUM_THREADS=1 .venv/bin/python -m benchmarks.proposal_order --seeds 21,8 --n 500 \\
        --ks 6,8,10 --workers 2 --record
"""

from __future__ import annotations

import argparse
import os
import time
from pathlib import Path
from typing import Any

from benchmarks._record import machine, record, today
from benchmarks.search_k import MODEL_DIRS, e2e_input, pct, run_jobs

RESULTS = Path(__file__).resolve().parents[1] / "docs" / "RESULTS.md"
SPREADS = (0.1, 0.2, 0.3)


def orders() -> dict[str, Any]:
    """name -> order(answers, scores, greedy index, k) -> picked indices."""
    from intentguide.learning.reasoning.propose import diverse_order, likelihood_order

    out: dict[str, Any] = {f"diverse {s}": (lambda a, sc, i0, k, s=s:
                                            diverse_order(a, sc, i0, k, spread=s))
                           for s in SPREADS}
    out["likelihood"] = lambda a, sc, i0, k: likelihood_order(sc, i0, k)
    return out


def run_case(args: tuple[int, int, list[int]]) -> dict[str, Any]:
    from intentguide.decision.select import scored, strict_best
    from intentguide.eval import e2e as E
    from intentguide.learning.reasoning.propose import admissible_answers

    seed, i, ks = args
    sc, intent, pool, cache = e2e_input(seed, i)
    answers = admissible_answers(sc)
    got = E._stage("reasoner", "neural", seed, i, MODEL_DIRS).propose(sc, intent, len(answers))
    where = {(a.spec.b_seq, a.n_steps): j for j, a in enumerate(answers)}
    scores = [0.0] * len(answers)
    for p in got.proposals:
        scores[where[cache.key(p.plan)]] = p.score or 0.0
    i0 = where[cache.key(got.proposals[0].plan)]
    out: dict[str, Any] = {"seed": seed, "wins": {}}
    for name, order in orders().items():
        for k in ks:
            keys = [(answers[j].spec.b_seq, answers[j].n_steps) for j in order(answers, scores,
                                                                               i0, k)]
            b = strict_best(scored([cache.get(sc, c) for c in keys]), intent, "paper")
            key = keys[0 if b is None else b]
            alts = [cache.get(sc, c) for c in E.comparison_set(pool, key)]
            out["wins"][f"{name}@{k}"] = E.intent_wins(cache.get(sc, key), alts, intent)
    return out


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--seeds", default="21,8")
    ap.add_argument("--n", type=int, default=500)
    ap.add_argument("--ks", default="6,8,10")
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--record", action="store_true")
    args = ap.parse_args()
    seeds = [int(s) for s in args.seeds.split(",")]
    ks = sorted({int(k) for k in args.ks.split(",")})
    t0 = time.perf_counter()
    jobs = [(s, i, ks) for s in seeds for i in range(args.n)]
    recs = run_jobs(run_case, jobs, args.workers)
    wall = time.perf_counter() - t0

    cols = [(s, "dual") for s in seeds] + [(None, "dual"), (None, "top1")]
    head = [f"dual win seed {s} %" for s in seeds] + [
        f"dual win, both seeds ({len(recs)}) %", "top-1, both seeds %"]
    lines = [
        f"{today()}; `python -m benchmarks.proposal_order --seeds {args.seeds} --n {args.n} "
        f"--ks {args.ks} --workers {args.workers}`; {machine()}; {wall:.0f} s, load average "
        f"{' '.join(f'{v:.2f}' for v in os.getloadavg())}.", "",
        "The shipped models; strict reading; the first K of each order.", "",
        "| order | K | " + " | ".join(head) + " |", "|---" * (2 + len(head)) + "|"]
    for name in orders():
        for k in ks:
            cells = []
            for s, what in cols:
                w = [r["wins"][f"{name}@{k}"] for r in recs if s is None or r["seed"] == s]
                cells.append(pct([a and b for a, b in w] if what == "dual" else
                                 [a for a, _ in w]))
            lines.append(f"| {name} | {k} | " + " | ".join(cells) + " |")
    body = "\n".join(lines)
    print(body)
    if args.record:
        record("proposal-order", "## Proposal order and K on a second seed "
               "(`benchmarks/proposal_order.py`)\n\n" + body, RESULTS)


if __name__ == "__main__":
    main()
