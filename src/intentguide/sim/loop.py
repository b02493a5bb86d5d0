"""The closed loop of a batch of Monte Carlo runs, node by node.

Every run starts at the plan's x0 plus a navigation error (the plan was made from an
estimate) and is flown in the nonlinear two-body + J2 truth (`astro.truth.propagate_pairs`;
the runs of a batch are integrated together, each column on its own, so a run's result
does not depend on the batch it is in). At each node j of a run:
1. a safe mode starting at j stops every burn for the passive-safety horizon (then the
   remaining schedule resumes, delayed by the drift, or the run stops);
2. with re-planning, where the current plan burns (|dv| >= BURN_MIN_MPS), MIN_RESOLVE_STEPS
   before each waypoint (the last chance to correct the arrival), after a missed burn and
   on resuming from safe mode, the navigation estimate (the true mean
   qnsROE plus N(0, diag((rho s)^2)), safety.covariance's model, plus the run's bias) is
   taken and the remaining plan re-solved from it (`replan.Replanner`), unless the next
   waypoint is nearer than MIN_RESOLVE_STEPS; a failed re-solve keeps the previous plan
   and is recorded;
3. the burn is executed: (1 + s) dv + the Gates execution error of dv (separation model:
   the fixed term ramps in below the minimum impulse; impulses below BURN_MIN_MPS are not
   executed), or skipped when it is the missed burn;
4. the truth is integrated to node j + 1, the range sampled SAMPLES_PER_STEP times.
The true mean qnsROE (of the estimate, the waypoint arrivals and the terminal state) is the
truth's osculating qnsROE less the mean -> osculating offset, linearised about the planned
state of that node (`flown.mean_offsets`)."""

from __future__ import annotations

import time
from dataclasses import dataclass, field

import numpy as np

from ..astro.roe import (
    eci_to_oe,
    eci_to_rtn_relative,
    oe_to_roe,
    roe_eci_jacobian,
    rtn_basis,
)
from ..astro.truth import osculating_pairs, propagate_pairs
from ..safety.covariance import exe_cov, nav_std_coeffs
from ..scenario.domains import distance_to_domain
from .flown import FlownPlan
from .replan import Replanner, carried_reference
from .settings import (
    BURN_MIN_MPS,
    MIN_RESOLVE_STEPS,
    SAMPLES_PER_STEP,
    TERMINAL_TOL_M,
    SimSettings,
)

CHOLESKY_JITTER_M2 = 1e-18
"""Added to the execution covariance [(m/s)^2] before its Cholesky factor."""


@dataclass
class RunRecord:
    """One run's outcome. terminal_error_m: the final true mean qnsROE against the nominal
    plan's final waypoint, terminal_plan_error_m: against the final state of the run's
    last plan (what the guidance aimed at). dv_mps the executed impulses (command, thrust scale and
    execution error: what the thrusters deliver), dv_commanded_mps the guidance's commands.
    Times in seconds since t0; range_m (end_node * S + 1,) the true
    range at the samples of t = (j + i / S) dt; waypoint_roe_m (K, 6) the true mean qnsROE
    at each waypoint's (possibly delayed) node; events, in order, one line each."""

    index: int
    seed: int
    min_range_m: float = np.inf
    min_range_t_s: float = 0.0
    koz_entries: int = 0
    dv_mps: float = 0.0
    dv_commanded_mps: float = 0.0
    terminal_error_m: float = np.nan
    terminal_plan_error_m: float = np.nan
    terminal_distance_m: float = np.nan
    terminal_in_domain: bool = False
    terminal_roe_m: list[float] = field(default_factory=list)
    resolves: int = 0
    resolve_failures: int = 0
    resolve_s: list[float] = field(default_factory=list)
    missed_burn_node: int = -1
    safe_mode_node: int = -1
    end_s: float = 0.0
    wall_s: float = 0.0
    events: list[str] = field(default_factory=list)
    range_m: np.ndarray = field(default_factory=lambda: np.zeros(0))
    waypoint_roe_m: np.ndarray = field(default_factory=lambda: np.zeros((0, 6)))


class _Run:
    """The state of one run between nodes: its random stream, its current plan (over
    global nodes), waypoint nodes, faults and accumulators."""

    def __init__(self, flown: FlownPlan, cfg: SimSettings, index: int, seed: int,
                 last: int) -> None:
        self.rng = np.random.default_rng(seed)
        self.rec = RunRecord(index, seed)
        self.cfg = cfg
        scale = cfg.error_scale
        self.z0 = self.rng.standard_normal(6) * scale           # error of the start
        self.bias = self.rng.standard_normal(6) * cfg.nav_bias_sigma
        self.thrust = 1.0 + cfg.thrust_scale_sigma * float(self.rng.standard_normal())
        burns = flown.burn_nodes
        self.missed = -1
        if cfg.missed_burn == "random" and burns:
            self.missed = burns[int(self.rng.integers(len(burns)))]
        elif isinstance(cfg.missed_burn, int) and cfg.missed_burn < len(burns):
            self.missed = burns[cfg.missed_burn]
        self.safe = int(self.rng.integers(flown.N)) if cfg.safe_mode is not None else -1
        self.rec.missed_burn_node, self.rec.safe_mode_node = self.missed, self.safe
        self.u = np.zeros((last, 3))
        self.x = np.zeros((last + 1, 6))
        self.u[:flown.N] = flown.u_mps
        self.x[:flown.N + 1] = flown.x_m
        self.wp = list(flown.wp_nodes)
        self.end = flown.N
        self.drift_until = -1
        self.force: set[int] = set()
        self.ranges: list[np.ndarray] = []
        self.arrivals = np.full((len(self.wp), 6), np.nan)
        self.t_start = time.perf_counter()
        self.busy_s = 0.0

    def next_wp(self, j: int) -> int:
        """Index of the first waypoint whose node is after j."""
        return next(k for k, n in enumerate(self.wp) if n > j)

    def enter_safe_mode(self, j: int, flown: FlownPlan) -> None:
        """No burn from j for the horizon's steps; the schedule after j moves by the drift
        (and by the steps a re-solve needs to the next waypoint) or the run stops."""
        drift = flown.drift_steps
        if self.cfg.safe_mode == "stop":
            self.end = j + drift
            self.drift_until = self.end
            self.rec.events.append(f"node {j}: safe mode, drift {drift} steps, then stop")
            return
        k = self.next_wp(j)
        shift = drift + max(0, MIN_RESOLVE_STEPS - (self.wp[k] - j))
        n = self.end - j
        self.u[j + shift:j + shift + n] = self.u[j:j + n].copy()
        self.u[j:j + shift] = 0.0
        self.x[j + shift:j + shift + n + 1] = self.x[j:j + n + 1].copy()
        self.wp = [w + shift if w > j else w for w in self.wp]
        if self.missed > j:
            self.missed += shift
        self.end += shift
        self.drift_until = j + shift
        self.force.add(j + shift)
        self.rec.events.append(f"node {j}: safe mode, drift {shift} steps, then resume")


def _true_mean_roe(flown: FlownPlan, chief_eci: np.ndarray, dep_eci: np.ndarray, node: int
                   ) -> np.ndarray:
    """Mean qnsROE (k, 6) of deputies from the truth at a node (`FlownPlan.mean_roe`)."""
    c = np.broadcast_to(eci_to_oe(chief_eci), (dep_eci.shape[0], 6))
    return flown.mean_roe(oe_to_roe(c, eci_to_oe(dep_eci)), node)


def _entries(ratio: np.ndarray) -> int:
    """Entries into the keep-out zone along a sampled distance ratio (< 1 inside)."""
    inside = ratio < 1.0
    return int(inside[0]) + int(np.sum(inside[1:] & ~inside[:-1]))


def fly_batch(flown: FlownPlan, cfg: SimSettings, indices: list[int], seeds: list[int]
              ) -> list[RunRecord]:
    """The runs `indices` (their seeds) of a simulation, flown together (module
    docstring)."""
    dt, S = flown.dt_s, SAMPLES_PER_STEP
    last = flown.last_node
    flown.prepare()
    runs = [_Run(flown, cfg, i, s, last) for i, s in zip(indices, seeds, strict=True)]
    replanner = Replanner(flown, pinned=cfg.replan_waypoints == "pinned")
    nav_s = nav_std_coeffs(flown.scenario.beta) * cfg.error_scale
    # truth start: the plan's x0 (mean) mapped to osculating, plus each run's start error
    c0, d0 = osculating_pairs(flown.chief, np.zeros(1), flown.x_m[:1])
    jac = roe_eci_jacobian(flown.chief.at(np.zeros(1)), flown.x_m[:1])[0]
    chief = c0[0]
    rho0 = float(_ranges(chief, d0)[0])
    dep = np.array([d0[0] + jac @ (rho0 * nav_s * r.z0) for r in runs]).reshape(-1, 6)
    t_eval = np.linspace(0.0, dt, S + 1)
    koz = flown.koz
    live = list(range(len(runs)))
    j = 0
    while live:
        mean = _true_mean_roe(flown, chief, dep[live], j)
        rng_now = _ranges(chief, dep[live])
        R = rtn_basis(chief)
        still = []
        for pos, r_i in enumerate(live):
            r = runs[r_i]
            t_run = time.perf_counter()
            if j in r.wp:
                r.arrivals[r.wp.index(j)] = mean[pos]
            if j == r.end:
                _finish(r, flown, mean[pos], j)
                continue
            still.append(r_i)
            if j == r.safe:
                r.enter_safe_mode(j, flown)
            if j < r.drift_until:
                r.busy_s += time.perf_counter() - t_run
                continue
            burn = np.linalg.norm(r.u[j]) >= BURN_MIN_MPS
            k = r.next_wp(j)
            correction = r.wp[k] - j == MIN_RESOLVE_STEPS
            if cfg.replan == "every-burn" and (burn or correction or j in r.force):
                if r.wp[k] - j >= MIN_RESOLVE_STEPS:
                    x_hat = mean[pos] + rng_now[pos] * nav_s * (
                        r.rng.standard_normal(6) + r.bias)
                    ref = carried_reference(flown, j, r.x[j:r.end + 1], r.u[j:r.end], x_hat)
                    res = replanner.resolve(j, r.wp[k:], list(range(k, len(r.wp))), x_hat,
                                            ref)
                    r.rec.resolves += 1
                    r.rec.resolve_s.append(res.wall_s)
                    if res.ok:
                        assert res.x is not None and res.u is not None
                        r.x[j:r.end + 1], r.u[j:r.end] = res.x, res.u
                    else:
                        r.rec.resolve_failures += 1
                        r.rec.events.append(f"node {j}: re-solve {res.status}; kept the "
                                            f"previous plan")
            u = r.u[j]
            if j == r.missed:
                r.rec.events.append(f"node {j}: burn missed ({np.linalg.norm(u) * 1e3:.3g} "
                                    "mm/s)")
                r.force.add(j + 1)
            elif np.linalg.norm(u) >= BURN_MIN_MPS:
                L = np.linalg.cholesky(exe_cov(u, burn_only=True)
                                       + CHOLESKY_JITTER_M2 * np.eye(3))
                dv = r.thrust * u + cfg.error_scale * (L @ r.rng.standard_normal(3))
                dep[r_i, 3:] += R.T @ dv
                r.rec.dv_mps += float(np.linalg.norm(dv))
                r.rec.dv_commanded_mps += float(np.linalg.norm(u))
            r.busy_s += time.perf_counter() - t_run
        live = still
        if not live:
            break
        t_prop = time.perf_counter()
        ch, dp = propagate_pairs(chief[None], dep[live], np.zeros(len(live), np.intp), t_eval)
        rho, _ = eci_to_rtn_relative(ch[:, :1, :], dp)                     # (S+1, k, 3)
        ratio = koz.distance_ratio(rho)
        share = (time.perf_counter() - t_prop) / len(live)
        for pos, r_i in enumerate(live):
            runs[r_i].ranges.append(np.stack([np.linalg.norm(rho[:, pos], axis=-1),
                                              ratio[:, pos]]))
            runs[r_i].busy_s += share
        chief = ch[-1, 0]
        dep[live] = dp[-1]
        j += 1
    return [r.rec for r in runs]


def _ranges(chief_eci: np.ndarray, dep_eci: np.ndarray) -> np.ndarray:
    """True ranges (k,) of deputies (k, 6) from the chief (6,)."""
    rho, _ = eci_to_rtn_relative(chief_eci[None], dep_eci)
    return np.linalg.norm(rho, axis=-1)


def _finish(r: _Run, flown: FlownPlan, mean: np.ndarray, j: int) -> None:
    """The run's end at node j: terminal error and domain, the range record."""
    rec = r.rec
    target = flown.wp_states_m[-1]
    rec.terminal_roe_m = [float(v) for v in mean]
    rec.terminal_error_m = float(np.linalg.norm(mean - target))
    rec.terminal_plan_error_m = float(np.linalg.norm(mean - r.x[j]))
    rec.terminal_distance_m = float(distance_to_domain(mean, flown.domains[-1], flown.scale))
    rec.terminal_in_domain = bool(rec.terminal_distance_m <= TERMINAL_TOL_M)
    S = SAMPLES_PER_STEP
    if r.ranges:
        both = np.concatenate([r.ranges[0][:, :1]] + [b[:, 1:] for b in r.ranges], axis=1)
    else:
        both = np.zeros((2, 1))
    rec.range_m = both[0].astype(np.float64)
    ratio = both[1]
    i = int(np.argmin(both[0]))
    rec.min_range_m = float(both[0][i])
    rec.min_range_t_s = float(i * flown.dt_s / S)
    rec.koz_entries = _entries(ratio)
    rec.end_s = float(j * flown.dt_s)
    rec.waypoint_roe_m = r.arrivals
    rec.wall_s = r.busy_s
