"""Select: the strict lexicographic best (interfaces.md, "Metrics": a plan wins a metric
when it beats every other converged plan on it, strict comparison, no tolerance; the
tolerance reading of `metrics.ranking` is the tables' second reading). The rule of the
decision stage, of the SCP stage's choice between its moved and pinned waypoints and of
the reasoning labels (`learning.reasoning.annotate`).

The rule reads scores: the metrics of each candidate, None for one that did not converge
(`scored` makes them from typed outcomes or their records: candidates.json entries, the
evaluation tables' rows, the reasoning rollouts' candidates).

Ties at float noise: metric values equal to within a relative TIE_REL (`tied`) are equal,
and the next metric of the intent decides (the same quantity computed along two plans,
e.g. the margin of a shared start state, differs in its last bits).

Two readings of the observation metric R_o (interfaces.md, "Metrics"):
- "paper": R_o as the paper writes it, higher is better, 0 when no node enters the
  observation sphere: a plan that never observes scores the best possible value;
- "operator": the same, except that a plan with zero observation steps has the WORST
  observation (-inf), so the operator-facing choice never prefers not observing.
The decision stage chooses with "operator" and reports the "paper" choice beside it.

None converged: no choice; the best attempt is the smallest final constraint violation
(`best_attempt`).

`choose` is the decision stage's selection of evaluated candidates (`evaluate.Candidate`)
under the operator's intent (docs/CONCEPTS.md, "Limits"): the measured limits filter the
converged plans (each candidate's verdicts), the tie bands widen the lexicographic ties, a
limit binds the chosen plan when without it the choice would differ; when no converged
plan meets every limit there is no choice and the attempt is the closest plan (smallest
sum of relative misses).
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

from ..errors import InputError
from ..intent.limits import Pruning
from ..intent.model import Intent
from ..metrics.ranking import METRIC_KEYS, converged, metrics_of
from ..vocab import METRICS
from .evaluate import Candidate

Metrics = Mapping[str, Any]
"""A candidate's metrics (`metrics.compute.compute_metrics` keys)."""
Scores = Sequence[Metrics | None]
"""The metrics of each candidate, None for one that did not converge."""

OBSERVATION_READINGS = ("operator", "paper")
TIE_REL = 1e-9
"""Relative difference within which two values of a metric are a tie (module docstring)."""


def scored(candidates: Iterable[Any]) -> list[Metrics | None]:
    """The scores of typed outcomes (status, metrics) or their records (dicts with
    "status" and "metrics"): the metrics of a converged one, else None."""
    return [metrics_of(c) if converged(c) else None for c in candidates]


def tied(a: float, b: float) -> bool:
    """a and b equal to within a relative TIE_REL (equal infinities too)."""
    return a == b or math.isclose(a, b, rel_tol=TIE_REL, abs_tol=0.0)


def oriented(metrics: Metrics, metric: str, observation: str = "operator") -> float:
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


def _check_intent(intent: Sequence[str]) -> None:
    if sorted(intent) != sorted(METRICS):
        raise InputError("intent", f"expected a permutation of {', '.join(METRICS)}")


def strict_best(scores: Scores, intent: Sequence[str], observation: str = "operator",
                exclude: int | None = None, among: Sequence[int] | None = None,
                bands: Mapping[str, float] | None = None) -> int | None:
    """Index of the strict lexicographic best converged candidate (values `tied` on a
    metric are decided by the next one), ties after every metric to the lowest index;
    None if none converged. `exclude`: an index left out (the runner-up is the best
    without the chosen); `among`: only these indices (the plans that meet an intent's
    limits); `bands`: per-metric tie bands (`in_band`)."""
    _check_intent(intent)
    pool = range(len(scores)) if among is None else among
    alive = [i for i in pool if scores[i] is not None and i != exclude]
    return _best(scores, alive, intent, observation, bands)


def in_band(value: float, best: float, band: float) -> bool:
    """value counts as equal to the best within a relative tie band (an intent's
    `ties`: "fuel within 5 % counts as equal"), or `tied` at float noise."""
    if tied(value, best):
        return True
    return band > 0.0 and math.isfinite(best) and value >= best - band * abs(best)


def _best(scores: Scores, alive: list[int], intent: Sequence[str], observation: str,
          bands: Mapping[str, float] | None = None) -> int | None:
    for m in intent:
        if len(alive) <= 1:
            break
        value = {i: oriented(_metrics(scores, i), m, observation) for i in alive}
        best = max(value.values())
        band = float((bands or {}).get(m, 0.0))
        alive = [i for i in alive if in_band(value[i], best, band)]
    return alive[0] if alive else None


def _metrics(scores: Scores, i: int) -> Metrics:
    m = scores[i]
    assert m is not None  # only converged candidates are compared
    return m


def strict_order(scores: Scores, intent: Sequence[str], observation: str = "operator"
                 ) -> list[int]:
    """The converged candidates' indices in selection order: the strict_best, then the
    strict_best of the rest, and so on."""
    _check_intent(intent)
    rest = [i for i, m in enumerate(scores) if m is not None]
    out = []
    while rest:
        i = _best(scores, rest, intent, observation)
        assert i is not None
        out.append(i)
        rest.remove(i)
    return out


def best_attempt(violations: Sequence[float | None]) -> int | None:
    """When none converged: the attempt with the smallest final constraint violation (the
    solver's max_violation; missing or non-finite counts as worst), ties to the lowest
    index; None for no candidates."""
    if not violations:
        return None

    def key(i: int) -> tuple[float, int]:
        v = violations[i]
        return (float(v) if isinstance(v, (int, float)) and math.isfinite(v) else math.inf, i)

    return min(range(len(violations)), key=key)


@dataclass(frozen=True)
class LimitReport:
    """The limits' part of a choice: whether it meets every limit, how many converged
    plans each measured limit excluded (in the intent's order) of how many converged, the
    limits that bind the chosen plan and the tie bands (metric -> relative band)."""

    satisfied: bool
    excluded: dict[str, int] = field(default_factory=dict)
    converged: int = 0
    binding: tuple[str, ...] = ()
    bands: dict[str, float] = field(default_factory=dict)


@dataclass(frozen=True)
class Choice:
    """What `choose` selected: the chosen candidate (operator reading; None when none
    converged or none meets every limit), the paper reading's choice, the attempt (the
    chosen, else the best attempt or the closest plan) and the limits' report (an intent
    with limits, tie bands or rules)."""

    chosen: int | None
    paper: int | None
    attempt: int
    limits: LimitReport | None = None


def choose(cands: Sequence[Candidate[Any]], order: Sequence[str],
           wanted: Intent | None = None, pruning: Pruning | None = None) -> Choice:
    """The choice among evaluated candidates (module docstring); a plain metric order
    (`Intent.is_plain`, no pruning) selects exactly as the strict lexicographic best."""
    if not cands:
        raise ValueError("no candidates to choose from")
    scores = [c.metrics for c in cands]
    paper = strict_best(scores, order, "paper")
    conv = [i for i, c in enumerate(cands) if c.converged]
    plain = wanted is None or (wanted.is_plain() and pruning is None)
    chosen = strict_best(scores, order, "operator") if plain else None
    if not conv or (plain and chosen is None):
        attempt = best_attempt([c.max_violation for c in cands])
        assert attempt is not None
        return Choice(None, paper, attempt)
    if plain:
        assert chosen is not None
        return Choice(chosen, paper, chosen)
    assert wanted is not None
    limits = list(wanted.measured_limits())
    excluded = {k: sum(any(x.limit == k for x in cands[i].misses) for i in conv)
                for k in limits}
    bands = {m: wanted.ties.band(m) for m in METRICS}
    ok = [i for i in conv if not cands[i].misses]
    if not ok:
        closest = min(conv, key=lambda i: (sum(x.relative for x in cands[i].misses), i))
        return Choice(None, paper, closest, LimitReport(False, excluded, len(conv), (), bands))
    chosen = strict_best(scores, order, among=ok, bands=bands)
    assert chosen is not None
    binding = tuple(k for k in limits  # a limit binds when, without it, the choice differs
                    if strict_best(scores, order, bands=bands, among=[
                        i for i in conv if all(x.limit == k for x in cands[i].misses)])
                    != chosen)
    return Choice(chosen, paper, chosen,
                  LimitReport(True, excluded, len(conv), binding, bands))
