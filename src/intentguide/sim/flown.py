"""The plan a simulation flies: a converged trajectory file (`plan` or `solve` output) as
arrays, with what the closed loop needs beside them (burn nodes, waypoint regions, the
re-solve settings, the mean -> osculating offsets of the truth start and estimates)."""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from ..astro.elements import KeplerElements
from ..astro.roe import eci_to_oe, oe_to_roe
from ..astro.truth import osculating_pairs
from ..errors import InputError
from ..safety.koz import KeepOutZone
from ..safety.start import koz_of
from ..scenario.context import chief_elements
from ..scenario.domains import domain_scale
from ..schemas import Plan, Scenario, Waypoints
from ..scp.api import waypoint_regions
from ..scp.problem import WaypointRegion
from ..scp.solver import SCPSettings, operator_settings
from ..scp.trajectory import Trajectory
from .settings import BURN_MIN_MPS, MIN_RESOLVE_STEPS


@dataclass
class FlownPlan:
    """A converged plan: scenario, chief, node times t_s (N+1,), planned pre-impulse states
    x_m (N+1, 6), impulses u_mps (N, 3), the waypoints (nodes, states, domains, regions)
    and the SCP settings it was solved with (its safety model, horizon, missed-burn rows;
    the waypoints of the learned and heuristic stages are movable inside their domain
    boxes, an operator's are pinned, as `plan` solves them)."""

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
    offset_jac: np.ndarray = field(default_factory=lambda: np.zeros((0, 6, 6)))
    offset_ref_m: np.ndarray = field(default_factory=lambda: np.zeros((0, 6)))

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

    @property
    def last_node(self) -> int:
        """The last node a run can reach: the plan's end delayed by a safe-mode drift and
        the steps a re-solve needs (`sim.loop`)."""
        return self.N + self.drift_steps + MIN_RESOLVE_STEPS

    def prepare(self) -> FlownPlan:
        """The mean -> osculating offsets at nodes 0..last_node (`mean_offsets`), once (the
        same nodes whatever the settings, so a run's result does not depend on them)."""
        if self.offsets_m.shape[0] == 0:
            self.offsets_m, self.offset_jac, self.offset_ref_m = mean_offsets(
                self, self.last_node)
        return self

    def mean_roe(self, osc_roe_m: np.ndarray, node: int) -> np.ndarray:
        """Mean qnsROE (k, 6) of osculating qnsROE (k, 6) at a node: x solves osc = x +
        offset(x), the offset linear about the planned state x_ref, offset(x) = o + M (x -
        x_ref) (`mean_offsets`)."""
        o, M, ref = self.offsets_m[node], self.offset_jac[node], self.offset_ref_m[node]
        # elementwise products and sums, no BLAS/LAPACK multi-column kernels (their
        # blocking depends on k and on memory layout): a run's result must not depend on
        # the batch it is flown in or on the process it runs in
        rhs = np.asarray(osc_roe_m, float) - o + np.sum(M * ref, axis=-1)
        inv = np.linalg.inv(np.eye(6) + M)
        return np.sum(inv[None, :, :] * rhs[:, None, :], axis=-1)


OFFSET_STEP_M = 10.0
"""Finite-difference step [m] of the offset's derivative (its second-order term over a few
metres is far below a millimetre)."""


def _osc_roe(flown: FlownPlan, t_s: np.ndarray, roe_m: np.ndarray) -> np.ndarray:
    c_eci, d_eci = osculating_pairs(flown.chief, t_s, roe_m)
    return oe_to_roe(eci_to_oe(c_eci), eci_to_oe(d_eci))


def mean_offsets(flown: FlownPlan, last_node: int
                 ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """At each node 0..last_node, for the planned state x_ref there (the final waypoint
    beyond the plan's end): the offset o = osculating minus mean qnsROE (`astro.truth.
    osculating_pairs`: the short-period J2 difference between the two spacecraft), its
    derivative M = d o / d x (central differences), and x_ref: (J, 6), (J, 6, 6), (J, 6).
    Linear in x about x_ref, the offset of a state 20 m away in every component is within
    1 cm of the exact one (tests/sim); without M it is off by up to 0.1 m."""
    j = np.arange(last_node + 1)
    t = j * flown.dt_s
    ref = flown.x_m[np.minimum(j, flown.N)]
    h = OFFSET_STEP_M
    steps = np.concatenate([np.zeros((1, 6)), h * np.eye(6), -h * np.eye(6)])    # (13, 6)
    states = (ref[None, :, :] + steps[:, None, :]).reshape(-1, 6)
    osc = _osc_roe(flown, np.tile(t, steps.shape[0]), states)   # one truth run for all
    off = (osc - states).reshape(steps.shape[0], j.size, 6)
    M = np.moveaxis((off[1:7] - off[7:]) / (2.0 * h), 0, -1)     # (J, 6, 6): column i
    return (np.ascontiguousarray(off[0]), np.ascontiguousarray(M),
            np.ascontiguousarray(ref))


def flown_plan(traj: Trajectory) -> FlownPlan:
    """The FlownPlan of a trajectory (InputError naming the field). A trajectory that did
    not converge is refused (InputError on `status`: the caller reports it with exit code
    3)."""
    scen = traj.scenario
    if traj.waypoints is None:
        raise InputError("trajectory.waypoints", "the plan's waypoints are missing")
    wps = traj.waypoints
    plan = traj.plan
    t, x, u = traj.t_s, traj.roe_m, traj.dv_rtn_mps
    N = traj.steps
    nodes = [int(v) for v in np.cumsum([w.steps for w in wps.waypoints])]
    if not nodes or nodes[-1] != N:
        raise InputError("trajectory.waypoints", f"the waypoints' steps must add up to the "
                         f"trajectory's {N} steps")
    if traj.status != "converged":
        raise InputError("status", f"the trajectory did not converge ({traj.status}); only "
                         "a converged plan is flown")
    scp = operator_settings(traj.safety_model, "learned", traj.missed_burn_safe)
    return FlownPlan(scenario=scen, plan=plan, waypoints=wps, chief=chief_elements(scen),
                     t_s=t, x_m=x, u_mps=u, wp_nodes=nodes,
                     wp_states_m=np.array([w.roe_m for w in wps.waypoints], float),
                     domains=[w.domain for w in wps.waypoints],
                     regions=waypoint_regions(scen, wps, scp.waypoint_regions), scp=scp,
                     koz=koz_of(scen))
