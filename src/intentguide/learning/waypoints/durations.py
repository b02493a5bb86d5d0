"""Integer durations from predicted shares of t_f: in their windows, summing exactly to N.

`project_durations(shares, windows, n)` returns the integer vector d closest to the
continuous target t = shares * n in the squared distance sum_k (d_k - t_k)^2, subject to
lo_k <= d_k <= hi_k and sum_k d_k = n. The objective is separable and convex, so the
greedy marginal allocation is exact: start from d = lo and hand out the n - sum(lo)
remaining steps one at a time to the slot with the largest marginal gain t_k - d_k - 1/2
among those below their upper bound (ties: the lowest slot index). It needs
sum(lo) <= n <= sum(hi), which every admissible plan satisfies (`check_plan`).
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np


def project_durations(shares: Sequence[float] | np.ndarray,
                      windows: Sequence[tuple[int, int]], n: int) -> list[int]:
    """Integer durations in `windows` summing to n, closest to shares * n (module docstring).

    shares are normalised to sum 1 (non-negative, at least one positive; uniform if all
    are zero). ValueError if no integer tuple in the windows sums to n.
    """
    s = np.asarray(shares, dtype=float)
    if s.ndim != 1 or s.size != len(windows) or s.size == 0:
        raise ValueError(f"expected one share per window, got {s.shape} for "
                         f"{len(windows)} windows")
    if not np.all(np.isfinite(s)) or np.any(s < 0.0):
        raise ValueError("shares must be finite and non-negative")
    s = s / s.sum() if s.sum() > 0 else np.full(s.size, 1.0 / s.size)
    lo = np.array([int(a) for a, _ in windows])
    hi = np.array([int(b) for _, b in windows])
    if np.any(lo > hi) or not lo.sum() <= n <= hi.sum():
        raise ValueError(f"no integer durations in windows {list(windows)} sum to {n}")
    target = s * n
    d = lo.copy()
    for _ in range(int(n - lo.sum())):
        gain = np.where(d < hi, target - d, -np.inf)
        d[int(np.argmax(gain))] += 1  # argmax: first index on ties
    return [int(v) for v in d]
