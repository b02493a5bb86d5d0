"""The plan a simulation flies: a converged trajectory file (`plan` or `solve` output) as
arrays, with what the closed loop needs beside them (burn nodes, waypoint regions, the
re-solve settings, the mean -> osculating offsets of the truth start and estimates)."""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ..astro.elements import KeplerElements
from ..astro.roe import eci_to_oe, oe_to_roe
from ..astro.truth import osculating_pairs
from ..errors import InputError
from ..safety.koz import KeepOutZone
from ..safety.start import koz_of
from ..scenario.domains import domain_scale
from ..schemas import Plan, Scenario, Trajectory, Waypoints, parse_model
from ..scp.api import chief_elements, waypoint_regions
from ..scp.problem import WaypointRegion
from ..scp.solver import SCPSettings, operator_settings
from .settings import BURN_MIN_MPS


@dataclass
class FlownPlan:
    """A converged plan: scenario, chief, node times t_s (N+1,), planned pre-impulse states
    x_m (N+1, 6), impulses u_mps (N, 3), the waypoints (nodes, states, domains, regions)
    and the SCP settings it was solved with (its safety model, horizon, missed-burn rows;
    waypoints movable as the plan's were: those of the learned and heuristic stages)."""

    scenario: Scenario
    plan: Plan | None
    waypoints: Waypoints
    chief: KeplerElements
    t_s: np.ndarray
    x_m: np.ndarray
    u_mps: np.ndarray
    wp_nodes: list[int]
    wp_states_m: np.ndarray
    domains: list[str]
    regions: list[WaypointRegion | None]
    scp: SCPSettings
    koz: KeepOutZone
    offsets_m: np.ndarray = field(default_factory=lambda: np.zeros((0, 6)))

    @property
    def N(self) -> int:
        return int(self.u_mps.shape[0])

    @property
    def dt_s(self) -> float:
        return float(self.scenario.dt_s)

    @property
    def fuel_mps(self) -> float:
        return float(np.sum(np.linalg.norm(self.u_mps, axis=1)))

    @property
    def burn_nodes(self) -> list[int]:
        """Nodes of the nominal plan that burn (|dv| >= BURN_MIN_MPS), in order."""
        return [int(j) for j in np.flatnonzero(np.linalg.norm(self.u_mps, axis=1)
                                               >= BURN_MIN_MPS)]

    @property
    def drift_steps(self) -> int:
        """Steps of the passive-safety horizon (a safe-mode drift), rounded up."""
        return int(math.ceil(self.scenario.drift_orbits * self.chief.period_s / self.dt_s
                             - 1e-9))

    @property
    def scale(self) -> float:
        return domain_scale(self.scenario.r_koz_m)

    def prepare(self, last_node: int) -> FlownPlan:
        """The mean -> osculating offsets at nodes 0..last_node (`mean_offsets`), once."""
        if self.offsets_m.shape[0] <= last_node:
            self.offsets_m = mean_offsets(self, last_node)
        return self


def mean_offsets(flown: FlownPlan, last_node: int) -> np.ndarray:
    """(last_node + 1, 6) osculating minus mean qnsROE [m] at each node, for the planned
    state there (the final waypoint beyond the plan's end): the truth's osculating ROE minus
    this is the estimate's mean ROE. The offset is the short-period J2 difference between
    the two spacecraft; it varies with the state by a factor of order J2 (the error of using
    the planned state's offset is checked in tests/sim)."""
    j = np.arange(last_node + 1)
    ref = flown.x_m[np.minimum(j, flown.N)]
    c_eci, d_eci = osculating_pairs(flown.chief, j * flown.dt_s, ref)
    return oe_to_roe(eci_to_oe(c_eci), eci_to_oe(d_eci)) - ref


def flown_plan(trajectory: dict[str, Any]) -> FlownPlan:
    """The FlownPlan of a trajectory file's dict (schema checked; InputError naming the
    field). A trajectory that did not converge is refused (InputError on `status`: the
    caller reports it with exit code 3)."""
    traj = parse_model(trajectory, Trajectory, "trajectory", strict=True)
    scen = parse_model(traj.scenario, Scenario, "trajectory.scenario", strict=True)
    if traj.waypoints is None:
        raise InputError("trajectory.waypoints", "the plan's waypoints are missing")
    wps = parse_model(traj.waypoints, Waypoints, "trajectory.waypoints", strict=True)
    plan = (parse_model(traj.plan, Plan, "trajectory.plan", strict=True)
            if traj.plan else None)
    t = np.asarray(traj.t_s, float)
    x = np.asarray(traj.roe_m, float)
    u = np.asarray(traj.dv_rtn_mps, float)
    N = t.size - 1
    if N < 1 or x.shape != (N + 1, 6) or u.shape != (N, 3):
        raise InputError("trajectory.roe_m", f"expected {N + 1} x 6 states and {N} x 3 "
                         "impulses")
    nodes = [int(v) for v in np.cumsum([w.steps for w in wps.waypoints])]
    if not nodes or nodes[-1] != N:
        raise InputError("trajectory.waypoints", f"the waypoints' steps must add up to the "
                         f"trajectory's {N} steps")
    if traj.status != "converged":
        raise InputError("status", f"the trajectory did not converge ({traj.status}); only "
                         "a converged plan is flown")
    info = trajectory.get("solver") or {}
    scp = operator_settings(str(info.get("safety_model", "separation")), "learned",
                            bool(info.get("missed_burn_safe", False)))
    return FlownPlan(scenario=scen, plan=plan, waypoints=wps, chief=chief_elements(scen),
                     t_s=t, x_m=x, u_mps=u, wp_nodes=nodes,
                     wp_states_m=np.array([w.roe_m for w in wps.waypoints], float),
                     domains=[w.domain for w in wps.waypoints],
                     regions=waypoint_regions(scen, wps, scp.waypoint_regions), scp=scp,
                     koz=koz_of(scen))
