"""Selection of the decision stage: the strict lexicographic best (`metrics.selection`,
shared with the reasoning labels) and, when none converged, the best attempt."""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from typing import Any

from ..metrics.selection import OBSERVATION_READINGS, oriented, strict_best

__all__ = ["OBSERVATION_READINGS", "best_attempt", "oriented", "strict_best"]


def best_attempt(candidates: Sequence[Mapping[str, Any]]) -> int | None:
    """When none converged: the attempt with the smallest final constraint violation
    (solver's max_violation; missing or non-finite counts as worst), ties to the lowest
    index; None for no candidates."""
    if not candidates:
        return None

    def violation(c: Mapping[str, Any]) -> float:
        v = (c.get("solver") or {}).get("max_violation")
        return float(v) if isinstance(v, (int, float)) and math.isfinite(v) else math.inf

    return min(range(len(candidates)), key=lambda i: (violation(candidates[i]), i))
