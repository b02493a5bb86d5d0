"""Strict lexicographic selection (the decision stage, `pipeline.selection`, and the
reasoning labels, `learning.reasoning.annotate`) (interfaces.md, "Metrics": a plan
wins a metric when it beats every other converged plan on it, strict comparison, no
tolerance; the tolerance reading of `metrics.ranking` is the tables' second reading).

Two readings of the observation metric R_o (interfaces.md, "Metrics"):
- "paper": R_o as the paper writes it, higher is better, 0 when no node enters the
  observation sphere: a plan that never observes scores the best possible value;
- "operator": the same, except that a plan with zero observation steps has the WORST
  observation (-inf), so the operator-facing choice never prefers not observing.
The decision stage chooses with "operator" and reports the "paper" choice beside it.

A candidate is a typed solve outcome (`Outcome`: what the decision stage evaluates) or its
record, a dict with "status", "metrics" and "solver" (candidates.json entries, the
evaluation tables' rows, the reasoning rollouts' candidates; `metrics.ranking`).
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from typing import Any, Protocol

from ..errors import InputError
from ..vocab import METRICS
from .ranking import METRIC_KEYS, converged, metrics_of


class Outcome(Protocol):
    """A typed solve outcome: `metrics.trajectory.MeasuredSolution` (the SCP stage),
    `data.case.CaseResult` (the one case runner)."""

    @property
    def status(self) -> str: ...

    @property
    def metrics(self) -> Mapping[str, Any] | None: ...

    @property
    def diagnosis(self) -> str: ...

    @property
    def max_violation(self) -> float: ...


OBSERVATION_READINGS = ("operator", "paper")


def oriented(metrics: Mapping[str, Any], metric: str, observation: str = "operator"
             ) -> float:
    """Value of `metric` oriented so that higher is better (`ranking.METRIC_KEYS` sense),
    with the observation reading of the module docstring."""
    if observation not in OBSERVATION_READINGS:
        raise InputError("observation", f"unknown reading {observation!r} (expected one of "
                         f"{', '.join(OBSERVATION_READINGS)})")
    key, sense = METRIC_KEYS[metric]
    if metric == "observation" and observation == "operator" and \
            int(metrics.get("observation_steps", 0)) == 0:
        return -math.inf
    return sense * float(metrics[key])


Candidate = Outcome | Mapping[str, Any]
"""A typed outcome or its record (module docstring)."""


def strict_best(candidates: Sequence[Candidate], intent: Sequence[str],
                observation: str = "operator", exclude: int | None = None) -> int | None:
    """Index of the strict lexicographic best converged candidate, ties after every
    metric to the lowest index; None if none converged. `exclude`: an index left out (the
    runner-up is the best without the chosen)."""
    if sorted(intent) != sorted(METRICS):
        raise InputError("intent", f"expected a permutation of {', '.join(METRICS)}")
    alive = [i for i, c in enumerate(candidates) if converged(c) and i != exclude]
    for m in intent:
        if len(alive) <= 1:
            break
        best = max(oriented(metrics_of(candidates[i]), m, observation) for i in alive)
        alive = [i for i in alive if oriented(metrics_of(candidates[i]), m, observation) == best]
    return alive[0] if alive else None
