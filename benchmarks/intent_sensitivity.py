"""Intent sensitivity of the decision stage: over --n scenarios x all 24 intent orders, how
many distinct plans (b_seq, t_f) does the main job choose per scenario? Beside it the
paper's single answer (K = 1), and a check that every choice is the strict lexicographic
best of its evaluated candidates with a reason the checker finds true.

Scenarios: `sample_scenario(seed, i)`, i < --n. The evaluation of a (scenario, plan) does
not depend on the intent (neither the waypointer's inputs nor the SCP contain it), so
each distinct plan of a scenario is evaluated once and reused across intents.

    OMP_NUM_THREADS=1 .venv/bin/python -m benchmarks.intent_sensitivity --record
"""

from __future__ import annotations

import argparse
import itertools
import os
import statistics
import time
from collections import Counter
from typing import Any

from benchmarks._record import DOC, machine, record, today
from intentguide.decision.evaluate import DecisionEngine
from intentguide.decision.explain import check
from intentguide.decision.select import oriented
from intentguide.decision.stage import decide
from intentguide.metrics.trajectory import MeasuredSolution
from intentguide.pipeline import SCPStageSolver, StageEvaluator, make_reasoner, make_waypointer
from intentguide.scenario.sampling import sample_scenario
from intentguide.schemas import Plan, Scenario
from intentguide.vocab import METRICS

INTENTS = [list(p) for p in itertools.permutations(METRICS)]
RESULTS = DOC.parent / "RESULTS.md"


class CachedEvaluator:
    """One evaluation per (scenario, b_seq, t_f) (module docstring)."""

    def __init__(self, inner: StageEvaluator) -> None:
        self.inner = inner
        self.cache: dict[Any, MeasuredSolution] = {}

    def __call__(self, scenario: Scenario, plan: Plan) -> MeasuredSolution:
        key = (scenario.model_copy(update={"intent": None}).model_dump_json(),
               tuple(plan.b_seq), plan.tf_s)
        if key not in self.cache:
            self.cache[key] = self.inner(scenario, plan)
        return self.cache[key]


def strict_ok(dec: Any) -> bool:
    conv = [i for i, c in enumerate(dec.candidates) if c.converged]
    if not conv:
        return dec.chosen is None
    key = {i: tuple(oriented(dec.candidates[i].metrics, m) for m in dec.intent)
           for i in conv}
    return dec.chosen in conv and all(key[dec.chosen] >= v for v in key.values())


def run(reasoner: Any, k: int, n: int, seed: int) -> dict[str, Any]:
    ev = CachedEvaluator(StageEvaluator(make_waypointer("neural"), SCPStageSolver()))
    distinct, strict, true_reasons, chosen_none = [], 0, 0, 0
    with DecisionEngine(ev, 1) as engine:
        for i in range(n):
            sc = sample_scenario(seed, i)
            plans = set()
            for intent in INTENTS:
                d = decide(sc, intent, reasoner, engine, k)
                strict += strict_ok(d)
                if d.chosen is None:
                    chosen_none += 1
                else:
                    true_reasons += check(d.explanation, d.candidates, d.chosen,
                                          intent) == []
                plans.add((tuple(d.plan.b_seq), d.plan.tf_s))
            distinct.append(len(plans))
    return {"k": k, "distinct": distinct, "strict": strict, "true": true_reasons,
            "none": chosen_none, "decisions": n * len(INTENTS), "evaluated": len(ev.cache)}


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--n", type=int, default=50)
    ap.add_argument("--seed", type=int, default=31)
    ap.add_argument("--ks", default="1,8")
    ap.add_argument("--record", action="store_true")
    args = ap.parse_args()
    reasoner = make_reasoner("neural")
    t0 = time.perf_counter()
    rows = [run(reasoner, int(k), args.n, args.seed) for k in args.ks.split(",")]
    wall = time.perf_counter() - t0
    lines = [
        "## Intent sensitivity (`benchmarks/intent_sensitivity.py`)", "",
        f"{today()}; {args.n} scenarios (seed {args.seed}) x 24 intent orders, neural "
        f"reasoner + neural waypointer + SCP; {wall:.0f} s, load average "
        f"{' '.join(f'{v:.2f}' for v in os.getloadavg())}; {machine()}.", "",
        "Distinct chosen plans (b_seq, t_f) per scenario over the 24 intents:", "",
        "| K | mean | median | min | max | distribution (distinct plans: scenarios) | "
        "strict best | reasons true | none converged |", "|---|---|---|---|---|---|---|---|---|"]
    for r in rows:
        d = r["distinct"]
        hist = ", ".join(f"{v}: {c}" for v, c in sorted(Counter(d).items()))
        lines.append(f"| {r['k']} | {statistics.mean(d):.2f} | {statistics.median(d):g} | "
                     f"{min(d)} | {max(d)} | {hist} | {r['strict']}/{r['decisions']} | "
                     f"{r['true']}/{r['decisions'] - r['none']} | {r['none']} |")
    lines += ["", "K = 1 is the paper's single answer (the greedy constrained decode); with "
              "K > 1 the choice is the strict lexicographic best of the K proposals for the "
              "intent (observation: zero steps counts as the worst)."]
    text = "\n".join(lines)
    print(text)
    if args.record:
        record("intent-sensitivity", text, RESULTS)


if __name__ == "__main__":
    main()
