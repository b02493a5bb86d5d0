"""Selection and reasons of the decision stage on synthetic candidate sets (fast, many):
the choice is the strict lexicographic best against a brute-force reference, zero
observation steps is the worst observation in the operator reading, every reason is true
by the checker and names both top intent metrics, and the checker catches false claims."""

from __future__ import annotations

import itertools
import math

import numpy as np
import pytest

from intentguide.pipeline.explain import LABELS, check_reason, explain
from intentguide.pipeline.selection import best_attempt, strict_best
from intentguide.vocab import METRICS

INTENTS = [list(p) for p in itertools.permutations(METRICS)]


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
            got = strict_best(cands, intent, observation)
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
    assert strict_best([never, sees], intent, "paper") == 0   # the paper's R_o = 0 is best
    assert strict_best([never, sees], intent, "operator") == 1
    reason = explain([never, sees], 1, intent)
    assert "observes for 30 steps" in reason and "never enters" in reason
    assert check_reason(reason, [never, sees], 1, intent) == []


def test_best_attempt_is_the_smallest_violation():
    cands = [{"status": "max_iterations", "metrics": None,
              "solver": {"max_violation": v, "diagnosis": "d"}} for v in (0.5, None, 0.1)]
    assert strict_best(cands, list(METRICS)) is None
    assert best_attempt(cands) == 2


def test_every_reason_is_true_and_names_both_top_metrics():
    reasons = 0
    for seed, n in CASES:
        cands = synthetic_candidates(np.random.default_rng(1000 + seed), n)
        for intent in INTENTS[::3]:
            i = strict_best(cands, intent)
            if i is None:
                continue
            reason = explain(cands, i, intent)
            assert check_reason(reason, cands, i, intent) == [], reason
            head = reason.split(":")[0]
            assert head.startswith(f"Chosen for {LABELS[intent[0]]} then "
                                   f"{LABELS[intent[1]]}")
            reasons += 1
    assert reasons > 500


def _a_reason():
    rng = np.random.default_rng(7)
    for _ in range(100):
        cands = synthetic_candidates(rng, 6)
        intent = ["safety_margin", "fuel", "time", "observation"]
        i = strict_best(cands, intent)
        if i is None:
            continue
        r = explain(cands, i, intent)
        if "more than the next plan" in r and "the same as" not in r:
            return cands, i, intent, r
    raise AssertionError("no reason with two differences")


def test_the_checker_catches_false_claims():
    cands, i, intent, reason = _a_reason()
    assert check_reason(reason, cands, i, intent) == []
    m = cands[i]["metrics"]
    value = format(m["safety_margin_m"], ".4g")
    lies = [
        reason.replace(f"keeps {value} m", f"keeps {m['safety_margin_m'] + 3:.4g} m"),
        reason.replace("m more than", "m less than", 1),
        reason.replace("Chosen for safety margin then fuel", "Chosen for fuel then safety margin"),
        reason.replace("other converged plans", "other converged plans", 1).replace(
            " over ", " over 1", 1),
        reason.split("; ")[0] + ".",
    ]
    for lie in lies:
        assert lie != reason
        assert check_reason(lie, cands, i, intent) != [], lie
    other = next(j for j, c in enumerate(cands) if j != i and c["status"] == "converged")
    assert check_reason(reason, cands, other, intent) != []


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
    assert strict_best(cands, intent) == 1
    reason = explain(cands, 1, intent)
    assert "m of margin, the same as the next plan" in reason
    assert "0.0009 m/s less than the next plan" in reason
    assert check_reason(reason, cands, 1, intent) == []


def test_typed_outcomes_select_and_explain_as_their_records():
    """The decision stage selects on typed outcomes (`selection.Outcome`: status, metrics,
    diagnosis, max_violation); each choice, best attempt and reason equals the one made on
    the same candidates as records (dicts)."""
    from dataclasses import dataclass

    from intentguide.data.case import CaseResult

    @dataclass(frozen=True)
    class Typed:
        status: str
        metrics: dict | None
        diagnosis: str
        max_violation: float

    def typed(c: dict) -> Typed:
        return Typed(c["status"], c["metrics"], c["solver"]["diagnosis"],
                     c["solver"]["max_violation"])

    compared = 0
    for seed, n in CASES[::4]:
        cands = synthetic_candidates(np.random.default_rng(3000 + seed), n)
        outs = [typed(c) for c in cands]
        assert best_attempt(outs) == best_attempt(cands)
        for intent in INTENTS[::5]:
            for obs in ("operator", "paper"):
                assert strict_best(outs, intent, obs) == strict_best(cands, intent, obs)
            i = strict_best(outs, intent)
            if i is not None:
                reason = explain(outs, i, intent)
                assert reason == explain(cands, i, intent)
                assert check_reason(reason, outs, i, intent) == []
                compared += 1
    assert compared > 50
    # the case runner's CaseResult is such an outcome; a NaN violation counts as worst
    err = CaseResult("solver_error", None, None, None, None, math.nan, "exception: x", 0.0,
                     math.nan, math.nan)
    ok = typed({"status": "max_iterations", "metrics": None,
                "solver": {"max_violation": 3.0, "diagnosis": "d"}})
    assert best_attempt([err, ok]) == 1
