"""Limits end to end (docs/RESULTS.md, "Intent limits end to end"): inputs with random
limits through the real decision stage (`decision.stage.decide`), checked against an
independent reading of every limit.

Input j of scenario i: `sample_scenario(seed, i)` with the intent of
`random_intent(seed, i, j)` (a random priority fixed per scenario; each limit present
with its own probability: max_dv_mps, min_margin_m, min_range_m, min_observation_steps,
and in 40 % of inputs rules known before solving: max_tf_s, a terminal side, a forbidden
behaviour, max_phases; a fuel tie band in 30 %). Cheap configuration: the heuristic
reasoner and waypointer (seed 0), `--search` K proposals, the SCP at the operator
settings, each (scenario, intent order, plan) solved once (the solve is deterministic).

Per input it counts: refused (an InputError: a rule no admissible answer meets; checked by
enumerating the admissible answers), satisfiable (some converged candidate meets every
measured limit, by the reference below), chosen-within (the chosen plan meets every
limit, the rules included), "no plan" reported, and silent violations (a chosen plan that
misses a limit, or "no plan" while a candidate meets them all).

    OMP_NUM_THREADS=1 python -m benchmarks.bench_intent_limits --scenarios 50 --per 10 --record
"""

from __future__ import annotations

import argparse
import collections
import time
from pathlib import Path
from typing import Any

import numpy as np

from benchmarks._record import machine, record, today
from intentguide.decision.evaluate import DecisionEngine
from intentguide.decision.stage import decide
from intentguide.errors import InputError
from intentguide.intent import Intent
from intentguide.learning.reasoning.propose import admissible_answers
from intentguide.pipeline import SCPStageSolver, StageEvaluator, make_reasoner, make_waypointer
from intentguide.pipeline.run import check_start
from intentguide.scenario.admissibility import check_plan
from intentguide.scenario.sampling import sample_scenario
from intentguide.vocab import BEHAVIORS, METRICS

RESULTS = Path(__file__).resolve().parents[1] / "docs" / "RESULTS.md"
STREAM = 30


class CachedEvaluator:
    """The stage evaluator, each (scenario, plan) solved once."""

    def __init__(self, inner: StageEvaluator) -> None:
        self.inner = inner
        self.cache: dict[Any, Any] = {}
        self.solves = 0

    def __call__(self, scenario, plan):  # type: ignore[no-untyped-def]
        key = (scenario.model_dump_json(), tuple(plan.b_seq), plan.tf_s)
        if key not in self.cache:
            self.solves += 1
            self.cache[key] = self.inner(scenario, plan)
        return self.cache[key]


def random_intent(seed: int, i: int, j: int, order: list[str]) -> Intent:
    rng = np.random.default_rng(np.random.SeedSequence([seed, i, j, STREAM]))
    lim: dict[str, Any] = {}
    if rng.random() < 0.6:
        lim["max_dv_mps"] = float(rng.choice([0.01, 0.02, 0.03, 0.05, 0.08]))
    if rng.random() < 0.4:
        lim["min_margin_m"] = float(rng.choice([2.0, 5.0, 10.0, 15.0, 20.0]))
    if rng.random() < 0.25:
        lim["min_range_m"] = float(rng.choice([30.0, 40.0, 50.0, 60.0]))
    if rng.random() < 0.25:
        lim["min_observation_steps"] = int(rng.choice([5, 10, 20, 30, 40]))
    d: dict[str, Any] = {"schema": "intentguide.intent/1", "priority": order, "limits": lim}
    if rng.random() < 0.4:
        if rng.random() < 0.6:
            lim["max_tf_s"] = float(rng.choice([8, 10, 12, 16, 20, 30])) * 3600.0
        if rng.random() < 0.4:
            d["terminal"] = {"side": str(rng.choice(["+v", "-v", "center"]))}
        if rng.random() < 0.3:
            d["forbidden_behaviors"] = [str(rng.choice(BEHAVIORS))]
        if rng.random() < 0.3:
            d["max_phases"] = int(rng.choice([2, 3]))
    if rng.random() < 0.3:
        d["ties"] = {"fuel_rel": float(rng.choice([0.02, 0.05, 0.1]))}
    return Intent.from_json(d)


_SIDE = {"+v": ("b", "c"), "-v": ("d", "e"), "center": ("a",)}


def meets_rules(sc, plan, it: Intent) -> bool:  # type: ignore[no-untyped-def]
    """The rules known before solving, read independently of intent.limits."""
    spec = check_plan(sc, plan)
    if it.limits.max_tf_s is not None and plan.tf_s > it.limits.max_tf_s:
        return False
    if it.terminal.side is not None and spec.domains[-1] not in _SIDE[it.terminal.side]:
        return False
    if any(b in plan.b_seq for b in it.forbidden_behaviors):
        return False
    return it.max_phases is None or len(plan.b_seq) <= it.max_phases


def meets_measured(m: dict, it: Intent, r_koz: float) -> bool:
    lim = it.limits
    return not ((lim.max_dv_mps is not None and m["fuel_mps"] > lim.max_dv_mps)
                or (lim.min_margin_m is not None and m["safety_margin_m"] < lim.min_margin_m)
                or (lim.min_range_m is not None
                    and m["safety_margin_m"] + r_koz < lim.min_range_m)
                or (lim.min_observation_steps is not None
                    and m["observation_steps"] < lim.min_observation_steps))


def any_admissible(sc, it: Intent) -> bool:  # type: ignore[no-untyped-def]
    from intentguide.schemas import Plan

    for a in admissible_answers(sc):
        p = Plan.model_validate({"schema": "intentguide.plan/1", "reasoning": "",
                                 "tf_s": a.n_steps * sc.dt_s, "b_seq": list(a.spec.b_seq),
                                 "source": "heuristic"})
        if meets_rules(sc, p, it):
            return True
    return False


def run(scenarios: int, per: int, seed: int, search: int) -> dict[str, Any]:
    reasoner = make_reasoner("heuristic", 0)
    ev = CachedEvaluator(StageEvaluator(make_waypointer("heuristic", 0), SCPStageSolver()))
    c: collections.Counter[str] = collections.Counter()
    bad: list[str] = []
    t0 = time.perf_counter()
    with DecisionEngine(ev, 1) as engine:
        for i in range(scenarios):
            sc = sample_scenario(seed, i)
            rng = np.random.default_rng(np.random.SeedSequence([seed, i, STREAM]))
            order = [METRICS[k] for k in rng.permutation(4)]
            try:
                check_start(sc)
            except InputError:
                c["start refused"] += per
                continue
            for j in range(per):
                it = random_intent(seed, i, j, order)
                c["inputs"] += 1
                try:
                    dec = decide(sc, it.order, reasoner, engine, search, it)
                except InputError as err:
                    c["refused"] += 1
                    if any_admissible(sc, it):
                        bad.append(f"{i}/{j}: refused but an answer keeps the rules: {err}")
                    continue
                conv = [k for k, t in enumerate(dec.candidates) if t.converged]
                if not conv:
                    c["none converged"] += 1
                    continue
                ok = [k for k in conv if meets_measured(dec.candidates[k].metrics, it,
                                                       sc.r_koz_m)]
                rules_ok = all(meets_rules(sc, p.plan, it) for p in dec.candidates)
                c["proposals keep the rules"] += rules_ok
                if ok:
                    c["satisfiable"] += 1
                    good = (dec.chosen is not None and dec.satisfied and dec.chosen in ok
                            and meets_rules(sc, dec.candidates[dec.chosen].plan, it))
                    c["chosen within"] += good
                    if not good:
                        bad.append(f"{i}/{j}: satisfiable, chosen {dec.chosen}: {dec.reason}")
                else:
                    c["unsatisfiable"] += 1
                    right = dec.chosen is None and not dec.satisfied \
                        and dec.reason.startswith("no plan satisfies")
                    c["no plan reported"] += right
                    if not right:
                        bad.append(f"{i}/{j}: no candidate meets the limits, chosen "
                                   f"{dec.chosen}")
            print(f"{i + 1}/{scenarios} scenarios, {c['inputs']} inputs, {ev.solves} solves, "
                  f"{time.perf_counter() - t0:.0f} s", flush=True)
    return {"counts": c, "bad": bad, "solves": ev.solves, "wall_s": time.perf_counter() - t0}


def table(r: dict[str, Any], args: argparse.Namespace) -> str:
    c = r["counts"]
    sat, unsat = c["satisfiable"], c["unsatisfiable"]
    rows = ["| inputs | refused (a rule no answer meets) | none converged | satisfiable | "
            "chosen within every limit | unsatisfiable | \"no plan\" reported | proposals "
            "keep the rules | silent violations |", "|---|---|---|---|---|---|---|---|---|",
            f"| {c['inputs']} | {c['refused']} | {c['none converged']} | {sat} | "
            f"{c['chosen within']} ({100 * c['chosen within'] / max(sat, 1):.1f} %) | {unsat} | "
            f"{c['no plan reported']} ({100 * c['no plan reported'] / max(unsat, 1):.1f} %) | "
            f"{c['proposals keep the rules']} of {sat + unsat} | {len(r['bad'])} |"]
    cmd = (f"OMP_NUM_THREADS=1 python -m benchmarks.bench_intent_limits --scenarios "
           f"{args.scenarios} --per {args.per} --seed {args.seed} --search {args.search} "
           "--record")
    return ("\n".join(rows) + f"\n\n`{cmd}`: scenarios `sample_scenario({args.seed}, i)`, "
            f"{args.per} random intents each (module docstring of "
            "`benchmarks/bench_intent_limits.py`), heuristic reasoner and waypointer, "
            f"K = {args.search} proposals, {r['solves']} distinct solves, "
            f"{r['wall_s']:.0f} s on this shared 2-core machine ({machine()}), {today()}.")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--scenarios", type=int, default=50)
    ap.add_argument("--per", type=int, default=10)
    ap.add_argument("--seed", type=int, default=30)
    ap.add_argument("--search", type=int, default=3)
    ap.add_argument("--record", action="store_true")
    args = ap.parse_args()
    r = run(args.scenarios, args.per, args.seed, args.search)
    text = table(r, args)
    print(text)
    for line in r["bad"]:
        print("BAD", line)
    if args.record:
        record("intent-limits", text, RESULTS)


if __name__ == "__main__":
    main()
