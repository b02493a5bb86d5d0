"""The trajectory JSON (intentguide.trajectory/1, interfaces.md) of a solve or a
propagation, with its metrics: the one place where in-memory arrays become the file.

`MeasuredSolution` is a solve in memory with its metrics computed once: what the pipeline's
Solver stage returns, what the decision stage selects on, picklable for its process pool.
`MeasuredSolution.to_json` is its trajectory JSON, made only where a file or an HTTP
answer is written."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from ..astro.stm import rtn_map
from ..gitinfo import code_version
from ..scenario.context import chief_elements
from ..schemas import TRAJECTORY_SCHEMA, Plan, Scenario, Waypoints, dump, json_safe
from ..scp.api import Solution
from .compute import compute_metrics


def _trajectory_json(scenario: Scenario, t_s: np.ndarray, x: np.ndarray, u: np.ndarray,
                     status: str, plan: Plan | None, waypoints: Waypoints | None,
                     solver: dict[str, Any] | None, metrics: dict[str, Any] | None,
                     **extra: Any) -> dict[str, Any]:
    """Trajectory JSON dict from node states, impulses and (already computed) metrics."""
    chief = chief_elements(scenario)
    psi = rtn_map(chief, t_s)
    rtn = np.einsum("jab,jb->ja", psi, x)
    out: dict[str, Any] = {
        "schema": TRAJECTORY_SCHEMA, "scenario": dump(scenario),
        "plan": dump(plan) if plan is not None else None,
        "waypoints": dump(waypoints) if waypoints is not None else None,
        "status": status, "t_s": t_s.tolist(), "roe_m": x.tolist(),
        "dv_rtn_mps": u.tolist(), "rtn_m": rtn[:, :3].tolist(), "rtn_mps": rtn[:, 3:].tolist(),
        "metrics": metrics, "solver": solver, "version": code_version()}
    out.update(extra)
    return out


def trajectory_dict(scenario: Scenario, t_s: np.ndarray, x: np.ndarray, u: np.ndarray,
                    status: str, plan: Plan | None = None, waypoints: Waypoints | None = None,
                    solver: dict[str, Any] | None = None, with_metrics: bool = True,
                    **extra: Any) -> dict[str, Any]:
    """Trajectory JSON (intentguide.trajectory/1) from node states and impulses."""
    metrics = (compute_metrics(chief_elements(scenario), t_s, x, u, scenario.r_koz_m,
                               koz_semi_axes_m=scenario.koz_semi_axes_rtn_m)
               if with_metrics and u.shape[0] > 0 else None)
    return _trajectory_json(scenario, t_s, x, u, status, plan, waypoints, solver, metrics,
                            **extra)


def solution_metrics(sol: Solution) -> dict[str, float | int] | None:
    """The metrics of a solution (None for a solve without impulses)."""
    if sol.dv_rtn_mps.shape[0] == 0:
        return None
    return compute_metrics(chief_elements(sol.scenario), sol.t_s, sol.roe_m, sol.dv_rtn_mps,
                           sol.scenario.r_koz_m,
                           koz_semi_axes_m=sol.scenario.koz_semi_axes_rtn_m)


def solution_json(sol: Solution) -> dict[str, Any]:
    """The trajectory JSON dict of a solution (the solver's info included)."""
    return trajectory_dict(sol.scenario, sol.t_s, sol.roe_m, sol.dv_rtn_mps, sol.status,
                           sol.plan, sol.waypoints, sol.result.solver_info())


@dataclass(frozen=True)
class MeasuredSolution:
    """A solve and its metrics (`compute_metrics` keys, non-finite values as None; None
    for a solve without impulses), in memory (module docstring)."""

    solution: Solution
    metrics: dict[str, Any] | None

    @property
    def status(self) -> str:
        return self.solution.status

    @property
    def diagnosis(self) -> str:
        """The solver's diagnosis ("" when it has none)."""
        return self.solution.result.diagnosis

    @property
    def max_violation(self) -> float:
        """The solver's final constraint violation."""
        return float(self.solution.result.max_violation)

    @property
    def iterations(self) -> int:
        return int(self.solution.result.iterations)

    @property
    def wall_s(self) -> float:
        return float(self.solution.result.wall_s)

    @property
    def scenario(self) -> Scenario:
        return self.solution.scenario

    @property
    def waypoints(self) -> Waypoints:
        return self.solution.waypoints

    @property
    def plan(self) -> Plan | None:
        return self.solution.plan

    @property
    def t_s(self) -> np.ndarray:
        return self.solution.t_s

    @property
    def roe_m(self) -> np.ndarray:
        return self.solution.roe_m

    @property
    def dv_rtn_mps(self) -> np.ndarray:
        return self.solution.dv_rtn_mps

    def to_json(self) -> dict[str, Any]:
        """The trajectory JSON dict (intentguide.trajectory/1), strict JSON (non-finite
        floats as None): the file `plan` and `solve` write and the service answers."""
        sol = self.solution
        return json_safe(_trajectory_json(sol.scenario, sol.t_s, sol.roe_m, sol.dv_rtn_mps,
                                          sol.status, sol.plan, sol.waypoints,
                                          sol.result.solver_info(), self.metrics))


def measure(sol: Solution) -> MeasuredSolution:
    """The solution with its metrics (`solution_metrics`, strict-JSON values)."""
    m = solution_metrics(sol)
    return MeasuredSolution(sol, None if m is None else json_safe(m))
