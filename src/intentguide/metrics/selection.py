"""Strict lexicographic selection (the decision stage, `pipeline.selection`, and the
reasoning labels, `learning.reasoning.annotate`) (interfaces.md, "Metrics": a plan
wins a metric when it beats every other converged plan on it, strict comparison, no
tolerance; the tolerance reading of `metrics.ranking` is the tables' second reading).

Ties at float noise: metric values equal to within a relative TIE_REL (`tied`) are equal,
and the next metric of the intent decides (the same quantity computed along two plans,
e.g. the margin of a shared start state, differs in its last bits).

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
TIE_REL = 1e-9
"""Relative difference within which two values of a metric are a tie (module docstring)."""


def tied(a: float, b: float) -> bool:
    """a and b equal to within a relative TIE_REL (equal infinities too)."""
    return a == b or math.isclose(a, b, rel_tol=TIE_REL, abs_tol=0.0)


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
                observation: str = "operator", exclude: int | None = None,
                among: Sequence[int] | None = None,
                bands: Mapping[str, float] | None = None) -> int | None:
    """Index of the strict lexicographic best converged candidate (values `tied` on a
    metric are decided by the next one), ties after every metric to the lowest index;
    None if none converged. `exclude`: an index left out (the runner-up is the best
    without the chosen); `among`: only these indices (the plans that meet an intent's
    limits); `bands`: per-metric tie bands (`in_band`)."""
    if sorted(intent) != sorted(METRICS):
        raise InputError("intent", f"expected a permutation of {', '.join(METRICS)}")
    pool = range(len(candidates)) if among is None else among
    alive = [i for i in pool if converged(candidates[i]) and i != exclude]
    return _best(candidates, alive, intent, observation, bands)


def in_band(value: float, best: float, band: float) -> bool:
    """value counts as equal to the best within a relative tie band (an intent's
    `ties`: "fuel within 5 % counts as equal"), or `tied` at float noise."""
    if tied(value, best):
        return True
    return band > 0.0 and math.isfinite(best) and value >= best - band * abs(best)


def _best(candidates: Sequence[Candidate], alive: list[int], intent: Sequence[str],
          observation: str, bands: Mapping[str, float] | None = None) -> int | None:
    for m in intent:
        if len(alive) <= 1:
            break
        value = {i: oriented(metrics_of(candidates[i]), m, observation) for i in alive}
        best = max(value.values())
        band = float((bands or {}).get(m, 0.0))
        alive = [i for i in alive if in_band(value[i], best, band)]
    return alive[0] if alive else None


def strict_order(candidates: Sequence[Candidate], intent: Sequence[str],
                 observation: str = "operator") -> list[int]:
    """The converged candidates' indices in selection order: the strict_best, then the
    strict_best of the rest, and so on."""
    if sorted(intent) != sorted(METRICS):
        raise InputError("intent", f"expected a permutation of {', '.join(METRICS)}")
    rest = [i for i, c in enumerate(candidates) if converged(c)]
    out = []
    while rest:
        i = _best(candidates, rest, intent, observation)
        assert i is not None
        out.append(i)
        rest.remove(i)
    return out
