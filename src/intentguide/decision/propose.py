"""Propose: the plans the decision stage evaluates, ranked by their proposer.

Every reasoner is a `Proposer`: `propose(scenario, intent, k, on_first=..., admit=...)`
returns its k ranked `Proposals`, rank 0 always the plan the reasoner answers alone, so
K = 1 is exactly the paper's single-answer pipeline. The shipped proposers:
- the neural reasoner (`learning.reasoning.reasoner.NeuralReasoner`): the top K admissible
  answers by the model's log-likelihood (`learning.reasoning.propose`);
- the heuristic reasoner (`pipeline.stages.HeuristicReasoner`): the first K distinct
  random admissible plans of its one seeded stream;
- the operator's plan (`OperatorPlan`): that one plan, K = 1.

`on_first(plan)`: a proposer that has proposal 0 before it ranks the rest calls it once
with that plan (the neural reasoner: its greedy answer is decoded before the admissible
set is scored), so that the caller can start evaluating it meanwhile; the proposals do
not depend on it. `admit`: an intent's answer filter (`intent.limits.AnswerFilter`): the
proposer proposes only answers it allows, or raises InputError `intent` when it cannot.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Protocol

from ..errors import InputError
from ..intent.limits import Admit
from ..schemas import Plan, Scenario

OnFirst = Callable[[Plan], None]
"""Called with proposal 0 as soon as the proposer has it (module docstring)."""


@dataclass(frozen=True)
class Proposal:
    """One ranked answer: the plan, its rank (0 best), its score (log-likelihood [nats]
    for the neural reasoner, None for the heuristic one and the operator's plan)."""

    plan: Plan
    rank: int
    score: float | None


@dataclass
class Proposals:
    """A proposer's ranked proposals, the number of admissible answers it scored (None
    when it scores none) and its costs [s] (decoding and scoring, the neural reasoner)."""

    proposals: list[Proposal]
    answers: int | None = None
    decode_s: float = 0.0
    score_s: float = 0.0


class Proposer(Protocol):
    """What the decision stage asks of a reasoner (module docstring)."""

    @property
    def name(self) -> str: ...

    def propose(self, scenario: Scenario, intent: Sequence[str], k: int, *,
                on_first: OnFirst | None = None, admit: Admit | None = None
                ) -> Proposals: ...


def check_search(k: object) -> int:
    """k as the number of proposals; InputError `search` unless a positive integer."""
    if isinstance(k, bool) or not isinstance(k, int) or k < 1:
        raise InputError("search", f"must be a positive integer (got {k!r})")
    return k


def single(name: str, plan: Plan, k: int, admit: Admit | None) -> Proposals:
    """The proposals of a proposer with one answer (`plan`): K = 1 only (InputError
    `search` otherwise), and no answer filter (InputError `intent`)."""
    if k != 1:
        raise InputError("search", f"reasoner {name!r} proposes one plan: use `search` 1")
    if admit is not None:
        raise InputError("intent", f"reasoner {name!r} cannot restrict its answer to the "
                         "intent's rules")
    return Proposals([Proposal(plan, 0, None)])


@dataclass(frozen=True)
class OperatorPlan:
    """The operator's plan as a proposer: that one plan (K = 1, `single`)."""

    plan: Plan
    name: str = "operator"

    def propose(self, scenario: Scenario, intent: Sequence[str], k: int, *,
                on_first: OnFirst | None = None, admit: Admit | None = None
                ) -> Proposals:
        del scenario, intent, on_first
        return single(self.name, self.plan, check_search(k), admit)
