"""A solve or a propagation as a `scp.trajectory.Trajectory` with its metrics: the one
place where metrics are attached to the arrays.

`MeasuredSolution` is a solve in memory with its metrics computed once: what the pipeline's
Solver stage returns, what the decision stage selects on, picklable for its process pool.
`MeasuredSolution.trajectory` is its trajectory, written as JSON only where a file or an
HTTP answer is made (`Trajectory.to_json`)."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from ..scenario.context import chief_elements
from ..schemas import Plan, Scenario, Waypoints, json_safe
from ..scp.api import Solution
from ..scp.trajectory import Trajectory
from .compute import compute_metrics


def trajectory_of(scenario: Scenario, t_s: np.ndarray, x: np.ndarray, u: np.ndarray,
                  status: str, plan: Plan | None = None, waypoints: Waypoints | None = None,
                  solver: dict[str, Any] | None = None, with_metrics: bool = True,
                  **records: Any) -> Trajectory:
    """The trajectory of node states and impulses, with its metrics (`compute_metrics`;
    None without impulses or with with_metrics False) and further records
    (`truth_rtn_m`)."""
    metrics = (compute_metrics(chief_elements(scenario), t_s, x, u, scenario.r_koz_m,
                               koz_semi_axes_m=scenario.koz_semi_axes_rtn_m)
               if with_metrics and u.shape[0] > 0 else None)
    return Trajectory.of_arrays(scenario, t_s, x, u, status, plan, waypoints, solver, metrics,
                                **records)


def solution_metrics(sol: Solution) -> dict[str, float | int] | None:
    """The metrics of a solution (None for a solve without impulses)."""
    if sol.dv_rtn_mps.shape[0] == 0:
        return None
    return compute_metrics(chief_elements(sol.scenario), sol.t_s, sol.roe_m, sol.dv_rtn_mps,
                           sol.scenario.r_koz_m,
                           koz_semi_axes_m=sol.scenario.koz_semi_axes_rtn_m)


def solution_trajectory(sol: Solution) -> Trajectory:
    """The trajectory of a solution, the solver's record and the metrics included."""
    return Trajectory.of_solution(sol, solution_metrics(sol))


@dataclass(frozen=True)
class MeasuredSolution(Solution):
    """A solve (`scp.api.Solution`: its inputs, arrays and solver result) and its metrics
    (`compute_metrics` keys, non-finite values as None; None for a solve without
    impulses), in memory (module docstring)."""

    metrics: dict[str, Any] | None = None

    @classmethod
    def of(cls, sol: Solution, metrics: dict[str, Any] | None) -> MeasuredSolution:
        return cls(sol.scenario, sol.waypoints, sol.plan, sol.t_s, sol.result,
                   sol.start_waypoints, metrics)

    @property
    def solution(self) -> Solution:
        """The solve without its metrics."""
        return Solution(self.scenario, self.waypoints, self.plan, self.t_s, self.result,
                        self.start_waypoints)

    def trajectory(self) -> Trajectory:
        """The solve's trajectory with these metrics (its JSON, `Trajectory.to_json`, is
        the file `plan` and `solve` write and the service answers)."""
        return Trajectory.of_solution(self, self.metrics)


def measure(sol: Solution) -> MeasuredSolution:
    """The solution with its metrics (`solution_metrics`, strict-JSON values)."""
    m = solution_metrics(sol)
    return MeasuredSolution.of(sol, None if m is None else json_safe(m))
