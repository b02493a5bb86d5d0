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
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from typing import Any

from ..errors import InputError
from ..vocab import METRICS
from .ranking import METRIC_KEYS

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


def _converged(c: Mapping[str, Any]) -> bool:
    return c.get("status") == "converged" and c.get("metrics") is not None


def strict_best(candidates: Sequence[Mapping[str, Any]], intent: Sequence[str],
                observation: str = "operator", exclude: int | None = None) -> int | None:
    """Index of the strict lexicographic best converged candidate (dicts with "status"
    and "metrics"), ties after every metric to the lowest index; None if none converged.
    `exclude`: an index left out (the runner-up is the best without the chosen)."""
    if sorted(intent) != sorted(METRICS):
        raise InputError("intent", f"expected a permutation of {', '.join(METRICS)}")
    alive = [i for i, c in enumerate(candidates) if _converged(c) and i != exclude]
    for m in intent:
        if len(alive) <= 1:
            break
        best = max(oriented(candidates[i]["metrics"], m, observation) for i in alive)
        alive = [i for i in alive if oriented(candidates[i]["metrics"], m, observation) == best]
    return alive[0] if alive else None
