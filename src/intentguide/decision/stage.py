"""The decision stage: propose K plans, evaluate each through the waypointer and the SCP,
choose the strict lexicographic best for the intent, explain the choice.

1. Propose (`propose`): the proposer's K ranked plans; rank 0 is always the reasoner's own
   answer, so K = 1 is exactly the paper's single-answer pipeline.
2. Evaluate (`evaluate`): each proposal through the engine's case evaluator, into the
   stage's candidates (proposal, outcome, metrics when converged, limit verdicts).
3. Select (`select.choose`): the strict lexicographic best of the converged candidates,
   observation in the operator reading (zero observation steps is the worst
   observation), under the intent's limits and tie bands; the paper-formula choice is
   reported beside it. None converged: no choice, the best attempt (smallest constraint
   violation) and its diagnosis.
4. Explain (`explain`): the claims of the reason, each recomputable from the candidates'
   numbers, and their sentence.
"""

from __future__ import annotations

import time
from collections.abc import Sequence
from concurrent.futures import Future
from dataclasses import dataclass, field
from typing import Generic

from ..errors import InputError
from ..intent.limits import Admit, Pruning, allowed_answers, broken_rules, with_mission
from ..intent.model import Intent
from ..scenario.admissibility import check_plan
from ..schemas import CANDIDATES_SCHEMA, Candidates, Plan, Scenario
from .evaluate import Candidate, DecisionEngine, OutcomeT, candidates
from .explain import Explanation, explain_choice
from .propose import OperatorPlan, Proposals, Proposer, check_search
from .select import LimitReport, choose, strict_order


@dataclass
class Decision(Generic[OutcomeT]):
    """The decision for one scenario and intent (module docstring): the evaluated
    candidates in proposal-rank order, the choice, its explanation."""

    intent: list[str]
    candidates: list[Candidate[OutcomeT]]
    chosen: int | None            # operator reading; None: none converged or meets limits
    chosen_paper: int | None      # the paper's R_o formula
    attempt: int                  # chosen, else the best attempt (or the closest plan)
    explanation: Explanation
    answers: int | None = None    # admissible answers the proposer scored
    timings_s: dict[str, float] = field(default_factory=dict)
    limits: LimitReport | None = None   # an intent with limits, tie bands or rules

    @property
    def reason(self) -> str:
        """The explanation's sentence (`explain.render`)."""
        return self.explanation.text()

    @property
    def satisfied(self) -> bool:
        """False when converged plans were evaluated but none meets every limit."""
        return self.limits is None or self.limits.satisfied

    @property
    def status(self) -> str:
        return self.candidates[self.attempt].status

    @property
    def diagnosis(self) -> str:
        return self.candidates[self.attempt].diagnosis

    @property
    def trajectory(self) -> OutcomeT:
        """The outcome of the chosen plan (else of the best attempt)."""
        return self.candidates[self.attempt].outcome

    @property
    def plan(self) -> Plan:
        """The chosen plan (else the best attempt's), its reasoning the checked reason."""
        return self.candidates[self.attempt].plan.model_copy(update={"reasoning": self.reason})

    @property
    def rationale(self) -> str:
        """The proposer's own sentence for the chosen plan."""
        return self.candidates[self.attempt].plan.reasoning

    def display_order(self) -> list[int]:
        """Indices of the candidates for a table (the CLI's and the console's): the chosen
        first, then the converged in the strict lexicographic order of the intent (ties at
        float noise decided by the next metric, `select.strict_order`; under limits, those
        that meet them first), then the non-converged by rank."""
        order = strict_order([c.metrics for c in self.candidates], self.intent)
        if self.limits is not None:  # the plans that meet every limit first
            order = ([i for i in order if not self.candidates[i].misses]
                     + [i for i in order if self.candidates[i].misses])
        if self.chosen in order:
            order = [self.chosen] + [i for i in order if i != self.chosen]
        return order + [i for i in range(len(self.candidates)) if i not in order]

    def candidates_json(self) -> Candidates:
        """candidates.json (intentguide.candidates/1): every candidate's record."""
        return Candidates.model_validate({
            "schema": CANDIDATES_SCHEMA, "intent": self.intent, "chosen": self.chosen,
            "candidates": [c.record() for c in self.candidates]})


def decision_of(cands: list[Candidate[OutcomeT]], intent: Sequence[str],
                wanted: Intent | None = None, pruning: Pruning | None = None,
                answers: int | None = None, timings_s: dict[str, float] | None = None
                ) -> Decision[OutcomeT]:
    """Select and explain among evaluated candidates (module docstring, 3.-4.)."""
    order = list(intent)
    choice = choose(cands, order, wanted, pruning)
    why = explain_choice(cands, choice, order, wanted, pruning)
    return Decision(order, cands, choice.chosen, choice.paper, choice.attempt, why, answers,
                    dict(timings_s or {}), choice.limits)


def single_decision(scenario: Scenario, plan: Plan, trajectory: OutcomeT,
                    intent: Sequence[str], wanted: Intent | None = None
                    ) -> Decision[OutcomeT]:
    """The Decision of the operator's one plan evaluated elsewhere (`propose.OperatorPlan`);
    `wanted`: the intent whose measured limits it must meet."""
    proposer: Proposer = OperatorPlan(plan)
    got = proposer.propose(scenario, intent, 1)
    return decision_of(candidates(got.proposals, [trajectory], wanted, scenario.r_koz_m),
                       intent, wanted)


def check_plan_rules(scenario: Scenario, plan: Plan, wanted: Intent) -> None:
    """InputError naming the first of the intent's rules (known before solving) that an
    operator's plan breaks (`intent.limits.broken_rules`)."""
    spec = check_plan(scenario, plan)
    broken = broken_rules(wanted, spec, round(plan.tf_s / scenario.dt_s), scenario.dt_s)
    if broken:
        raise InputError(f"intent.{broken[0]}", "the given plan breaks it "
                         f"({', '.join(plan.b_seq)}, t_f {plan.tf_s:g} s)")


def decide(scenario: Scenario, intent: Sequence[str], proposer: Proposer,
           engine: DecisionEngine[OutcomeT], k: int, wanted: Intent | None = None
           ) -> Decision[OutcomeT]:
    """Propose k, evaluate, select, explain (module docstring); the scenario's intent is
    set to `intent`. Non-convergence is a status of the Decision, not an error. `wanted`:
    the operator's intent file: its mission replaces the scenario's, its rules known
    before solving prune the proposals (InputError naming the rule when no admissible
    answer is left), its measured limits and tie bands act in the selection."""
    check_search(k)
    intent = list(intent)
    admit: Admit | None = None
    pruning: Pruning | None = None
    if wanted is not None:
        scenario = with_mission(scenario, wanted)
        if wanted.restricts_plans():
            admit, pruning = allowed_answers(scenario, wanted)
    scenario = scenario.model_copy(update={"intent": intent})
    started: dict[int, Future[OutcomeT]] = {}

    def first(plan: Plan) -> None:  # proposal 0 runs in a worker while the rest are ranked
        check_plan(scenario, plan)
        started[0] = engine.submit(scenario, plan)

    t0 = time.perf_counter()
    try:
        got: Proposals = proposer.propose(
            scenario, intent, k, on_first=first if engine.parallel and k > 1 else None,
            admit=admit)
        propose_s = time.perf_counter() - t0
        for p in got.proposals:  # admissible by construction for the shipped proposers
            check_plan(scenario, p.plan)
    except BaseException:
        for f in started.values():
            f.cancel()
        raise
    t1 = time.perf_counter()
    outcomes = engine.evaluate(scenario, [p.plan for p in got.proposals], started)
    t2 = time.perf_counter()
    dec = decision_of(candidates(got.proposals, outcomes, wanted, scenario.r_koz_m), intent,
                      wanted, pruning, got.answers)
    t3 = time.perf_counter()
    dec.timings_s = {"propose_s": propose_s, "evaluate_s": t2 - t1, "select_s": t3 - t2,
                     "total_s": propose_s + (t3 - t1)}
    return dec


