"""From file-level objects (Scenario, Waypoints, Plan) to a solve: the typed, in-memory
`Solution` (arrays). Its metrics and its JSON are made above, in `metrics.trajectory`
(`measure`; `MeasuredSolution.to_json` only at the file or HTTP boundary)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..astro.elements import KeplerElements
from ..safety.start import check_start_clear
from ..scenario.context import chief_elements as _chief_elements
from ..schemas import Plan, Scenario, Waypoints
from .solver import SCPResult, SCPSettings, SCPSolver, TransferProblem


def chief_elements(scenario: Scenario) -> KeplerElements:
    """The chief's mean elements of a scenario (`scenario.context.chief_elements`)."""
    return _chief_elements(scenario.chief)


def transfer_problem(scenario: Scenario, waypoints: Waypoints) -> TransferProblem:
    steps = [w.steps for w in waypoints.waypoints]
    return TransferProblem(chief=chief_elements(scenario),
                           x0_m=np.asarray(scenario.x0_roe_m, float), dt_s=scenario.dt_s,
                           wp_nodes=[int(v) for v in np.cumsum(steps)],
                           wp_states_m=np.array([w.roe_m for w in waypoints.waypoints], float),
                           r_koz_m=scenario.r_koz_m, beta=scenario.beta,
                           drift_orbits=scenario.drift_orbits,
                           koz_semi_axes_rtn_m=_axes(scenario.koz_semi_axes_rtn_m))


def _axes(v: list[float] | None) -> tuple[float, float, float] | None:
    """The keep-out ellipsoid's RTN semi-axes [m] as a 3-tuple (None: the sphere)."""
    return None if v is None else (float(v[0]), float(v[1]), float(v[2]))


@dataclass(frozen=True)
class Solution:
    """One solve, in memory: its inputs, the node times t_s (N+1,), the pre-impulse qnsROE
    roe_m (N+1, 6) [m], the impulses dv_rtn_mps (N, 3) [m/s] and the solver's result."""

    scenario: Scenario
    waypoints: Waypoints
    plan: Plan | None
    t_s: np.ndarray
    result: SCPResult

    @property
    def status(self) -> str:
        return self.result.status

    @property
    def roe_m(self) -> np.ndarray:
        return self.result.x

    @property
    def dv_rtn_mps(self) -> np.ndarray:
        return self.result.u


def solve(scenario: Scenario, waypoints: Waypoints, plan: Plan | None = None,
          settings: SCPSettings | None = None) -> Solution:
    """Run the SCP from the exact x0; the solution carries its status (never raises on
    non-convergence). InputError `scenario.x0_roe_m` when x0 or its one-orbit free drift
    is inside the keep-out zone (`safety.start.check_start_clear`)."""
    check_start_clear(scenario, chief_elements(scenario))
    prob = transfer_problem(scenario, waypoints)
    res = SCPSolver(prob, settings).solve()
    return Solution(scenario, waypoints, plan, prob.t_s, res)
