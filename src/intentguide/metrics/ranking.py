"""Lexicographic ranking by intent and the win counts of the paper's end-to-end table
(paper, "End-to-end evaluation", Table "End-to-end performance"; docs/CONCEPTS.md, "Intent").

A candidate is a typed solve outcome with attributes `status` and `metrics`
(`metrics.trajectory.MeasuredSolution`, `data.case.CaseResult`) or its record, a dict with
keys "status" and "metrics" (a candidates.json entry, a trajectory JSON dict); only status
"converged" counts. A candidate beats another on a metric only by more than
that metric's tolerance.

Win counts: the chosen trajectory of a scenario is compared with the alternatives from
the same input. It wins metric m when it is converged and beats every converged
alternative on m (alternatives that did not converge count as beaten). With top1 / top2
the wins on the first / second intent metric, the paper's "dual-metric win" ("two out of
two prioritized metrics") is top1 and top2, and its "single-metric win" ("one out of
two") is read as exactly one of them, so the two rates are disjoint.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

from ..astro.constants import DT_S
from ..errors import InputError
from ..vocab import METRICS

TOLERANCES: dict[str, float] = {
    "fuel": 0.01,            # m/s
    "time": DT_S,            # s: one step
    "observation": 1.0,      # R_o units (m per step)
    "safety_margin": 5.0,    # m
}
METRIC_KEYS: dict[str, tuple[str, int]] = {
    "fuel": ("fuel_mps", -1),                  # lower is better
    "time": ("time_s", -1),                    # lower is better
    "observation": ("observation", +1),        # higher is better
    "safety_margin": ("safety_margin_m", +1),  # higher is better
}
"""metric name -> (key in the metrics dict, sense: +1 higher is better, -1 lower)."""


def is_outcome(c: Any) -> bool:
    """True for a typed solve outcome (attributes status and metrics), not a record."""
    return not isinstance(c, Mapping) and hasattr(c, "status") and hasattr(c, "metrics")


def status_of(c: Any) -> str | None:
    """The status of a candidate (module docstring)."""
    return c.status if is_outcome(c) else c.get("status")


def metrics_of(c: Any) -> Any:
    """The metrics of a candidate (module docstring); None when it has none."""
    return c.metrics if is_outcome(c) else c.get("metrics")


def _metrics(c: Any) -> Mapping[str, Any]:
    """The metrics mapping of a candidate (module docstring), a metrics dict, or a
    pydantic model."""
    if is_outcome(c) and not hasattr(c, "model_dump"):
        c = {"metrics": c.metrics}
    if hasattr(c, "model_dump"):
        c = c.model_dump()
    if isinstance(c, Mapping) and "metrics" in c:
        c = c["metrics"]
        if hasattr(c, "model_dump"):
            c = c.model_dump()
    if not isinstance(c, Mapping):
        raise TypeError(f"expected a candidate or metrics mapping, got {type(c).__name__}")
    return c


def converged(c: Any) -> bool:
    """True for a candidate whose status is "converged" and that has metrics."""
    if c is None:
        return False
    if hasattr(c, "model_dump"):
        c = c.model_dump()
    return status_of(c) == "converged" and metrics_of(c) is not None


def score(c: Any, metric: str) -> float:
    """Value of `metric` oriented so that higher is better (sense * value)."""
    key, sense = METRIC_KEYS[_check_metric(metric)]
    return sense * float(_metrics(c)[key])


def _check_metric(m: str) -> str:
    if m not in METRIC_KEYS:
        raise InputError("intent", f"unknown metric {m!r} (expected one of "
                         f"{', '.join(METRICS)})")
    return m


def beats(a: Any, b: Any, metric: str) -> bool:
    """a better than b on `metric` by more than its tolerance (candidates or metric dicts)."""
    return score(a, metric) - score(b, metric) > TOLERANCES[_check_metric(metric)]


def lexicographic_best(candidates: Sequence[Any], intent: Sequence[str]) -> int | None:
    """Index of the best converged candidate by intent, or None if none converged.

    For each metric in intent order, keep the remaining candidates within tolerance of the
    best remaining one; ties after all metrics go to the lowest index.
    """
    for m in intent:
        _check_metric(m)
    alive = [i for i, c in enumerate(candidates) if converged(c)]
    if not alive:
        return None
    for m in intent:
        best = max(score(candidates[i], m) for i in alive)
        alive = [i for i in alive if best - score(candidates[i], m) <= TOLERANCES[m]]
    return alive[0]


def wins_metric(chosen: Any, alternatives: Sequence[Any], metric: str) -> bool:
    """chosen is converged and beats every converged alternative on metric."""
    if not converged(chosen):
        return False
    return all(beats(chosen, a, metric) for a in alternatives if converged(a))


def win_flags(chosen: Any, alternatives: Sequence[Any], intent: Sequence[str]
              ) -> tuple[bool, bool]:
    """(top1_win, top2_win): wins on the first and second intent metrics."""
    if len(intent) < 2:
        raise InputError("intent", "needs at least two metrics")
    return (wins_metric(chosen, alternatives, intent[0]),
            wins_metric(chosen, alternatives, intent[1]))


def dual_win(top1: bool, top2: bool) -> bool:
    """Paper's dual-metric win: both top-2 intent metrics won."""
    return top1 and top2


def single_win(top1: bool, top2: bool) -> bool:
    """Paper's single-metric win, read as exactly one of the top-2 intent metrics won."""
    return top1 != top2


def win_summary(chosen: Any, alternatives: Sequence[Any], intent: Sequence[str]
                ) -> dict[str, bool]:
    """{top1_win, top2_win, dual_win, single_win} of one scenario."""
    t1, t2 = win_flags(chosen, alternatives, intent)
    return {"top1_win": t1, "top2_win": t2, "dual_win": dual_win(t1, t2),
            "single_win": single_win(t1, t2)}
