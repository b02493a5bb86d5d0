"""The decision's explanation: structured claims rendered to one sentence. The sentences
of four decisions (a plain order with a plan that never observes, limits with a binding
one, a tie band and a pruning, no plan that meets the limits, none converged) are the ones
the decision stage wrote before its reason became claims (recorded literally); each
explanation's claims check true against its candidates, and a changed claim does not."""

from __future__ import annotations

import math
from dataclasses import replace

import pytest

from intentguide.decision.evaluate import Candidate, Solved, candidates
from intentguide.decision.explain import (
    Binding,
    Explanation,
    NoneConverged,
    NoPlan,
    Pruned,
    TieBands,
    check,
)
from intentguide.decision.propose import Proposal
from intentguide.decision.stage import decision_of
from intentguide.intent import Intent
from intentguide.intent.limits import Pruning
from intentguide.schemas import Plan

PLAN = Plan.model_validate({"schema": "intentguide.plan/1", "reasoning": "r", "tf_s": 900.0,
                            "b_seq": ["station_keeping"], "source": "heuristic"})
R_KOZ = 30.0
PRUNING = Pruning(184, 120, {"max_phases": 64})


def _m(fuel: float, time: float, obs: float, steps: int, margin: float) -> dict:
    return {"fuel_mps": fuel, "time_s": time, "observation": obs, "observation_steps": steps,
            "safety_margin_m": margin, "reward": 0.0, "reward_lambda": 100.0}


def _ok(*a: float) -> Solved:
    return Solved("converged", _m(*a), "", 0.0)


CASES = {
    "plain": (
        [_ok(0.02, 36000.0, 0.0, 0, 18.7), _ok(0.031, 37800.0, -55.5, 12, 7.25),
         _ok(0.012, 36000.0, -70.25, 3, 7.25)],
        ["observation", "safety_margin", "fuel", "time"], None, None,
        "Chosen for observation then safety margin over 2 other converged plans: it observes "
        "for 12 steps at R_o -55.5, 14.8 higher than the next plan; it keeps 7.25 m of margin, "
        "the same as the next plan."),
    "limits": (
        [_ok(0.01, 9e3, -50.0, 5, 3.0), _ok(0.02, 9e3, -50.0, 5, 12.0),
         _ok(0.0205, 8100.0, -50.0, 5, 12.5), _ok(0.05, 9e3, -50.0, 5, 20.0),
         Solved("max_iterations", _m(0.01, 9e3, -1.0, 5, 30.0), "trust region collapsed", 0.3)],
        ["fuel", "time", "observation", "safety_margin"],
        {"priority": ["fuel", "time"], "limits": {"min_margin_m": 10.0, "max_dv_mps": 0.04},
         "ties": {"fuel_rel": 0.05}, "max_phases": 3}, PRUNING,
        "Chosen for fuel then time over 1 other converged plan: it uses 0.0205 m/s of "
        "delta-v, 0.0005 m/s more than the next plan; it takes 8100 s, 900 s less than the "
        "next plan. Limits: max_dv_mps <= 0.04 m/s excluded 1 of 4 converged plans, "
        "min_margin_m >= 10 m excluded 1 of 4 converged plans; before solving, the intent "
        "allows 120 of the 184 admissible answers (sequence, t_f) (max_phases excluded 64); "
        "binding on the chosen plan: min_margin_m; tie bands: fuel within 5 %."),
    "no_plan": (
        [_ok(0.05, 9e3, -50.0, 5, 3.0), _ok(0.09, 9e3, -50.0, 5, 12.0)],
        ["safety_margin", "fuel", "time", "observation"],
        {"priority": ["safety_margin"], "limits": {"min_margin_m": 15.0, "max_dv_mps": 0.04},
         "max_phases": 3}, PRUNING,
        "no plan satisfies: max_dv_mps <= 0.04 m/s (2 of 2 converged plans miss it), "
        "min_margin_m >= 15 m (2 of 2 converged plans miss it); the closest plan (rank 0) "
        "misses max_dv_mps by 0.01 m/s (0.05 > 0.04); min_margin_m by 12 m (3 < 15). Before "
        "solving, the intent allows 120 of the 184 admissible answers (sequence, t_f) "
        "(max_phases excluded 64)."),
    "none": (
        [Solved("max_iterations", _m(0.01, 9e3, -1.0, 5, 30.0), "violation 0.5", 0.5),
         Solved("infeasible", None, "", math.nan),
         Solved("max_iterations", None, "trust region collapsed", 0.1)],
        ["time", "fuel", "observation", "safety_margin"], None, None,
        "None of the 3 evaluated plans converged; the best attempt (rank 2) ended "
        "max_iterations: trust region collapsed"),
}


def _decision(name: str):
    outs, order, doc, pruning, _ = CASES[name]
    wanted = (Intent.from_json({"schema": "intentguide.intent/1", **doc})
              if doc is not None else None)
    cands = candidates([Proposal(PLAN, r, None) for r in range(len(outs))], outs, wanted,
                       R_KOZ)
    return decision_of(cands, order, wanted, pruning), cands, order, wanted


@pytest.mark.parametrize("name", sorted(CASES))
def test_the_sentence_is_the_stage_s_and_every_claim_checks(name):
    d, cands, order, wanted = _decision(name)
    assert d.reason == CASES[name][4]
    assert d.explanation.text() == d.reason
    assert check(d.explanation, cands, d.chosen, order, wanted) == []


def test_the_claims_hold_the_numbers():
    d, cands, order, wanted = _decision("limits")
    assert d.chosen == 2 and d.explanation.of(Binding) == [Binding(("min_margin_m",))]
    assert d.explanation.of(TieBands) == [TieBands((("fuel", 0.05),))]
    assert d.explanation.of(Pruned) == [Pruned(184, 120, (("max_phases", 64),))]
    assert [x.limit for x in cands[0].misses] == ["min_margin_m"] and cands[1].misses == ()
    assert cands[4].metrics is None and not cands[4].misses  # no verdict without metrics
    n, _, _, _ = _decision("no_plan")
    assert n.chosen is None and not n.satisfied and n.attempt == 0
    (no,) = n.explanation.of(NoPlan)
    assert no.closest_rank == 0 and [x.limit for x in no.misses] == ["max_dv_mps",
                                                                     "min_margin_m"]


@pytest.mark.parametrize("name", ["limits", "no_plan", "none"])
def test_a_changed_claim_is_caught(name):
    d, cands, order, wanted = _decision(name)
    lies = []
    for k, c in enumerate(d.explanation.claims):
        if isinstance(c, Binding):
            lies.append(replace(c, limits=()))
        elif isinstance(c, TieBands):
            continue  # bands only feed the binding claim's check
        elif isinstance(c, NoPlan):
            lies += [replace(c, closest_rank=1), replace(c, unmet=c.unmet[:1])]
        elif isinstance(c, NoneConverged):
            lies += [replace(c, rank=0), replace(c, evaluated=2)]
        else:
            continue
        for lie in lies:
            claims = list(d.explanation.claims)
            claims[k] = lie
            assert check(Explanation(tuple(claims)), cands, d.chosen, order, wanted) != [], lie
    assert lies


def test_a_candidate_holds_its_record():
    c = Candidate(Proposal(PLAN, 3, -1.5), Solved("max_iterations", _m(0.01, 9e3, -1.0, 5, 3.0),
                                                  "", math.nan))
    assert c.metrics is None and not c.converged and c.max_violation == math.inf
    assert c.record() == {"b_seq": ["station_keeping"], "tf_s": 900.0, "rank": 3,
                          "score": -1.5, "status": "max_iterations", "metrics": None,
                          "diagnosis": "max_iterations"}
