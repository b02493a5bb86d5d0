"""The burn plan of a trajectory: the impulses a spacecraft executes, with those below the
minimum impulse removed, and the trajectory they fly, re-propagated and re-verified.

The SCP returns an impulse at nearly every node; many are solver noise (the default plan:
45 impulses, 28 of them below 1e-6 m/s). One setting, the minimum impulse
`min_impulse_mps`, decides what is a burn everywhere: the exports (OPM maneuvers, OEM
segments, the CSV burn table), the safety report's burn count, `metrics` and the console's
burn table. An impulse is a burn when its magnitude is positive and at least the minimum
impulse. Default `astro.constants.MIN_IMPULSE_DEFAULT_MPS` (1e-6 m/s, the solver's
round-off); an operator sets it within [0, MIN_IMPULSE_MAX_MPS], e.g. to a thruster's
minimum impulse bit (the execution model's u_min is `astro.constants.MIN_IMPULSE_MPS`,
1e-4 m/s).

Cleaning (`burn_plan`):
1. every impulse below the minimum impulse is set to zero;
2. the kept burns are retargeted, in the linear J2 model (x_j = Phi(t_j, 0) x0 + the sum
   over earlier nodes b of Phi(t_j, t_b) Gamma_b u_b: linear in the kept burns), so that
   every waypoint is met where the solve put it: first the smallest correction (least
   squares, minimum norm), and when that trajectory fails the re-verification, the
   correction that keeps every state closest to the solve's (the waypoints weighted
   WAYPOINT_WEIGHT); a correction that would take a kept burn below the minimum impulse is
   not made. When no correction reaches the waypoints (too few kept burns before one),
   the removal stands and the waypoint error is reported;
3. the states are re-propagated with the STM from x0 (x_{j+1} = Phi (x_j + Gamma u_j)), so
   the burn plan is dynamically consistent, and re-verified (`verify.verify_arrays`: the
   dynamics, x0 and waypoint residuals, and the chance constraint on the verification's
   fine drift grid under the safety model the trajectory was solved with), the chance
   constraint with the tolerance CLEAN_C_TOL: the solve leaves active rows at c = 0, and
   moving a state by the millimetres of a removed impulse moves c by about that over the
   zone's radius.
When nothing is removed the burn plan is the solve itself (its own verification stands).
The solver's arrays in trajectory.json stay as solved; the burn plan is derived from them
whenever it is needed and recorded where it is used: trajectory.json's and safety.json's
`burn_plan` (`with_burn_plan`, written by `plan` and `solve`; its minimum impulse is the
exports' default, `Trajectory.min_impulse_mps`), the exported files and the API's `burns`.
"""

from __future__ import annotations

from collections.abc import Iterator
from dataclasses import dataclass
from typing import Any

import numpy as np

from ..astro.constants import MIN_IMPULSE_DEFAULT_MPS
from ..astro.elements import KeplerElements
from ..astro.epochs import Epoch
from ..astro.stm import control_matrix, propagate_linear, rtn_map, stm_j2
from ..scenario.context import chief_elements
from ..schemas import Scenario
from .trajectory import Trajectory, check_min_impulse
from .verify import VerifyReport, verify_arrays

CLEAN_C_TOL = 1e-4
"""Tolerance on the chance constraint c (dimensionless: 1 is the zone's radius) of a burn
plan that removed impulses: 1e-4 of the radius, 3 mm at 30 m (module docstring)."""
RETARGET_TOL_M = 1e-6
"""A waypoint is reached when the retargeted state is within this of it [m]."""
WAYPOINT_WEIGHT = 1e6
"""Weight of the waypoint rows in the state-tracking correction (module docstring): the
waypoints are met to RETARGET_TOL_M while the other states follow the solve's."""


def burn_mask(u: np.ndarray, min_impulse_mps: float) -> np.ndarray:
    """Which impulses (N, 3) are burns: magnitude > 0 and >= min_impulse_mps."""
    mag = np.linalg.norm(np.asarray(u, float).reshape(-1, 3), axis=1)
    return (mag > 0.0) & (mag >= min_impulse_mps)


@dataclass
class BurnPlan:
    """What is executed (module docstring): impulses (N, 3) with zeros where no burn is
    made, the re-propagated pre-impulse states (N + 1, 6) at the nodes t_s, what was
    removed, whether the waypoints were kept, and the re-verification (None when nothing
    was removed: the solve's own verification holds)."""

    min_impulse_mps: float
    t_s: np.ndarray
    roe_m: np.ndarray
    dv_rtn_mps: np.ndarray
    removed: int
    removed_mps: float
    retargeted: bool
    waypoint_error_m: float
    verification: VerifyReport | None
    chief: KeplerElements

    @property
    def nodes(self) -> np.ndarray:
        return np.flatnonzero(burn_mask(self.dv_rtn_mps, self.min_impulse_mps))

    @property
    def changed(self) -> bool:
        return self.removed > 0

    @property
    def passed(self) -> bool:
        return self.verification is None or self.verification.passed

    @property
    def fuel_mps(self) -> float:
        return float(np.sum(np.linalg.norm(self.dv_rtn_mps, axis=1)))

    def rtn(self) -> tuple[np.ndarray, np.ndarray]:
        """RTN positions and velocities (N + 1, 3) of the states (the linear map Psi)."""
        y = np.einsum("jab,jb->ja", rtn_map(self.chief, self.t_s), self.roe_m)
        return y[:, :3], y[:, 3:]

    def problem(self) -> str | None:
        """Why the burn plan is not a valid plan (a failed re-verification), or None."""
        if self.passed:
            return None
        assert self.verification is not None
        failed = [c.name for c in self.verification.checks if not c.passed]
        return (f"with the {self.removed} impulses below the minimum impulse "
                f"{self.min_impulse_mps:g} m/s removed the trajectory fails verification "
                f"({'; '.join(failed)})")

    def summary(self) -> str:
        """One line for the terminal."""
        n = int(self.nodes.size)
        if not self.changed:
            return (f"burns: {n} (minimum impulse {self.min_impulse_mps:g} m/s; no smaller "
                    "impulse)")
        kept = ("waypoints kept by retargeting the burns" if self.retargeted else
                f"waypoints off by up to {self.waypoint_error_m:.3g} m")
        ok = "re-verified" if self.passed else "FAILS re-verification"
        return (f"burns: {n} (minimum impulse {self.min_impulse_mps:g} m/s: {self.removed} "
                f"smaller impulses, {self.removed_mps:.3g} m/s in all, removed; {kept}; "
                f"{ok})")

    def rows(self, epoch_iso: list[str] | None = None) -> list[dict[str, Any]]:
        """One record per burn: node, t_s, epoch_utc (when the scenario has an epoch:
        `epoch_iso` holds one ISO text per node), RTN delta-v and magnitude."""
        out = []
        for j in self.nodes:
            dv = self.dv_rtn_mps[j]
            row: dict[str, Any] = {"node": int(j), "t_s": float(self.t_s[j])}
            if epoch_iso is not None:
                row["epoch_utc"] = epoch_iso[j]
            row.update({"dv_rtn_mps": [float(v) for v in dv],
                        "dv_mps": float(np.linalg.norm(dv))})
            out.append(row)
        return out

    def to_json(self, epoch_iso: list[str] | None = None) -> dict[str, Any]:
        return {"min_impulse_mps": self.min_impulse_mps, "n_burns": int(self.nodes.size),
                "fuel_mps": self.fuel_mps, "removed": self.removed,
                "removed_mps": self.removed_mps, "retargeted": self.retargeted,
                "waypoint_error_m": self.waypoint_error_m, "passed": self.passed,
                "verification": (None if self.verification is None
                                 else self.verification.to_dict()),
                "burns": self.rows(epoch_iso)}


def _propagate(chief: KeplerElements, t_s: np.ndarray, x0: np.ndarray, u: np.ndarray
               ) -> np.ndarray:
    return propagate_linear(chief, x0, t_s, u)


def _responses(chief: KeplerElements, t_s: np.ndarray, kept: np.ndarray) -> np.ndarray:
    """d x_j / d u_b (J, 6, B, 3): Phi(t_j, t_b) Gamma(t_b) for j > b, else 0."""
    J = t_s.size
    tb = np.broadcast_to(t_s[kept][:, None], (kept.size, J))
    tj = np.broadcast_to(t_s[None, :], (kept.size, J))
    eff = np.einsum("bjik,bkl->bjil", stm_j2(chief, tb, tj), control_matrix(chief, t_s[kept]))
    eff = eff * (np.arange(J)[None, :] > kept[:, None])[..., None, None]
    return np.transpose(eff, (1, 2, 0, 3))


def _retargets(chief: KeplerElements, t_s: np.ndarray, x0: np.ndarray, x_solved: np.ndarray,
               u: np.ndarray, keep: np.ndarray, wp_nodes: list[int], wp_states: np.ndarray,
               min_impulse_mps: float) -> Iterator[np.ndarray]:
    """The candidate corrections of the kept burns (module docstring, step 2), each u with
    every waypoint reached within RETARGET_TOL_M and every kept burn still at least the
    minimum impulse, made when asked for: the minimum-norm correction, then the one that
    keeps every state closest to the solve's (least squares, the waypoint rows weighted
    WAYPOINT_WEIGHT)."""
    kept = np.flatnonzero(keep)
    if kept.size == 0 or not wp_nodes:
        return
    x = _propagate(chief, t_s, x0, u)
    wp_rows = np.concatenate([np.arange(6 * j, 6 * j + 6) for j in wp_nodes])
    w = np.ones(t_s.size * 6)
    w[wp_rows] = WAYPOINT_WEIGHT
    for tracking in (False, True):
        if tracking:
            a = _responses(chief, t_s, kept).reshape(t_s.size * 6, kept.size * 3)
            lhs, rhs = a * w[:, None], (x_solved - x).reshape(-1) * w
        else:  # only the waypoint nodes' responses
            a = _responses(chief, t_s, kept)[wp_nodes].reshape(-1, kept.size * 3)
            lhs, rhs = a, (wp_states - x[wp_nodes]).reshape(-1)
        cand = u.copy()
        cand[kept] += np.linalg.lstsq(lhs, rhs, rcond=None)[0].reshape(-1, 3)
        xr = _propagate(chief, t_s, x0, cand)
        if (float(np.max(np.abs(xr[wp_nodes] - wp_states))) <= RETARGET_TOL_M
                and bool(np.all(burn_mask(cand[kept], min_impulse_mps)))):
            yield cand


def plan_burns(sc: Scenario, t_s: np.ndarray, x: np.ndarray, u: np.ndarray,
               wps: list[tuple[int, Any]], model: str, missed: bool,
               min_impulse_mps: float = MIN_IMPULSE_DEFAULT_MPS) -> BurnPlan:
    """The burn plan (module docstring) of a solve's arrays: nodes t_s (N+1,), pre-impulse
    qnsROE x (N+1, 6) [m], impulses u (N, 3) [m/s], its waypoints (steps, roe_m), the
    safety model and missed-burn rows it was solved with."""
    min_impulse_mps = check_min_impulse(min_impulse_mps)
    chief = chief_elements(sc.chief)
    u = np.asarray(u, float).reshape(-1, 3)
    keep = burn_mask(u, min_impulse_mps)
    small = ~keep & (np.linalg.norm(u, axis=1) > 0.0)
    removed = int(small.sum())
    if removed == 0:
        return BurnPlan(min_impulse_mps, t_s, x, u, 0, 0.0, True, 0.0, None, chief)
    wp_nodes = [int(v) for v in np.cumsum([s for s, _ in wps])]
    wp_states = np.array([np.asarray(w, float) for _, w in wps], float).reshape(-1, 6)
    x0 = np.asarray(sc.x0_roe_m, float)
    u0 = np.where(keep[:, None], u, 0.0)
    tried = []  # (u, states, report): the first candidate that re-verifies, else the last
    for cand in _retargets(chief, t_s, x0, np.asarray(x, float), u0, keep, wp_nodes,
                           wp_states, min_impulse_mps):
        xc = _propagate(chief, t_s, x0, cand)
        tried.append((cand, xc, verify_arrays(sc, t_s, xc, cand, wps, model, missed,
                                              c_tol=CLEAN_C_TOL)))
        if tried[-1][2].passed:
            break
    reached = bool(tried)
    if not tried:  # no correction reaches the waypoints: the removal alone
        xc = _propagate(chief, t_s, x0, u0)
        tried.append((u0, xc, verify_arrays(sc, t_s, xc, u0, wps, model, missed,
                                            c_tol=CLEAN_C_TOL)))
    u_clean, x_clean, report = tried[-1]
    err = max((float(np.max(np.abs(x_clean[j] - w))) for j, w in zip(wp_nodes, wp_states,
                                                                       strict=True)),
              default=0.0)
    return BurnPlan(min_impulse_mps, t_s, x_clean, u_clean, removed,
                    float(np.sum(np.linalg.norm(u[small], axis=1))), reached, err, report,
                    chief)


def burn_plan(traj: Trajectory, min_impulse_mps: float = MIN_IMPULSE_DEFAULT_MPS
              ) -> BurnPlan:
    """The burn plan of a trajectory; InputError naming the field on a trajectory off the
    node grid or a malformed minimum impulse."""
    traj.check_grid()
    return plan_burns(traj.scenario, traj.t_s, traj.roe_m, traj.dv_rtn_mps,
                      traj.waypoint_pairs, traj.safety_model, traj.missed_burn_safe,
                      min_impulse_mps)


def with_burn_plan(traj: Trajectory, min_impulse_mps: float | None = None
                   ) -> tuple[Trajectory, BurnPlan]:
    """The trajectory with its `burn_plan` record (what `plan` and `solve` write into
    trajectory.json beside the solved arrays), and the plan (min_impulse_mps None: the
    default)."""
    plan = burn_plan(traj, MIN_IMPULSE_DEFAULT_MPS if min_impulse_mps is None
                     else min_impulse_mps)
    return traj.with_record("burn_plan", plan.to_json(epoch_stamps(traj.scenario,
                                                                   plan.t_s))), plan


def epoch_stamps(sc: Scenario, t_s: np.ndarray) -> list[str] | None:
    """ISO 8601 UTC (Z) of each node when the scenario has an epoch, else None."""
    if sc.epoch_utc is None:
        return None
    return Epoch.parse(sc.epoch_utc).iso_list(np.asarray(t_s, float), zulu=True)
