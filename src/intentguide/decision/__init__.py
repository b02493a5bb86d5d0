"""The decision stage, in the order it runs (docs/CONCEPTS.md, "Intent"):

- `propose`: the `Proposer` protocol every reasoner implements (the neural and heuristic
  reasoners, the operator's plan), its ranked `Proposal`s;
- `evaluate`: the case evaluator and its engine (serial or a process pool), the stage's
  one `Candidate` type (proposal, outcome, metrics when converged, limit verdicts);
- `select`: the strict lexicographic best (operator and paper readings of observation),
  the best attempt, and `choose` under an intent's limits and tie bands;
- `explain`: the reason as structured claims, its sentence (`render`) and the check of
  every claim against the candidates (`check`);
- `stage`: `decide` (propose, evaluate, select, explain) and its `Decision`.
"""

from .evaluate import Candidate, DecisionEngine, Outcome, Solved
from .explain import Explanation, check, render
from .propose import OperatorPlan, Proposal, Proposals, Proposer
from .select import Choice, LimitReport, choose, strict_best
from .stage import Decision, decide, single_decision

__all__ = [
    "Candidate", "Choice", "Decision", "DecisionEngine", "Explanation", "LimitReport",
    "OperatorPlan", "Outcome", "Proposal", "Proposals", "Proposer", "Solved", "check",
    "choose", "decide", "render", "single_decision", "strict_best",
]
