"""The guidance of the closed loop: the remaining plan re-solved from a navigation estimate
by the plan's own SCP (same behaviours, waypoint domains and safety settings; shrinking
horizon), warm-started from the previous plan carried to the estimate
(`scp.solver.SCPSolver.solve_from`: the region problem directly, the pinned phase only as
a fallback). The solver of each
shape (start node, remaining waypoints) is built once and restarted from each new
estimate (`scp.solver.SCPSolver.restart`: only x_0 changes in the conic programs' data)."""

from __future__ import annotations

import time
from collections import OrderedDict
from dataclasses import dataclass

import numpy as np

from ..astro.elements import KeplerElements
from ..astro.stm import stm_j2
from ..scp.solver import SCPSolver, TransferProblem
from .flown import FlownPlan

CACHE_SHAPES = 64
"""Solvers kept per task (least recently used dropped): a plan of B burns has about B
shapes per schedule, so every shape of a run without safe mode stays cached."""


@dataclass(frozen=True)
class Resolve:
    """One re-solve: status (the SCP's, or `error: ...` when the solve raised), the new
    states x (n+1, 6) and impulses u (n, 3) from the start node (None unless converged),
    and its wall time [s]."""

    status: str
    x: np.ndarray | None
    u: np.ndarray | None
    wall_s: float
    diagnosis: str = ""

    @property
    def ok(self) -> bool:
        return self.status == "converged"


def chief_at(chief: KeplerElements, t_s: float) -> KeplerElements:
    """The chief's mean elements at t_s (secular J2), as a new epoch."""
    return KeplerElements(*(float(v) for v in chief.at(t_s)))


def carried_reference(flown: FlownPlan, node: int, x_plan: np.ndarray, u_plan: np.ndarray,
                      x0: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The previous plan from node on (states x_plan (n+1, 6), impulses u_plan (n, 3))
    moved to the start x0: its states plus the free drift of x0 - x_plan[0] (linear J2
    model), so the reference obeys the dynamics from x0 (it misses the waypoints by that
    drift, which the first subproblem corrects)."""
    n = u_plan.shape[0]
    t = (node + np.arange(n + 1)) * flown.dt_s
    phi = stm_j2(flown.chief, np.full(n + 1, t[0]), t)
    return x_plan + np.einsum("kab,b->ka", phi, x0 - x_plan[0]), u_plan


class Replanner:
    """Re-solves of one flown plan, with the solvers of each shape cached."""

    def __init__(self, flown: FlownPlan, pinned: bool = False) -> None:
        """pinned: every remaining waypoint pinned at the plan's state (else the plan's
        waypoint regions, `FlownPlan.regions`)."""
        self.flown = flown
        self.regions = [None] * len(flown.regions) if pinned else list(flown.regions)
        self._solvers: OrderedDict[tuple, SCPSolver] = OrderedDict()

    def _solver(self, node: int, wp_nodes: list[int], ks: list[int], x0: np.ndarray
                ) -> SCPSolver:
        f = self.flown
        key = (node, tuple(wp_nodes), tuple(ks))
        solver = self._solvers.get(key)
        if solver is None:
            sc = f.scenario
            prob = TransferProblem(
                chief=chief_at(f.chief, node * f.dt_s), x0_m=np.asarray(x0, float),
                dt_s=f.dt_s, wp_nodes=[n - node for n in wp_nodes],
                wp_states_m=f.wp_states_m[ks], r_koz_m=sc.r_koz_m, beta=sc.beta,
                drift_orbits=sc.drift_orbits,
                koz_semi_axes_rtn_m=(None if sc.koz_semi_axes_rtn_m is None
                                     else f.koz.semi_axes_rtn_m),
                wp_regions=[self.regions[k] for k in ks])
            solver = SCPSolver(prob, f.scp)
            self._solvers[key] = solver
            if len(self._solvers) > CACHE_SHAPES:
                self._solvers.popitem(last=False)
        else:
            self._solvers.move_to_end(key)
            solver.restart(x0)
        return solver

    def resolve(self, node: int, wp_nodes: list[int], ks: list[int], x0: np.ndarray,
                reference: tuple[np.ndarray, np.ndarray]) -> Resolve:
        """Re-solve from x0 at node to the waypoints ks (their indices in the plan) at the
        nodes wp_nodes (> node, the last one the end), warm-started from reference (states
        (n+1, 6), impulses (n, 3)). A solve that raises is a failed re-solve, never a crash
        of the run."""
        t0 = time.perf_counter()
        try:
            res = self._solver(node, wp_nodes, ks, x0).solve_from(reference)
        except (ValueError, ArithmeticError, np.linalg.LinAlgError) as exc:
            return Resolve(f"error: {type(exc).__name__}", None, None,
                           time.perf_counter() - t0, str(exc)[:200])
        wall = time.perf_counter() - t0
        if res.status != "converged":
            return Resolve(res.status, None, None, wall, res.diagnosis[:200])
        return Resolve(res.status, res.x.copy(), res.u.copy(), wall)
