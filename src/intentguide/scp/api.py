"""From file-level objects (Scenario, Waypoints, Plan) to a solve: the typed, in-memory
`Solution` (arrays). Its metrics are computed above, in `metrics.trajectory` (`measure`);
its trajectory is `scp.trajectory.Trajectory.of_solution`."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..safety.start import check_start_clear
from ..scenario.context import chief_elements
from ..scenario.domains import boxes, domain_scale
from ..schemas import Plan, Scenario, Waypoints
from .problem import WaypointRegion
from .solver import SCPResult, SCPSettings, SCPSolver, TransferProblem


def waypoint_regions(scenario: Scenario, waypoints: Waypoints, which: str = "learned"
                     ) -> list[WaypointRegion | None]:
    """Per waypoint, the domain box it may move in, or None (pinned): `which` is
    SCPSettings.waypoint_regions ("learned": the stages' waypoints move, an operator's stay;
    "all"; "none"). The box is the waypoint's domain at the scenario's scale, with the sign
    of its E/I separation kept (a safe domain's two branches are not one convex set)."""
    move = which == "all" or (which == "learned" and waypoints.source != "operator")
    if not move:
        return [None] * len(waypoints.waypoints)
    table = boxes(domain_scale(scenario.r_koz_m))
    out: list[WaypointRegion | None] = []
    for w in waypoints.waypoints:
        box = table[w.domain]
        out.append(WaypointRegion(box.dlambda_m, box.v_range(1 if w.roe_m[3] >= 0 else -1)))
    return out


def transfer_problem(scenario: Scenario, waypoints: Waypoints, regions: str = "none"
                     ) -> TransferProblem:
    """The solve of a scenario through its waypoints; `regions` as in `waypoint_regions`."""
    steps = [w.steps for w in waypoints.waypoints]
    return TransferProblem(chief=chief_elements(scenario),
                           x0_m=np.asarray(scenario.x0_roe_m, float), dt_s=scenario.dt_s,
                           wp_nodes=[int(v) for v in np.cumsum(steps)],
                           wp_states_m=np.array([w.roe_m for w in waypoints.waypoints], float),
                           r_koz_m=scenario.r_koz_m, beta=scenario.beta,
                           drift_orbits=scenario.drift_orbits,
                           koz_semi_axes_rtn_m=_axes(scenario.koz_semi_axes_rtn_m),
                           wp_regions=waypoint_regions(scenario, waypoints, regions))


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
    start_waypoints: Waypoints | None = None   # the stage's, where they moved from

    @property
    def status(self) -> str:
        return self.result.status

    @property
    def roe_m(self) -> np.ndarray:
        return self.result.x

    @property
    def dv_rtn_mps(self) -> np.ndarray:
        return self.result.u

    @property
    def diagnosis(self) -> str:
        """The solver's diagnosis ("" when it has none)."""
        return self.result.diagnosis

    @property
    def max_violation(self) -> float:
        """The solver's final constraint violation."""
        return float(self.result.max_violation)

    @property
    def iterations(self) -> int:
        return int(self.result.iterations)

    @property
    def wall_s(self) -> float:
        return float(self.result.wall_s)

    def pinned(self) -> Solution | None:
        """The solve with the stage's waypoints pinned, when this one moved them and both
        converged (the same dynamics and safety; the intent may prefer either)."""
        alt = self.result.pinned
        if alt is None or self.start_waypoints is None:
            return None
        return Solution(self.scenario, self.start_waypoints, self.plan, self.t_s, alt)


def solve(scenario: Scenario, waypoints: Waypoints, plan: Plan | None = None,
          settings: SCPSettings | None = None) -> Solution:
    """Run the SCP from the exact x0; the solution carries its status (never raises on
    non-convergence). InputError `scenario.x0_roe_m` when x0 or its one-orbit free drift
    is inside the keep-out zone (`safety.start.check_start_clear`). Waypoints that the
    settings let move (`waypoint_regions`) come back where the optimizer put them: the
    solution's waypoints are the solved states at the waypoint nodes."""
    check_start_clear(scenario, chief_elements(scenario))
    cfg = settings or SCPSettings()
    prob = transfer_problem(scenario, waypoints, cfg.waypoint_regions)
    res = SCPSolver(prob, cfg).solve()
    start = waypoints
    if any(r is not None for r in prob.wp_regions or []) and res.status == "converged":
        waypoints = moved_waypoints(waypoints, prob, res)
    return Solution(scenario, waypoints, plan, prob.t_s, res, start)


def moved_waypoints(waypoints: Waypoints, prob: TransferProblem, res: SCPResult
                    ) -> Waypoints:
    """The waypoints at the solved states of their nodes (region waypoints; exact zeros
    where the region fixes a component, dey = diy where it ties them)."""
    out = []
    for w, j, reg in zip(waypoints.waypoints, prob.wp_nodes, prob.wp_regions or [],
                         strict=True):
        if reg is None:
            out.append(w)
            continue
        x = res.x[j]
        v = float(np.clip(0.5 * (x[3] + x[5]), *reg.v_m))
        roe = [0.0, float(np.clip(x[1], *reg.dlambda_m)), 0.0, v, 0.0, v]
        out.append(w.model_copy(update={"roe_m": roe}))
    return waypoints.model_copy(update={"waypoints": out})
