"""The one case runner: solve a (scenario, plan) through a waypointer and record the outcome.

`solve_case(scenario, plan, waypointer, settings) -> CaseResult` is what datagen, the
reasoning rollouts and both evaluations run per case. By contract a solve never raises
(non-convergence is a status), so the outcomes are:
- the solver's status, iterations, metrics and diagnosis;
- `solver_error` for the errors that are real outcomes: a linear-algebra or arithmetic
  failure inside the solver, or a waypointer that cannot serve the plan (InputError);
- `solver_error` with `unexpected=True` for anything else: a bug. It is recorded (it would
  raise on every rerun, and dropping the case would bias the data toward easy cases), and
  `ErrorRateGuard` makes the run fail loudly once such rows pass a small rate.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Iterable
from dataclasses import dataclass
from typing import Any

import numpy as np

from ..errors import InputError
from ..metrics.compute import compute_metrics
from ..scenario.context import chief_elements
from ..schemas import Plan, Scenario, Waypoints
from ..scp.api import Solution, solve
from ..scp.solver import PAPER_SETTINGS, SCPSettings

CaseWaypointer = Callable[[Scenario, Plan], Waypoints]
"""waypointer(scenario, plan) -> the waypoints the solve goes through."""

OUTCOME_ERRORS: tuple[type[BaseException], ...] = (np.linalg.LinAlgError, ArithmeticError,
                                                  InputError)
"""Exceptions that are outcomes of a case, not bugs (module docstring)."""

DIAGNOSIS_MAX_CHARS = 500
"""An exception's diagnosis is cut to this many characters (one length for every table)."""

UNEXPECTED_ERRORS_KEY = "_unexpected_errors"
"""Row key (popped by the run engines before writing) counting a row's unexpected errors."""

MAX_UNEXPECTED_RATE = 0.02
"""A run fails once more than this fraction of its cases raised an unexpected error..."""
MIN_CASES_FOR_RATE = 50
"""...counted over at least this many cases (before that: more than one such case fails)."""


@dataclass(frozen=True)
class CaseResult:
    """The outcome of one case. metrics: `metrics.compute_metrics` keys (None without a
    solution); iterations/timings are None when the solve raised."""

    status: str
    waypoints: Waypoints | None
    solution: Solution | None
    metrics: dict[str, float | int] | None
    iterations: int | None
    max_violation: float
    diagnosis: str
    wall_s: float
    time_conic_s: float
    time_linearize_s: float
    unexpected: bool = False

    @property
    def raised(self) -> bool:
        return self.solution is None


def _error(exc: BaseException, wps: Waypoints | None, t0: float, unexpected: bool
           ) -> CaseResult:
    diag = f"exception: {type(exc).__name__}: {exc}"[:DIAGNOSIS_MAX_CHARS]
    return CaseResult("solver_error", wps, None, None, None, math.nan, diag,
                      time.perf_counter() - t0, math.nan, math.nan, unexpected)


def solve_case(scenario: Scenario, plan: Plan, waypointer: CaseWaypointer,
               settings: SCPSettings | None = None) -> CaseResult:
    """Waypoints from `waypointer`, the safe SCP through them, and the metrics. The
    settings default to the paper's problem (`scp.solver.PAPER_SETTINGS`): this runner
    makes the paper's datasets and evaluations."""
    t0 = time.perf_counter()
    wps: Waypoints | None = None
    try:
        wps = waypointer(scenario, plan)
        sol = solve(scenario, wps, plan, settings or PAPER_SETTINGS)
        m = (compute_metrics(chief_elements(scenario), sol.t_s, sol.roe_m, sol.dv_rtn_mps,
                             scenario.r_koz_m, koz_semi_axes_m=scenario.koz_semi_axes_rtn_m)
             if sol.dv_rtn_mps.shape[0] > 0 else None)
    except OUTCOME_ERRORS as exc:
        return _error(exc, wps, t0, unexpected=False)
    except Exception as exc:  # the one catch-all: recorded, counted by ErrorRateGuard
        return _error(exc, wps, t0, unexpected=True)
    res = sol.result
    return CaseResult(res.status, wps, sol, m, int(res.iterations), float(res.max_violation),
                      res.diagnosis, float(res.wall_s), float(res.time_conic_s),
                      float(res.time_linearize_s))


class ErrorRateGuard:
    """Counts the unexpected errors of a run's rows; raises RuntimeError above the rate."""

    def __init__(self, what: str) -> None:
        self.what, self.cases, self.errors = what, 0, 0

    def add(self, rows: Iterable[dict[str, Any]]) -> None:
        """Count (and pop) the rows' UNEXPECTED_ERRORS_KEY; raise if the run is broken."""
        for row in rows:
            self.cases += 1
            self.errors += int(row.pop(UNEXPECTED_ERRORS_KEY, 0))
        if self.errors > max(1.0, MAX_UNEXPECTED_RATE * max(self.cases, MIN_CASES_FOR_RATE)):
            raise RuntimeError(
                f"{self.what}: {self.errors} of {self.cases} cases raised an unexpected "
                "exception (a bug: see the rows' diagnosis 'exception: ...'); stopping")
