"""The decision under an intent's limits on synthetic candidates (fast, many) against a
brute-force reference: the chosen plan meets every measured limit whenever a converged
candidate does, "no plan satisfies" otherwise with the closest plan; tie bands; the
rules known before solving prune the admissible answers; a limit no admissible answer can
meet is bad input naming it and the smallest feasible value."""

from __future__ import annotations

import itertools
import math
from dataclasses import replace

import numpy as np
import pytest

from intentguide.decision.evaluate import Solved, candidates
from intentguide.decision.explain import NO_PLAN, Binding, Excluded, Explanation, check
from intentguide.decision.propose import Proposal
from intentguide.decision.stage import Decision, decision_of
from intentguide.errors import InputError
from intentguide.intent import Intent
from intentguide.intent.limits import allowed_answers, broken_rules
from intentguide.learning.reasoning.propose import admissible_answers
from intentguide.pipeline.stages import HeuristicReasoner
from intentguide.schemas import Plan, default_scenario
from intentguide.vocab import METRICS

R_KOZ = 30.0


def synthetic_candidates(rng: np.random.Generator, n: int) -> list[dict]:
    """Candidates with coarse values (many exact ties), some never observing, some not
    converged."""
    out = []
    for _ in range(n):
        steps = int(rng.choice([0, 0, 3, 10, 25]))
        m = {"fuel_mps": float(rng.choice([0.012, 0.02, 0.0201, 0.05])),
             "time_s": 900.0 * int(rng.integers(40, 45)),
             "observation": 0.0 if steps == 0 else -float(rng.choice([40.0, 55.5, 70.25])),
             "observation_steps": steps,
             "safety_margin_m": float(rng.choice([3.0, 7.25, 18.7, 18.75])),
             "reward": 0.0, "reward_lambda": 100.0}
        ok = rng.random() < 0.85
        out.append({"status": "converged" if ok else "max_iterations",
                    "metrics": m if ok else None,
                    "solver": {"max_violation": float(rng.uniform(0, 1))}})
    return out


def _intent(**kw) -> Intent:
    return Intent.from_json({"schema": "intentguide.intent/1",
                             "priority": kw.pop("priority", ["fuel"]), **kw})


def _props(n: int) -> list[Proposal]:
    plan = Plan.model_validate({"schema": "intentguide.plan/1", "reasoning": "r",
                                "tf_s": 900.0, "b_seq": ["station_keeping"],
                                "source": "heuristic"})
    return [Proposal(plan, r, None) for r in range(n)]


def _decide(records: list[dict], order: list[str], wanted: Intent | None) -> Decision:
    """The decision among records (status, metrics, solver's violation), every claim of
    its explanation checked true against them."""
    outs = [Solved(c["status"], c["metrics"], "", c["solver"]["max_violation"])
            for c in records]
    cands = candidates(_props(len(records)), outs, wanted, R_KOZ)
    d = decision_of(cands, order, wanted)
    assert check(d.explanation, cands, d.chosen, order, wanted) == [], d.reason
    return d


def _meets(m: dict, lim: dict) -> bool:
    """Written out per limit (independent of intent.limits.misses)."""
    ok = True
    if "max_dv_mps" in lim:
        ok &= m["fuel_mps"] <= lim["max_dv_mps"]
    if "min_margin_m" in lim:
        ok &= m["safety_margin_m"] >= lim["min_margin_m"]
    if "min_range_m" in lim:
        ok &= m["safety_margin_m"] + R_KOZ >= lim["min_range_m"]
    if "min_observation_steps" in lim:
        ok &= m["observation_steps"] >= lim["min_observation_steps"]
    return bool(ok)


def _key(m: dict, metric: str) -> float:
    if metric == "fuel":
        return -m["fuel_mps"]
    if metric == "time":
        return -m["time_s"]
    if metric == "safety_margin":
        return m["safety_margin_m"]
    return -math.inf if m["observation_steps"] == 0 else m["observation"]


def test_limits_are_never_silently_violated():
    rng = np.random.default_rng(30)
    orders = [list(p) for p in itertools.permutations(METRICS)]
    seen_none = seen_ok = 0
    for trial in range(400):
        cands = synthetic_candidates(rng, int(rng.integers(1, 9)))
        lim = {}
        if rng.random() < 0.7:
            lim["max_dv_mps"] = float(rng.choice([0.01, 0.02, 0.04, 0.08]))
        if rng.random() < 0.5:
            lim["min_margin_m"] = float(rng.choice([2.0, 8.0, 15.0]))
        if rng.random() < 0.3:
            lim["min_range_m"] = float(rng.choice([35.0, 45.0]))
        if rng.random() < 0.3:
            lim["min_observation_steps"] = int(rng.choice([3, 10]))
        if not lim:
            lim["max_dv_mps"] = 0.04
        order = orders[trial % len(orders)]
        wanted = _intent(priority=order, limits=lim)
        conv = [i for i, c in enumerate(cands) if c["status"] == "converged"]
        if not conv:  # the best-attempt rule of `select` (typed outcomes)
            continue
        d = _decide(cands, order, wanted)
        chosen, attempt, reason, rep = d.chosen, d.attempt, d.reason, d.limits
        ok = [i for i in conv if _meets(cands[i]["metrics"], lim)]
        if not ok:
            seen_none += 1
            assert chosen is None and reason.startswith(NO_PLAN) and not rep.satisfied
            assert attempt in conv and f"rank {attempt}" in reason
        else:
            seen_ok += 1
            assert chosen in ok and rep.satisfied
            top = max(tuple(_key(cands[i]["metrics"], m) for m in order) for i in ok)
            assert tuple(_key(cands[chosen]["metrics"], m) for m in order) == top
    assert seen_none > 20 and seen_ok > 100


def test_tie_band_lets_the_next_metric_decide():
    def cand(fuel, time):
        return {"status": "converged", "metrics": {"fuel_mps": fuel, "time_s": time,
                "observation": -50.0, "observation_steps": 5, "safety_margin_m": 10.0},
                "solver": {"max_violation": 0.0}}
    cands = [cand(0.0200, 40000.0), cand(0.0205, 30000.0)]
    order = ["fuel", "time", "observation", "safety_margin"]
    strict = _decide(cands, order, _intent(priority=order))
    assert strict.chosen == 0
    banded = _decide(cands, order, _intent(priority=order, ties={"fuel_rel": 0.05}))
    assert banded.chosen == 1 and "tie bands: fuel within 5 %" in banded.reason.lower()


def test_binding_limit_is_named():
    def cand(fuel, margin):
        return {"status": "converged", "metrics": {"fuel_mps": fuel, "time_s": 9e3,
                "observation": -50.0, "observation_steps": 5, "safety_margin_m": margin},
                "solver": {"max_violation": 0.0}}
    cands = [cand(0.01, 3.0), cand(0.02, 12.0), cand(0.05, 20.0)]
    order = ["fuel", "time", "observation", "safety_margin"]
    wanted = _intent(priority=order, limits={"min_margin_m": 10.0, "max_dv_mps": 0.04})
    got = _decide(cands, order, wanted)
    assert got.chosen == 1 and got.limits.binding == ("min_margin_m",)
    assert "min_margin_m >= 10 m excluded 1 of 3" in got.reason
    outs = [Solved(c["status"], c["metrics"]) for c in cands]
    cs = candidates(_props(3), outs, wanted, R_KOZ)
    claims = got.explanation.claims
    lie = tuple(replace(c, limits=()) if isinstance(c, Binding) else c for c in claims)
    assert check(Explanation(lie), cs, 1, order, wanted) != []
    lie = tuple(replace(c, excluded=2) if isinstance(c, Excluded) else c for c in claims)
    assert check(Explanation(lie), cs, 1, order, wanted) != []


def test_plain_order_decides_as_before():
    rng = np.random.default_rng(3)
    for _ in range(50):
        cands = synthetic_candidates(rng, 6)
        order = ["safety_margin", "fuel", "time", "observation"]
        a = _decide(cands, order, None)
        b = _decide(cands, order, _intent(priority=order))
        assert (a.chosen, a.chosen_paper, a.attempt, a.reason) == \
            (b.chosen, b.chosen_paper, b.attempt, b.reason) and b.limits is None


def test_rules_prune_the_admissible_answers():
    sc = default_scenario()
    wanted = _intent(limits={"max_tf_s": 43200}, terminal={"side": "-v"},
                     forbidden_behaviors=["retreat_to_minus_vbar"], max_phases=3)
    admit, prune = allowed_answers(sc, wanted)
    answers = admissible_answers(sc)
    kept = [a for a in answers if admit(a.spec, a.n_steps)]
    assert prune.total == len(answers) and prune.allowed == len(kept) > 0
    for a in kept:  # written out: the reference of each rule
        assert a.n_steps * sc.dt_s <= 43200 and a.spec.domains[-1] in ("d", "e")
        assert "retreat_to_minus_vbar" not in a.spec.b_seq
    for a in answers:
        if a not in kept:
            assert broken_rules(wanted, a.spec, a.n_steps, sc.dt_s)
    props = HeuristicReasoner(0).propose(sc, wanted.order, 3, admit=admit).proposals
    assert len(props) == 3 and all(admit(_spec(sc, p.plan), round(p.plan.tf_s / sc.dt_s))
                                   for p in props)
    again = HeuristicReasoner(0).propose(sc, wanted.order, 3, admit=admit).proposals
    assert [p.plan for p in props] == [p.plan for p in again]


def _spec(sc, plan):
    from intentguide.scenario.admissibility import check_plan

    return check_plan(sc, plan)


def test_a_limit_no_answer_meets_is_bad_input():
    sc = default_scenario()
    shortest = min(a.n_steps for a in admissible_answers(sc)) * sc.dt_s
    with pytest.raises(InputError) as err:
        allowed_answers(sc, _intent(limits={"max_tf_s": 7200}))
    assert err.value.field == "intent.limits.max_tf_s"
    assert f"{shortest:g} s" in err.value.expected
    with pytest.raises(InputError) as err:
        allowed_answers(sc, _intent(terminal={"domain": "b"}, forbidden_domains=["a"]))
    assert err.value.field.startswith("intent.")
