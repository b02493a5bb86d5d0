"""Independent verification of a trajectory: recompute, never trust the solver.

`verify` checks a `scp.trajectory.Trajectory`, whether it was just solved
(`Trajectory.of_solution`) or read from a file or a request body (`Trajectory.from_json`).

Checks (each with its limit; the report passes only if all pass):
- dynamics residual: x_{j+1} - Phi(t_{j+1}, t_j)(x_j + Gamma_j u_j), recomputed;
- initial state and waypoint residuals;
- fuel recomputed from the impulses vs the stored metric;
- passive safety (chance constraint) on a drift grid 10x finer than the optimizer's (500
  samples per orbit of the scenario's horizon drift_orbits, tau = 0 included), under the
  safety model the trajectory was solved with: c <= 0 at every sample, no tolerance (the
  SCP's dense pass guarantees it for converged plans); the samples are those of
  `safety.passive.dense_values` (every sample within one optimizer interval of each
  maximum that could reach 0; tested against the whole grid);
- nonlinear J2 truth (astro.truth): from every node's planned post-impulse state, the
  free drift over the horizon; minimum keep-out distance (sphere r_koz_m or the RTN
  ellipsoid koz_semi_axes_rtn_m), and the one-step node-to-node error (limit 0.75 m up to
  node ranges of 400 m, in proportion to the largest node range beyond);
- open-loop truth of the whole controlled trajectory (its own, looser tolerance, since an
  impulse leaves an O(J2) mean-da error that grows along-track; docs/VALIDATION.md);
- optional Monte Carlo (mc > 0): per node, draws of the post-impulse state from
  Sigma_j0 = Sigma_nav + Gamma Sigma_exe Gamma^T, propagated with process noise through
  the drift samples (linear model, safety.montecarlo); the per-node probability that any
  drift sample enters the keep-out zone, against the design risk.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass, field
from typing import Any

import numpy as np

from ..astro.elements import KeplerElements
from ..astro.stm import control_matrix, rtn_map, stm_j2
from ..astro.truth import propagate_relative
from ..errors import InputError
from ..safety.covariance import design_risk_per_drift, normal_sf
from ..safety.montecarlo import monte_carlo
from ..safety.passive import (
    DENSE_FACTOR,
    SAMPLES_PER_ORBIT,
    DriftGrid,
    dense_values,
)
from ..safety.plan_truth import PlanTruth, drift_rtn, post_impulse
from ..safety.report import truth_tau as report_tau
from ..safety.start import koz_of
from ..scenario.context import chief_elements
from ..schemas import Scenario
from .trajectory import Trajectory

# Limits, each with the reason for its size.
DYN_RESIDUAL_M = 1e-3          # conic solver accuracy (~1e-8 relative) on states of ~100 m
WAYPOINT_RESIDUAL_M = 1e-3
FUEL_REL = 1e-9
FINE_FACTOR = DENSE_FACTOR     # verification drift grid / optimizer drift grid
FINE_C_TOL = 0.0               # c on the fine grid: no tolerance (the dense guarantee)
# truth vs linear, one step from each node, with truth.mean_to_osculating (all elements):
# measured worst 0.255 m on the first 10 solved heuristic cases (i = 1-11) of
# sample_scenario(20261213, i), rng default_rng([20261213, i, 1]), scp.api.solve
# (0.343 m over 46 solved cases i < 50, about 1e-3 x max range, ranges 210-400 m); 0.87 m
# with the a-only map (mean_to_osculating_a) that the former limit of 2.0 m was set for.
TRUTH_STEP_ERR_M = 0.75
# ... for node ranges up to TRUTH_STEP_REF_RANGE_M; beyond it the limit grows in proportion
# to the largest node range (the linear model's one-step error does: 12 solved cases per row
# of `eval.generalisation`, seed 1515, neural waypointer: 0.16-0.30 m at 176-360 m (paper),
# 0.25-0.45 m at 271-539 m (r_koz 60 m), 0.45-0.74 m at 473-911 m (r_koz 100 m), about
# 8.5e-4 x the range in each row; the domains grow with r_koz above 40 m, `domains`).
TRUTH_STEP_REF_RANGE_M = 400.0
OPEN_LOOP_ERR_M = 15.0         # open loop, whole trajectory (J2 mean-da error of impulses)
TRUTH_SAMPLES_PER_ORBIT = 240  # truth drift arcs: samples per orbit of the horizon
MC_CONFIDENCE_SIGMA = 3.0


@dataclass
class Check:
    name: str
    passed: bool
    value: float
    limit: float
    detail: str = ""


@dataclass
class VerifyReport:
    passed: bool
    status: str
    checks: list[Check] = field(default_factory=list)

    def to_dict(self) -> dict[str, Any]:
        return {"passed": self.passed, "status": self.status,
                "checks": [asdict(c) for c in self.checks]}

    def lines(self) -> list[str]:
        return [f"{'PASS' if c.passed else 'FAIL'}  {c.name}: {c.value:.6g} (limit {c.limit:.6g})"
                + (f"  {c.detail}" if c.detail else "") for c in self.checks]


def truth_tau(chief: KeplerElements, t_s: np.ndarray, drift_orbits: float = 1.0,
              n_eval: int = TRUTH_SAMPLES_PER_ORBIT) -> np.ndarray:
    """Drift offsets [s] of `truth_drift_arcs`: n_eval per orbit over drift_orbits chief
    orbits, and one step dt (the node-to-node comparison)."""
    T = chief.period_s * drift_orbits
    n = max(2, int(np.ceil(n_eval * drift_orbits)))
    return np.unique(np.concatenate([np.linspace(0.0, T, n), [float(t_s[1] - t_s[0])]]))


def truth_drift_arcs(chief: KeplerElements, t_s: np.ndarray, x: np.ndarray, u: np.ndarray,
                     n_eval: int = TRUTH_SAMPLES_PER_ORBIT, drift_orbits: float = 1.0,
                     shared: PlanTruth | None = None) -> dict[str, np.ndarray]:
    """Nonlinear truth from every node's planned post-impulse state (the last node: x_N),
    drift_orbits chief orbits of free drift (n_eval samples per orbit), all nodes
    integrated together (the ODE is autonomous); from `shared` when given.

    Returns tau grid, relative RTN positions (J, n_tau, 3), and the truth state one step
    later (J-1, 3) for the node-to-node comparison."""
    tau = truth_tau(chief, t_s, drift_orbits, n_eval)
    rtn = drift_rtn(chief, t_s, post_impulse(chief, t_s, x, u), tau, shared)  # (J, n, 3)
    k = int(np.searchsorted(tau, float(t_s[1] - t_s[0])))
    return {"tau_s": tau, "rtn_m": rtn, "step_rtn_m": rtn[:-1, k]}


def plan_truth(traj: Trajectory) -> PlanTruth:
    """The truth drifts shared by `verify` and the safety report
    (`scp.certify.trajectory_safety`) of one trajectory, over the scenario's horizon."""
    chief = traj.chief
    H = traj.scenario.drift_orbits
    return PlanTruth(chief, traj.t_s, traj.roe_m, traj.dv_rtn_mps,
                     [truth_tau(chief, traj.t_s, H), report_tau(chief, H)])


def verify(traj: Trajectory, mc: int = 0, seed: int = 0, truth: bool = True,
           shared: PlanTruth | None = None) -> VerifyReport:
    """The checks (module docstring) of a trajectory: its arrays, its waypoints and its
    stored fuel metric (none: no such check), under the safety model it was solved with;
    InputError naming the field on a malformed one; the truth from `shared`
    (`plan_truth`) when given."""
    traj.check_grid()
    stored = (traj.metrics or {}).get("fuel_mps")
    return _verify(traj.scenario, traj.t_s, traj.roe_m, traj.dv_rtn_mps, traj.waypoint_pairs,
                   stored, traj.status, mc, seed, truth, traj.safety_model,
                   traj.missed_burn_safe, shared=shared)


def verify_arrays(sc: Scenario, t_s: np.ndarray, x: np.ndarray, u: np.ndarray,
                  wps: list[tuple[int, Any]], model: str, missed: bool = False,
                  c_tol: float = FINE_C_TOL) -> VerifyReport:
    """The model checks (dynamics, x0 and waypoint residuals, the chance constraint on the
    fine drift grid with tolerance c_tol) of arrays that are not a solve's (a burn plan,
    `scp.burns`): no stored fuel, no truth, no Monte Carlo."""
    return _verify(sc, t_s, x, u, wps, None, "converged", 0, 0, False, model, missed, c_tol)


def _verify(sc: Scenario, t_s: np.ndarray, x: np.ndarray, u: np.ndarray,
            wps: list[tuple[int, Any]], stored: float | None, status: str, mc: int,
            seed: int, truth: bool, model: str, missed: bool = False,
            c_tol: float = FINE_C_TOL, shared: PlanTruth | None = None) -> VerifyReport:
    """The checks of the arrays (t_s (N+1,), pre-impulse qnsROE x (N+1, 6) [m], impulses
    u (N, 3) [m/s]), the waypoints (steps, roe_m) and the stored fuel metric, under the
    safety model `model` the trajectory was solved with; c_tol: the fine grid's tolerance
    on c (FINE_C_TOL for a solve)."""
    chief = chief_elements(sc.chief)
    koz = koz_of(sc)
    H = sc.drift_orbits
    checks: list[Check] = []
    J = t_s.size
    # 1. dynamics and boundary conditions
    phi = stm_j2(chief, t_s[:-1], t_s[1:])
    gam = control_matrix(chief, t_s)
    pred = np.einsum("jab,jb->ja", phi, x[:-1] + np.einsum("jab,jb->ja", gam[:-1], u))
    res = float(np.max(np.abs(pred - x[1:])))
    checks.append(Check("dynamics residual [m]", res <= DYN_RESIDUAL_M, res, DYN_RESIDUAL_M))
    r0 = float(np.max(np.abs(x[0] - np.asarray(sc.x0_roe_m))))
    checks.append(Check("initial state residual [m]", r0 <= WAYPOINT_RESIDUAL_M, r0,
                        WAYPOINT_RESIDUAL_M))
    if wps:
        nodes = np.cumsum([steps for steps, _ in wps])
        if nodes[-1] != J - 1:
            raise InputError("trajectory.waypoints", f"steps sum to {nodes[-1]}, but the "
                             f"trajectory has N = {J - 1}")
        wres = float(max(np.max(np.abs(x[j] - np.asarray(roe_m)))
                         for j, (_, roe_m) in zip(nodes, wps, strict=True)))
        checks.append(Check("waypoint residual [m]", wres <= WAYPOINT_RESIDUAL_M, wres,
                            WAYPOINT_RESIDUAL_M))
    fuel = float(np.sum(np.linalg.norm(u, axis=1)))
    if stored is not None:
        rel = abs(fuel - stored) / max(fuel, 1e-12)
        checks.append(Check("fuel recomputed (relative)", rel <= FUEL_REL, rel, FUEL_REL,
                            f"{fuel:.6f} m/s"))
    # 2. chance constraint on a finer drift grid
    c_fine, f_fine = dense_values(chief, t_s, x, u, koz, sc.beta, H,
                                  SAMPLES_PER_ORBIT * FINE_FACTOR, model=model)
    cmax = float(c_fine.max())
    jw, iw = np.unravel_index(int(np.argmax(c_fine)), c_fine.shape)
    n_fine = c_fine.shape[1]
    d_min = float(np.sqrt(max(float(f_fine.min()), 0.0)))
    dist = (f"{koz.scale_m * d_min:.1f} m" if koz.is_sphere else
            f"keep-out distance ratio {d_min:.3f}")
    checks.append(Check(f"passive safety, {n_fine}-sample drift grid over {H:g} "
                        f"orbit(s) (max c, {model} model)", cmax <= c_tol, cmax, c_tol,
                        f"worst node {jw}, tau {iw * H * chief.period_s / (n_fine - 1):.0f}"
                        f" s; min deterministic {dist}; {koz.describe()}"))
    if missed:  # the plan was solved to be safe with any burn missed: that row as well
        c_m, _ = dense_values(chief, t_s, x, u, koz, sc.beta, H, SAMPLES_PER_ORBIT * FINE_FACTOR,
                              model=model, missed=True)
        cm = float(c_m.max())
        checks.append(Check(f"passive safety with any burn missed, {n_fine}-sample drift "
                            f"grid over {H:g} orbit(s) (max c, {model} model)",
                            cm <= c_tol, cm, c_tol,
                            f"worst node {int(np.argmax(c_m.max(axis=1)))}"))
    # 3. nonlinear truth
    if truth:
        arcs = truth_drift_arcs(chief, t_s, x, u, drift_orbits=H, shared=shared)
        if koz.is_sphere:
            rng_min = np.linalg.norm(arcs["rtn_m"], axis=-1).min(axis=1)
            jmin = int(np.argmin(rng_min))
            checks.append(Check("truth drift arcs: min range - r_koz [m]",
                                bool(rng_min.min() >= sc.r_koz_m),
                                float(rng_min.min() - sc.r_koz_m), 0.0,
                                f"node {jmin}, {J} arcs of {H:g} orbit(s)"))
        else:
            d_min = koz.distance_ratio(arcs["rtn_m"]).min(axis=1)
            jmin = int(np.argmin(d_min))
            checks.append(Check("truth drift arcs: min keep-out distance ratio - 1",
                                bool(d_min.min() >= 1.0), float(d_min.min() - 1.0), 0.0,
                                f"node {jmin}, {J} arcs of {H:g} orbit(s); {koz.describe()}"))
        lin = np.einsum("jab,jb->ja", rtn_map(chief, t_s)[:, :3, :], x)
        step_err = float(np.max(np.linalg.norm(arcs["step_rtn_m"] - lin[1:], axis=1)))
        range_max = float(np.max(np.linalg.norm(lin, axis=1)))
        step_lim = TRUTH_STEP_ERR_M * max(1.0, range_max / TRUTH_STEP_REF_RANGE_M)
        checks.append(Check("truth vs plan, one step from each node [m]",
                            step_err <= step_lim, step_err, step_lim,
                            f"largest node range {range_max:.0f} m" if step_lim > TRUTH_STEP_ERR_M
                            else ""))
        start = None
        if shared is not None:
            c0, d0 = shared.osculating(chief, t_s[:1], x[:1])
            start = (c0[0], d0[0])
        ol = propagate_relative(chief, x[0], t_s, impulses=[(t_s[j], u[j]) for j in range(J - 1)],
                                start_eci=start)
        ol_err = float(np.max(np.linalg.norm(ol.rtn_m - lin, axis=1)))
        checks.append(Check("open-loop truth vs plan, whole trajectory [m]",
                            ol_err <= OPEN_LOOP_ERR_M, ol_err, OPEN_LOOP_ERR_M))
    # 4. Monte Carlo
    if mc > 0:
        grid = DriftGrid.build(chief, t_s, koz, sc.beta, H, model=model)
        p = monte_carlo(grid, chief, x, u, sc.beta, mc, seed)
        # the model's bound per drift (separation), else the paper's per-sample risk
        # Phi(-q) (normal survival function) against a per-drift frequency (as the paper)
        per_drift = design_risk_per_drift(model)
        delta = normal_sf(grid.q) if per_drift is None else per_drift
        limit = delta + MC_CONFIDENCE_SIGMA * np.sqrt(delta * (1 - delta) / mc)
        checks.append(Check("Monte Carlo: max per-node drift violation probability",
                            bool(p.max() <= limit), float(p.max()), float(limit),
                            f"{mc} draws per node, seed {seed}, design risk {delta:.2e}, "
                            f"worst node {int(np.argmax(p))}, mean {p.mean():.2e}"))
    return VerifyReport(all(c.passed for c in checks), status, checks)
