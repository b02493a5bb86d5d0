"""Selection and reasons of the decision stage on synthetic candidate sets (fast, many):
the choice is the strict lexicographic best against a brute-force reference, zero
observation steps is the worst observation in the operator reading, every explanation's
claims are true by the checker and name both top intent metrics, and the checker catches
false claims."""

from __future__ import annotations

import itertools
import math
from dataclasses import replace

import numpy as np
import pytest

from intentguide.decision.evaluate import Candidate, Solved
from intentguide.decision.explain import LABELS, Chosen, Compared, Explanation, check, explain
from intentguide.decision.propose import Proposal
from intentguide.decision.select import best_attempt, scored, strict_best
from intentguide.schemas import Plan
from intentguide.vocab import METRICS

INTENTS = [list(p) for p in itertools.permutations(METRICS)]
PLAN = Plan.model_validate({"schema": "intentguide.plan/1", "reasoning": "r", "tf_s": 900.0,
                            "b_seq": ["station_keeping"], "source": "heuristic"})


def as_candidates(records: list[dict]) -> list[Candidate]:
    """The stage's candidates of records (status, metrics, solver's diagnosis and
    violation), rank = index."""
    return [Candidate(Proposal(PLAN, r, None), Solved(
        c["status"], c["metrics"], (c.get("solver") or {}).get("diagnosis", ""),
        (c.get("solver") or {}).get("max_violation", math.inf)))
        for r, c in enumerate(records)]


def reason_and_check(records: list[dict], i: int, intent: list[str]) -> tuple[str, list[str]]:
    """The sentence of the explanation of choosing records[i] and the checker's verdict."""
    cands = as_candidates(records)
    e = explain(cands, i, intent)
    return e.text(), check(e, cands, i, intent)


def _reference_key(m: dict, metric: str, observation: str) -> float:
    """Higher is better, written out per metric (independent of ranking.METRIC_KEYS)."""
    if metric == "fuel":
        return -m["fuel_mps"]
    if metric == "time":
        return -m["time_s"]
    if metric == "safety_margin":
        return m["safety_margin_m"]
    if observation == "operator" and m["observation_steps"] == 0:
        return -math.inf
    return m["observation"]


def _reference_best(cands: list[dict], intent: list[str], observation: str) -> int | None:
    """Brute force: the converged candidate that no other beats lexicographically."""
    conv = [i for i, c in enumerate(cands) if c["status"] == "converged"]
    if not conv:
        return None
    keys = {i: tuple(_reference_key(cands[i]["metrics"], m, observation) for m in intent)
            for i in conv}
    top = max(keys.values())
    return min(i for i in conv if keys[i] == top)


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
                    "solver": {"max_violation": float(rng.uniform(0, 1)),
                               "diagnosis": "" if ok else "trust region collapsed"}})
    return out


CASES = [(seed, n) for seed in range(60) for n in (1, 2, 5, 9)]


@pytest.mark.parametrize("observation", ["operator", "paper"])
def test_choice_is_the_strict_lexicographic_best(observation):
    checked = 0
    for seed, n in CASES:
        cands = synthetic_candidates(np.random.default_rng(seed), n)
        for intent in INTENTS:
            got = strict_best(scored(cands), intent, observation)
            assert got == _reference_best(cands, intent, observation), (seed, n, intent)
            if got is not None:
                mine = cands[got]["metrics"]
                for c in cands:  # nobody beats the choice on the first metric it differs
                    if c["status"] != "converged":
                        continue
                    for m in intent:
                        a = _reference_key(mine, m, observation)
                        b = _reference_key(c["metrics"], m, observation)
                        if a != b:
                            assert a > b
                            break
                checked += 1
    assert checked > 4000


def test_zero_observation_steps_is_the_worst_observation_for_the_operator():
    base = {"fuel_mps": 0.02, "time_s": 36000.0, "safety_margin_m": 10.0, "reward": 0.0,
            "reward_lambda": 100.0}
    never = {"status": "converged", "metrics": {**base, "observation": 0.0,
                                                 "observation_steps": 0}}
    sees = {"status": "converged", "metrics": {**base, "observation": -80.0,
                                                "observation_steps": 30}}
    intent = ["observation", "fuel", "time", "safety_margin"]
    assert strict_best(scored([never, sees]), intent, "paper") == 0   # R_o = 0 is the best
    assert strict_best(scored([never, sees]), intent, "operator") == 1
    reason, problems = reason_and_check([never, sees], 1, intent)
    assert "observes for 30 steps" in reason and "never enters" in reason
    assert problems == []


def test_best_attempt_is_the_smallest_violation():
    cands = [{"status": "max_iterations", "metrics": None,
              "solver": {"max_violation": v, "diagnosis": "d"}} for v in (0.5, None, 0.1)]
    assert strict_best(scored(cands), list(METRICS)) is None
    assert best_attempt([c.max_violation for c in as_candidates(cands)]) == 2


def test_every_reason_is_true_and_names_both_top_metrics():
    reasons = 0
    for seed, n in CASES:
        cands = synthetic_candidates(np.random.default_rng(1000 + seed), n)
        for intent in INTENTS[::3]:
            i = strict_best(scored(cands), intent)
            if i is None:
                continue
            reason, problems = reason_and_check(cands, i, intent)
            assert problems == [], reason
            head = reason.split(":")[0]
            assert head.startswith(f"Chosen for {LABELS[intent[0]]} then "
                                   f"{LABELS[intent[1]]}")
            reasons += 1
    assert reasons > 500


def _an_explanation():
    rng = np.random.default_rng(7)
    for _ in range(100):
        cands = as_candidates(synthetic_candidates(rng, 6))
        intent = ["safety_margin", "fuel", "time", "observation"]
        i = strict_best(scored(cands), intent)
        if i is None:
            continue
        e = explain(cands, i, intent)
        r = e.text()
        if "more than the next plan" in r and "the same as" not in r:
            return cands, i, intent, e
    raise AssertionError("no reason with two differences")


def test_the_explanation_is_claims_and_its_sentence():
    cands, i, intent, e = _an_explanation()
    head, margin, fuel = e.claims
    assert head == Chosen("safety_margin", "fuel", sum(c.converged for c in cands) - 1,
                          len(cands))
    m = cands[i].metrics
    assert (margin.metric, margin.value, fuel.metric, fuel.value) == (
        "safety_margin", m["safety_margin_m"], "fuel", m["fuel_mps"])
    assert margin.diff == margin.value - margin.next_value > 0
    assert e.text() == (f"{head.text()}: it keeps {margin.value:.4g} m of margin, "
                        f"{margin.diff:.3g} m more than the next plan; {fuel.text()}.")


def test_the_checker_catches_false_claims():
    cands, i, intent, e = _an_explanation()
    assert check(e, cands, i, intent) == []
    head, margin, fuel = e.claims
    lies = [
        (head, replace(margin, value=margin.value + 3), fuel),
        (head, replace(margin, diff=-margin.diff), fuel),
        (head, replace(margin, next_value=margin.value), fuel),
        (replace(head, first="fuel", second="safety_margin"), fuel, margin),
        (replace(head, others=head.others + 1), margin, fuel),
        (head, replace(margin, next_value=None, diff=None), fuel),
        (head, margin),
    ]
    for lie in lies:
        assert check(Explanation(lie), cands, i, intent) != [], lie
    other = next(j for j, c in enumerate(cands) if j != i and c.converged)
    assert check(e, cands, other, intent) != []
    swapped = [*cands]  # the same claims over candidates whose numbers differ
    swapped[i] = replace(cands[i], outcome=replace(
        cands[i].outcome, metrics={**cands[i].metrics, "fuel_mps": 1.0}))
    assert check(e, swapped, i, intent) != []
    assert isinstance(margin, Compared)


def test_a_tie_at_float_noise_reads_the_same_and_checks_true():
    """Margins 6e-15 m apart are the same margin: the chosen plan (less fuel) is compared
    as "the same as the next plan" on margin, and the checker agrees on the next plan."""
    base = {"time_s": 36000.0, "observation": -40.0, "observation_steps": 12,
            "reward": 0.0, "reward_lambda": 100.0}
    cands = [{"status": "converged", "metrics": {**base, "fuel_mps": 0.1016,
                                                 "safety_margin_m": 20.551065901942636}},
             {"status": "converged", "metrics": {**base, "fuel_mps": 0.1007,
                                                 "safety_margin_m": 20.55106590194263}}]
    intent = ["safety_margin", "fuel", "time", "observation"]
    assert strict_best(scored(cands), intent) == 1
    reason, problems = reason_and_check(cands, 1, intent)
    assert "m of margin, the same as the next plan" in reason
    assert "0.0009 m/s less than the next plan" in reason
    assert problems == []


def test_typed_outcomes_select_and_explain_as_their_records():
    """The decision stage's candidates wrap typed outcomes (`evaluate.Outcome`: status,
    metrics, diagnosis, max_violation); each choice, best attempt and reason equals the
    one made on the same candidates as records (dicts)."""
    from intentguide.data.case import CaseResult

    compared = 0
    for seed, n in CASES[::4]:
        records = synthetic_candidates(np.random.default_rng(3000 + seed), n)
        cands = as_candidates(records)
        assert scored(cands) == scored(records) == [c.metrics for c in cands]
        assert best_attempt([c.max_violation for c in cands]) == min(
            range(n), key=lambda j: (records[j]["solver"]["max_violation"], j))
        for intent in INTENTS[::5]:
            for obs in ("operator", "paper"):
                assert strict_best(scored(cands), intent, obs) == \
                    strict_best(scored(records), intent, obs)
            i = strict_best(scored(cands), intent)
            if i is not None:
                assert check(explain(cands, i, intent), cands, i, intent) == []
                compared += 1
    assert compared > 50
    # the case runner's CaseResult is such an outcome; a NaN violation counts as worst
    err = CaseResult("solver_error", None, None, None, None, math.nan, "exception: x", 0.0,
                     math.nan, math.nan)
    ok = Solved("max_iterations", None, "d", 3.0)
    both = [Candidate(Proposal(PLAN, r, None), o) for r, o in enumerate((err, ok))]
    assert best_attempt([c.max_violation for c in both]) == 1
    assert [c.diagnosis for c in both] == ["exception: x", "d"]
