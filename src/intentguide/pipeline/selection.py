"""Selection of the decision stage: the strict lexicographic best (`metrics.selection`,
shared with the reasoning labels) and, when none converged, the best attempt.

A candidate is a typed solve outcome (`Outcome`) or its record, a dict with "status",
"metrics" and "solver" (`metrics.selection`)."""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence

from ..metrics.selection import (
    OBSERVATION_READINGS,
    Candidate,
    Outcome,
    oriented,
    strict_best,
    strict_order,
    tied,
)

__all__ = ["OBSERVATION_READINGS", "Candidate", "Outcome", "best_attempt", "max_violation_of",
           "oriented", "strict_best", "strict_order", "tied"]


def max_violation_of(c: Candidate) -> float:
    """The solver's final constraint violation of a candidate; missing or non-finite: inf."""
    v = (c.get("solver") or {}).get("max_violation") if isinstance(c, Mapping) else c.max_violation
    return float(v) if isinstance(v, (int, float)) and math.isfinite(v) else math.inf


def best_attempt(candidates: Sequence[Candidate]) -> int | None:
    """When none converged: the attempt with the smallest final constraint violation
    (solver's max_violation; missing or non-finite counts as worst), ties to the lowest
    index; None for no candidates."""
    if not candidates:
        return None
    return min(range(len(candidates)), key=lambda i: (max_violation_of(candidates[i]), i))
