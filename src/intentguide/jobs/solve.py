"""The optimizer's job for every front end: given waypoints (and optionally the plan they
follow), the chance-constrained SCP, its metrics, optionally the independent verification
and the safety report. The CLI's `solve` and the console's `/api/solve` call
`solve_request` and `solve` and only format the outcome.

The operator's waypoints are checked against the plan when one is given, else each against
the domain it names; a waypoint outside its domain's box is solved, and said in a warning.
Waypoints stay pinned unless the request says otherwise (`waypoint_regions`).
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

from ..limits import MAX_MC
from ..safety.draws import MC_METHOD_DEFAULT, check_mc_method
from ..schemas import Plan, Scenario, Waypoints, json_safe
from .plan import (
    DEFAULT_MC,
    MAX_SEED,
    SAFETY_MODEL_DEFAULT,
    Outcome,
    check_count,
    with_drift_orbits,
)

if TYPE_CHECKING:  # the solver stack is imported when a job runs, not with the front end
    from ..safety.report import SafetyReport
    from ..scp.trajectory import Trajectory


@dataclass(frozen=True)
class SolveRequest:
    scenario: Scenario
    waypoints: Waypoints
    plan: Plan | None
    settings: Any                  # scp.solver.SCPSettings
    warnings: tuple[str, ...]      # the waypoints' checks (off a domain box)
    verify: bool = False
    safety: bool = False
    mc: int = DEFAULT_MC
    seed: int = 0
    min_impulse_mps: float | None = None  # the burn plan's (None: scp.burns' default)
    mc_method: str = MC_METHOD_DEFAULT    # how the truth Monte Carlo propagates draws


def solve_request(scenario: Scenario, waypoints: Waypoints, plan: Plan | None = None, *,
                  drift_orbits: float | None = None,
                  safety_model: str = SAFETY_MODEL_DEFAULT,
                  waypoint_regions: str | None = None, missed_burn_safe: bool = False,
                  verify: bool = False, safety: bool = False, mc: int = DEFAULT_MC,
                  seed: int = 0, min_impulse_mps: float | None = None,
                  mc_method: str = MC_METHOD_DEFAULT) -> SolveRequest:
    """The checked request of a solve (InputError naming the field)."""
    # lazy: cli.pipeline loads jobs (and this module) for `--help`
    from ..scenario.admissibility import check_plan, check_waypoints, check_waypoints_alone
    from ..scp.solver import operator_settings

    sc = with_drift_orbits(scenario, drift_orbits)
    check_count("seed", seed, 0, MAX_SEED, "")
    check_count("mc", mc, 0, MAX_MC, "draws per burn")
    check_mc_method(mc_method)
    if min_impulse_mps is not None:
        from ..scp.burns import check_min_impulse

        check_min_impulse(min_impulse_mps, "min_impulse_mps")
    warnings: list[str] = []
    if plan is not None:
        check_plan(sc, plan)
        check_waypoints(sc, plan, waypoints, warnings=warnings)
    else:
        check_waypoints_alone(sc, waypoints, warnings)
    cfg = operator_settings(safety_model, waypoint_regions or "none", missed_burn_safe)
    return SolveRequest(sc, waypoints, plan, cfg, tuple(warnings), verify, safety, mc, seed,
                        min_impulse_mps, mc_method)


@dataclass
class SolveOutcome(Outcome):
    """The measured solve (`metrics.trajectory.MeasuredSolution`), its trajectory (with
    the verification record when verified and the burn-plan record; no metrics unless it
    converged), the safety report (None unless asked) and the warnings."""

    request: SolveRequest
    solution: Any
    trajectory: Trajectory
    verification: Any
    safety: SafetyReport | None
    warnings: list[str] = field(default_factory=list)
    burns: Any = None                 # scp.burns.BurnPlan: the burns that are executed
    solve_s: float = 0.0
    wall_s: float = 0.0

    @property
    def ok(self) -> bool:
        """Converged and, where run, verified (exit code 0; else 3)."""
        return self.converged and (self.verification is None or self.verification.passed)


def solve(request: SolveRequest) -> SolveOutcome:
    """Run a checked solve request (module docstring); non-convergence is a status."""
    from ..metrics.trajectory import measure
    from ..scp.api import solve as scp_solve
    from ..scp.burns import with_burn_plan
    from ..scp.certify import trajectory_safety
    from ..scp.verify import verify

    t0 = time.perf_counter()
    r = request
    sol = measure(scp_solve(r.scenario, r.waypoints, r.plan, r.settings))
    solve_s = time.perf_counter() - t0
    solved = sol.trajectory()  # with the metrics the verification checks
    # an iterate's numbers are no results, in every front end
    traj = solved if solved.converged else solved.without_metrics()
    ver = verify(solved) if r.verify else None
    if ver is not None:
        traj = traj.with_record("verification", json_safe(ver.to_dict()))
    traj, burns = with_burn_plan(traj, r.min_impulse_mps)  # what is executed
    safety = (trajectory_safety(solved, mc=r.mc, seed=r.seed, mc_method=r.mc_method,
                                min_impulse_mps=r.min_impulse_mps) if r.safety else None)
    return SolveOutcome(r, sol, traj, ver, safety, list(r.warnings), burns, solve_s,
                        time.perf_counter() - t0)
