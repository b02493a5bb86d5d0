"""The decision under an intent's limits (docs/CONCEPTS.md, "Limits"): the measured
limits filter the converged plans (`intent.limits.misses`), the tie bands widen the
lexicographic ties, and the explanation says which limit excluded how many plans and
which limits bind the chosen one (without that limit the choice would differ). When no
converged plan meets every limit there is no choice: the reason starts "no plan
satisfies:" and names the closest plan (smallest sum of relative misses) and by how much it
misses each limit."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field

from ..intent.limits import Miss, Pruning, misses
from ..intent.model import Intent
from ..metrics.ranking import converged, metrics_of
from ..vocab import METRICS
from .explain import explain
from .selection import Candidate, strict_best

NO_PLAN = "no plan satisfies"
"""The head of the reason when no converged plan meets every limit."""


@dataclass
class LimitReport:
    """The limits' part of a decision: whether the choice meets every limit, the misses of
    each converged candidate (index -> misses), the exclusions per limit, the limits that
    bind the chosen plan and the sentence that says so."""

    satisfied: bool
    misses: dict[int, list[Miss]] = field(default_factory=dict)
    excluded: dict[str, int] = field(default_factory=dict)
    binding: list[str] = field(default_factory=list)
    note: str = ""


def _bands(intent: Intent) -> dict[str, float]:
    return {m: intent.ties.band(m) for m in METRICS}


def select_within(candidates: Sequence[Candidate], order: Sequence[str], intent: Intent,
                  r_koz_m: float, pruning: Pruning | None, ranks: Sequence[int]
                  ) -> tuple[int, str, LimitReport] | None:
    """(chosen, reason, report) of converged candidates under the intent's limits and tie
    bands; None when none converged (the caller's best-attempt rule applies)."""
    conv = [i for i, c in enumerate(candidates) if converged(c)]
    if not conv:
        return None
    miss = {i: misses(intent, metrics_of(candidates[i]), r_koz_m) for i in conv}
    ok = [i for i in conv if not miss[i]]
    limits = list(intent.measured_limits())
    excluded = {k: sum(any(x.limit == k for x in miss[i]) for i in conv) for k in limits}
    pre = pruning.note() if pruning is not None else ""
    bands = _bands(intent)
    if not ok:
        closest = min(conv, key=lambda i: (sum(x.relative for x in miss[i]), i))
        unmet = [k for k in limits if excluded[k]]
        head = ", ".join(f"{k} {_bound(intent, k)} ({excluded[k]} of {len(conv)} converged "
                         f"plans miss it)" for k in unmet)
        reason = (f"{NO_PLAN}: {head}; the closest plan (rank {ranks[closest]}) misses "
                  + "; ".join(x.text() for x in miss[closest]) + ".")
        if pre:
            reason += f" Before solving, {pre}."
        return closest, reason, LimitReport(False, miss, excluded, [], reason)
    chosen = strict_best(candidates, order, among=ok, bands=bands)
    assert chosen is not None
    sub = [candidates[i] for i in ok]
    reason = explain(sub, ok.index(chosen), order)
    binding = []
    for k in limits:  # a limit binds when, without it, the choice would differ
        without = [i for i in conv if all(x.limit == k for x in miss[i])]
        if strict_best(candidates, order, among=without, bands=bands) != chosen:
            binding.append(k)
    parts = []
    if limits:
        parts.append("Limits: " + ", ".join(
            f"{k} {_bound(intent, k)} excluded {excluded[k]} of {len(conv)} converged plans"
            for k in limits))
    if pre:
        parts.append(f"before solving, {pre}")
    if binding:
        parts.append("binding on the chosen plan: " + ", ".join(binding))
    elif limits:
        parts.append("none binds the chosen plan")
    if any(bands.values()):
        parts.append("tie bands: " + ", ".join(f"{m} within {100 * b:g} %"
                                               for m, b in bands.items() if b))
    note = "; ".join(parts)
    if note:
        reason += f" {note[0].upper()}{note[1:]}."
    return chosen, reason, LimitReport(True, miss, excluded, binding, note)


def _bound(intent: Intent, key: str) -> str:
    v = intent.limits.given()[key]
    unit = {"max_dv_mps": " m/s", "min_margin_m": " m", "min_range_m": " m",
            "min_observation_steps": " steps"}[key]
    return f"{'<=' if key.startswith('max') else '>='} {v:g}{unit}"
