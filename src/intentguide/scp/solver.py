"""Penalised SCvx with line search (Mao, Szmuk, Acikmese 2016; Malyuta et al. 2022) for
paper eq. 1, finished by a dense check-and-tighten pass.

This is not SCvx* (Oguri 2023): there are no Lagrange-multiplier (augmented Lagrangian)
updates; the safety slack is priced by an exact-penalty weight w that is raised when the
iterates stall while violated.

The loop, one named step each (SCPSolver methods):
1. `_linearize`: at the reference (x, u), the K worst drift samples of each node are
   linearised (value and gradient of c = 1 - f + q sigma, the 3-sigma term included);
   the rows ask c <= -(row_margin + phase margin) to keep a buffer for samples not
   linearised this iteration.
2. `_solve_subproblem`: the convex subproblem (problem.py) inside an l_inf trust region
   of radius r on the states; a conic failure retries with r * retry_shrink while
   r > retry_floor_factor * trust_min_m, otherwise the status is solver_error.
3. `_evaluate_step`: the exact-penalty merit J = fuel + w sum_j max(0, max_i c_ji + m)
   (m the phase margin) at the new point; ratio = actual / predicted decrease, the
   prediction from the subproblem's model objective L: pred = J - L. A step is accepted
   if ratio >= rho0, or (the prediction is small and the merit does not rise by more
   than tol_abs_mps); a rejected step backtracks along z + a (z* - z) for a in
   line_search (linear dynamics and waypoints hold on the whole segment), accepted at
   the first a with actual >= rho1 a pred. Screening (long horizons, `SCREEN_MIN_SAMPLES`
   samples per node or more): a trial's merit is first bounded from below on the samples
   of the current iterate's SCREEN_MAXIMA largest local maxima of c per node (the maxima
   move little within a trust region; `_merit_bound`); both tests
   are monotone in the merit, so a trial that fails at the bound fails at the value and
   is rejected without the full grid; one that passes gets the full merit. The iterates
   are those of the full merit; a rejected step's recorded actual decrease and ratio are
   then the bound's (upper bounds of the true ones).
4. `_update_trust`: ratio < rho1: r = max(min(r, step) * trust_shrink, trust_min_m);
   ratio > rho2: r = min(max(r, step) * trust_growth, trust_max_m).
5. `_stopping`: when stationary, i.e. pred <= tol_rel |J| + tol_abs_mps, or r <=
   trust_min_m, or the state step <= step_tol_m:
   - max violation <= violation_tol: the phase is done;
   - only pinned nodes violate (post-impulse states fixed by waypoints, and node N): the
     problem is infeasible (no weight can help);
   - w < weight_max: w = min(w * weight_growth, weight_max), r = max(r, trust_radius_m),
     and the loop goes on;
   - otherwise: infeasible.
   The loop also ends at max_iterations (status max_iterations, counted over both
   phases) and on a conic failure (solver_error).

Phases. The optimizer's drift grid has samples_per_orbit samples per orbit of the horizon
H (`TransferProblem.drift_orbits`), tau = 0 included. When the first phase has converged
(at the convex warm start or in the loop), the dense check evaluates c on the
verification grid (dense_factor times the samples, the grid `scp.verify` checks) and
estimates its peak between samples by the parabola through each sample and its
neighbours (`safety.passive.interpolated_peak`). If that peak is > 0, exchange rounds
(at most dense_rounds) add the dense_add worst dense samples of every node to the
optimizer's grid and rerun the loop with phase margin m = dense_margin (asking c <=
-dense_margin there); the result is `converged` only once the dense peak is <= 0. So a
converged trajectory satisfies c <= 0 with no tolerance on the verification grid, and
between its samples to the parabola's accuracy (tests check a grid 4x finer).
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import asdict, dataclass, field, replace
from functools import cached_property
from typing import Any

import numpy as np

from ..astro.elements import KeplerElements
from ..astro.stm import stm_j2
from ..errors import InputError
from ..safety.koz import KeepOutZone
from ..safety.passive import (
    DENSE_FACTOR,
    DRIFT_ORBITS_DEFAULT,
    SAFETY_MODEL_DEFAULT,
    SAFETY_MODELS,
    SAMPLES_PER_ORBIT,
    DriftGrid,
    check_model,
    coarse_matches,
    dense_values,
    interpolated_peak,
)
from ..safety.start import waypoint_overlap_note
from .problem import ConicSolution, ConvexSubproblem, WaypointRegion

WAYPOINT_REGIONS = ("learned", "all", "none")
"""Which waypoints the optimizer may move inside their domain boxes: "learned" those of the
heuristic and learned waypoint stages (operator-given waypoints stay pinned), "all", or
"none" (every waypoint pinned, the paper's problem)."""


@dataclass(frozen=True)
class SCPSettings:
    """Every factor of the loop (module docstring, steps 1-5). Reference values of the
    paper's public code where it states them."""

    max_iterations: int = 100           # SCP iterations, both phases together
    trust_radius_m: float = 20.0        # initial l_inf trust radius on states [m]
    trust_min_m: float = 1e-3           # floor of the radius; reaching it is stationarity
    step_tol_m: float = 0.1             # stationary when the state step is this small [m]
    trust_max_m: float = 500.0
    trust_shrink: float = 0.5           # radius factor below rho1 (from the step taken)
    trust_growth: float = 3.0           # radius factor above rho2
    retry_shrink: float = 0.5           # radius factor after a conic failure
    retry_floor_factor: float = 10.0    # retry only while r > this * trust_min_m
    weight: float = 10.0                # initial penalty weight on safety slack [m/s]
    weight_max: float = 1e4
    weight_growth: float = 10.0
    rho0: float = 0.0                   # reject below
    rho1: float = 0.25                  # shrink below; line-search acceptance fraction
    rho2: float = 0.7                   # grow above
    ratio_exact_tol: float = 1e-12      # pred <= 0: ratio 1 if |actual| <= this, else -1
    tol_rel: float = 3e-3               # stationary: predicted decrease / merit
    tol_abs_mps: float = 1e-5
    violation_tol: float = 1e-6         # on c + phase margin (dimensionless)
    k_worst: int = 4                    # drift samples linearised per node (the K worst)
    line_search: tuple[float, ...] = (0.5, 0.25, 0.125)
    row_margin: float = 0.01            # linearised rows require c <= -margin (a buffer for
    #                                     samples not linearised this iteration)
    samples_per_orbit: int = SAMPLES_PER_ORBIT   # optimizer drift samples per orbit
    dense_check: bool = True            # the final check-and-tighten pass (docstring)
    dense_factor: int = DENSE_FACTOR    # dense grid / optimizer grid (= verification grid)
    dense_margin: float = 5e-3          # the tightening pass asks c <= -dense_margin at
    #                                     the dense samples it adds (a buffer for the others)
    dense_add: int = 4                  # dense samples added per node per exchange round
    dense_rounds: int = 4               # exchange rounds before giving up (infeasible)
    # Clarabel settings. Iterative refinement of the KKT solves is off: measured 2x faster
    # per conic solve on this problem with identical statuses and fuel (benchmarks/).
    # Gap and feasibility tolerances 1e-10 instead of Clarabel's 1e-8: a sum of norms often
    # has a flat optimal face; at 1e-8 the direct and the cvxpy formulation stop at
    # different points of it and the SCP then reaches different local optima (4 of 177
    # bench cases differed by 0.2-1 % in fuel); at 1e-10 both land on its centre (0 of 177)
    # for about 10 % more conic time.
    clarabel: dict | None = field(default_factory=lambda: {
        "iterative_refinement_enable": False, "tol_gap_abs": 1e-10, "tol_gap_rel": 1e-10,
        "tol_feas": 1e-10})
    backend: str = "clarabel"           # clarabel (direct sparse) | cvxpy-dpp | cvxpy-rebuild
    safety_model: str = SAFETY_MODEL_DEFAULT  # safety.passive.SAFETY_MODELS
    waypoint_regions: str = "learned"   # WAYPOINT_REGIONS
    missed_burn_safe: bool = False      # also the drift from every pre-impulse state x_j
    #                                     (burn j missed: navigation error only)

    def __post_init__(self) -> None:
        check_model(self.safety_model, "scp.safety_model")
        if self.waypoint_regions not in WAYPOINT_REGIONS:
            raise InputError("scp.waypoint_regions", f"expected one of "
                             f"{', '.join(WAYPOINT_REGIONS)}, got {self.waypoint_regions!r}")


def operator_settings(safety_model: str = SAFETY_MODEL_DEFAULT,
                      waypoint_regions: str = "learned", missed_burn_safe: bool = False
                      ) -> SCPSettings:
    """The settings an operator chooses (every front end: `plan`, `solve`, the console),
    InputError naming the field (`safety_model`, `waypoint_regions`) on a bad value."""
    if safety_model not in SAFETY_MODELS:
        raise InputError("safety_model", f"expected one of {', '.join(SAFETY_MODELS)} "
                         f"(got {safety_model!r})")
    if waypoint_regions not in WAYPOINT_REGIONS:
        raise InputError("waypoint_regions", f"expected one of "
                         f"{', '.join(WAYPOINT_REGIONS)} (got {waypoint_regions!r})")
    return SCPSettings(safety_model=safety_model, waypoint_regions=waypoint_regions,
                       missed_burn_safe=bool(missed_burn_safe))


PAPER_SETTINGS = SCPSettings(safety_model="paper", waypoint_regions="none")
"""The paper's problem (pinned waypoints, the supplement's safety row): the settings of the
paper's evaluations (datagen, reasoning data, `evaluate`), whose tables stay comparable."""


@dataclass
class IterationRecord:
    iteration: int
    cost_mps: float
    merit: float
    max_violation: float
    trust_radius_m: float
    ratio: float
    accepted: bool
    weight: float
    time_s: float
    predicted: float = float("nan")
    actual: float = float("nan")
    step_m: float = float("nan")
    phase: str = "optimizer"


@dataclass
class SCPResult:
    status: str                       # converged | max_iterations | infeasible | solver_error
    x: np.ndarray                     # (N+1, 6) pre-impulse states
    u: np.ndarray                     # (N, 3) impulses [m/s]
    fuel_mps: float
    max_violation: float
    iterations: int
    wall_s: float
    time_linearize_s: float
    time_conic_s: float
    conic_solves: int
    history: list[IterationRecord] = field(default_factory=list)
    diagnosis: str = ""
    warm_start_safe: bool = False
    dense_max_c: float = float("nan")  # dense-grid peak of c (interpolated), if checked
    dense_tightened: bool = False      # the dense pass had to iterate
    time_dense_s: float = 0.0
    drift_orbits: float = DRIFT_ORBITS_DEFAULT
    safety_model: str = SAFETY_MODEL_DEFAULT
    waypoints_moved_m: list[float] = field(default_factory=list)  # per waypoint, l2 [m]
    missed_burn_safe: bool = False
    pinned: SCPResult | None = None    # the converged pinned plan a region result moved from

    def solver_info(self) -> dict:
        return {"iterations": self.iterations, "wall_s": self.wall_s,
                "time_linearize_s": self.time_linearize_s, "time_conic_s": self.time_conic_s,
                "conic_solves": self.conic_solves, "max_violation": self.max_violation,
                "warm_start_safe": self.warm_start_safe, "diagnosis": self.diagnosis,
                "drift_orbits": self.drift_orbits, "safety_model": self.safety_model,
                "missed_burn_safe": self.missed_burn_safe,
                "waypoints_moved_m": list(self.waypoints_moved_m),
                "dense_max_c": (self.dense_max_c if np.isfinite(self.dense_max_c)
                                else None),
                "dense_tightened": self.dense_tightened, "time_dense_s": self.time_dense_s,
                "history": [{k: (v if not isinstance(v, float) or np.isfinite(v) else None)
                             for k, v in asdict(h).items()} for h in self.history]}


@dataclass
class TransferProblem:
    """Everything that defines one solve: dynamics, waypoints, safety data.

    The keep-out zone is the sphere r_koz_m unless koz_semi_axes_rtn_m (an RTN-aligned
    ellipsoid, metres) is given; drift_orbits is the passive-safety horizon H."""

    chief: KeplerElements
    x0_m: np.ndarray
    dt_s: float
    wp_nodes: list[int]           # j_k, the last equals N
    wp_states_m: np.ndarray       # (K, 6)
    r_koz_m: float
    beta: float
    drift_orbits: float = DRIFT_ORBITS_DEFAULT
    koz_semi_axes_rtn_m: tuple[float, float, float] | None = None
    wp_regions: list[WaypointRegion | None] | None = None  # None: every waypoint pinned

    @property
    def N(self) -> int:
        return int(self.wp_nodes[-1])

    @property
    def t_s(self) -> np.ndarray:
        return np.arange(self.N + 1) * self.dt_s

    @property
    def koz(self) -> KeepOutZone:
        if self.koz_semi_axes_rtn_m is None:
            return KeepOutZone.sphere(self.r_koz_m)
        return KeepOutZone(tuple(float(v) for v in self.koz_semi_axes_rtn_m))  # type: ignore[arg-type]


def fuel(u: np.ndarray) -> float:
    return float(np.sum(np.linalg.norm(u, axis=1)))


@dataclass
class Phase:
    """The grid a loop phase enforces and its margin m: the phase asks c + m <= 0."""

    name: str
    grid: DriftGrid
    margin: float

    @cached_property
    def missed(self) -> DriftGrid:
        """The grid of the missed-burn rows: the same samples, no execution error (the
        burn is not made; the rows are evaluated at u = 0)."""
        return replace(self.grid, exe_mask=np.zeros_like(self.grid.exe_mask))


@dataclass
class LoopState:
    """The SCP iterate and the loop's adaptive quantities."""

    x: np.ndarray
    u: np.ndarray
    merit: float
    vmax: float
    radius_m: float
    weight: float
    iteration: int = 0


SCREEN_MIN_SAMPLES = 200  # drift samples per node from which trial merits are screened
SCREEN_MAXIMA = 8         # local maxima of c per node watched by the screening bound


@dataclass
class Step:
    """Outcome of one subproblem solve, after the ratio test and the line search."""

    x: np.ndarray
    u: np.ndarray
    merit: float
    vmax: float
    predicted: float
    actual: float
    ratio: float
    accepted: bool
    small: bool
    step_m: float


class _Timer:
    """Wall time of the linearisation / merit work and of the conic solves."""

    def __init__(self) -> None:
        self.start = time.perf_counter()
        self.lin = self.conic = self.dense = 0.0
        self.conic_solves = 0


class SCPSolver:
    """Builds the problem data once, then runs the SCP loop (module docstring)."""

    def __init__(self, prob: TransferProblem, settings: SCPSettings | None = None) -> None:
        self.prob = prob
        self.cfg = settings or SCPSettings()
        t = prob.t_s
        self.grid = DriftGrid.build(prob.chief, t, prob.koz, prob.beta, prob.drift_orbits,
                                    self.cfg.samples_per_orbit, model=self.cfg.safety_model)
        self.phi = stm_j2(prob.chief, t[:-1], t[1:])
        args = (self.phi, self.grid.gamma, prob.x0_m, prob.wp_nodes, prob.wp_states_m)
        rows = self.cfg.k_worst * (2 if self.cfg.missed_burn_safe else 1)
        self.sub: Any
        self.warm: Any
        self.regions = list(prob.wp_regions or [None] * len(prob.wp_nodes))
        self._memo: list[tuple[DriftGrid, tuple[bytes, bytes], np.ndarray]] = []
        # `_watched`'s last answer per grid: (the grid, reference (x, u) bytes, samples)
        self._watch: dict[int, tuple[DriftGrid, tuple[bytes, bytes], np.ndarray]] = {}
        self._opt = Phase("optimizer", self.grid, 0.0)  # one object: its grids memoise
        self.active: list[WaypointRegion | None] = [None] * len(self.regions)  # this phase's
        self.sub_region: Any = None
        self._reference: tuple[np.ndarray, np.ndarray] | None = None
        if self.cfg.backend == "clarabel":
            # every waypoint pinned first (the stage's choice); then, if some may move, the
            # region phase from there (`solve`)
            self.sub = ConvexSubproblem(*args, rows, safety=True, settings=self.cfg.clarabel)
            if any(r is not None for r in self.regions):
                self.sub_region = ConvexSubproblem(*args, rows, safety=True,
                                                   settings=self.cfg.clarabel,
                                                   regions=self.regions)
            self.warm = ConvexSubproblem(*args, 0, safety=False, settings=self.cfg.clarabel)
        else:
            if any(r is not None for r in self.regions) or self.cfg.missed_burn_safe:
                raise ValueError("waypoint regions and missed-burn rows need the clarabel "
                                 "backend")
            from .cvxpy_problem import CvxpySubproblem  # lazy: cvxpy
            mode = self.cfg.backend.removeprefix("cvxpy-")
            self.sub = CvxpySubproblem(*args, self.cfg.k_worst, safety=True, mode=mode,
                                       solver_opts=self.cfg.clarabel)
            self.warm = CvxpySubproblem(*args, 0, safety=False, mode=mode,
                                        solver_opts=self.cfg.clarabel)

    @property
    def pinned_nodes(self) -> set[int]:
        """Nodes whose post-impulse state is fixed by a pinned waypoint (j_k - 1), and node
        N if the final waypoint is pinned."""
        p = self.prob
        out = {int(j) - 1 for j, r in zip(p.wp_nodes, self.active, strict=True) if r is None}
        if self.active[-1] is None:
            out.add(p.N)
        if self.cfg.missed_burn_safe:  # a pinned waypoint's own state is a missed-burn start
            out |= {int(j) for j, r in zip(p.wp_nodes, self.active, strict=True) if r is None}
        return out

    def start_certificate(self) -> str:
        """A proof of infeasibility from the start state alone (empty string if none): with
        missed-burn rows, node 0's is the drift from x_0 itself, which is data (no impulse,
        navigation error at x_0's range), so if its row is violated no plan can be
        missed-burn safe, whatever the waypoints."""
        if not self.cfg.missed_burn_safe:
            return ""
        p = self.prob
        x = np.vstack([p.x0_m] * (p.N + 1))
        ev = self._optimizer_phase().missed.evaluate(x, np.zeros((p.N, 3)))
        c_max = float(ev["c"][0].max())
        if c_max <= self.cfg.violation_tol:
            return ""
        g = self.grid
        return ("structurally infeasible: the start state with its first burn missed drifts "
                f"to {g.describe_distance(float(ev['f'][0].min()))}, inside the keep-out zone "
                f"+ 3 sigma within {g.drift_orbits:g} orbit(s) of free drift (c = "
                f"{c_max:.3g} > 0): no plan from this start can be safe if its first burn "
                "is missed (plan without missed-burn safety, or from another start)")

    def pinned_certificate(self) -> str:
        """A proof of infeasibility that needs no solve. Empty string if there is none.

        The post-impulse state one step before waypoint k is pinned, z = Phi^-1 w_k (and so
        is the final waypoint itself). Its constraint c = 1 - f(z) + q sigma depends on the
        free variables only through sigma: an impulse does not move the position, so the
        range that scales the navigation covariance is z's, and Sigma_exe(u) >= Sigma_exe(0)
        for every u (the paper's model: (0.3 mm/s)^2 I, both Gates stds are at least 0.3
        mm/s; the separation model: 0, no burn). sigma is therefore smallest at u = 0, and
        c(z, u = 0) > 0 proves that no solver can satisfy the chance constraint there (c >
        1 - f alone: the deterministic drift enters the keep-out zone). With missed-burn
        rows, a pinned waypoint's own state is the start of its missed burn's drift and is
        checked the same way."""
        p = self.prob
        J = p.N + 1
        u0 = np.zeros((p.N, 3))
        x = np.zeros((J, 6))
        nodes: dict[int, str] = {}
        wp_of: dict[int, int] = {}  # node -> the waypoint whose state pins it
        for k, jk in enumerate(p.wp_nodes):
            if self.active[k] is not None:
                continue
            x[jk - 1] = np.linalg.solve(self.phi[jk - 1], p.wp_states_m[k])
            nodes[jk - 1] = f"post-impulse state pinned by waypoint {k + 1}"
            wp_of[jk - 1] = k
        if self.active[-1] is None:
            x[p.N] = p.wp_states_m[-1]
            nodes[p.N] = f"waypoint {len(p.wp_nodes)} (final)"
            wp_of[p.N] = len(p.wp_nodes) - 1
        missed: dict[int, str] = {}
        xm = np.zeros((J, 6))
        if self.cfg.missed_burn_safe:
            for k, jk in enumerate(p.wp_nodes):
                if self.active[k] is None and jk < p.N:
                    xm[jk] = p.wp_states_m[k]
                    missed[jk] = f"waypoint {k + 1}'s state with its burn missed"
        if not nodes and not missed:
            return ""
        g = self.grid
        checks = [(nodes, g.evaluate(x, u0))]
        if missed:
            checks.append((missed, self._optimizer_phase().missed.evaluate(xm, u0)))
        within = f" within {g.drift_orbits:g} orbit(s) of free drift"
        msgs = []
        for j, what, ev in sorted(((j, what, ev) for rows, ev in checks
                                   for j, what in rows.items()), key=lambda r: r[0]):
            f_min = float(ev["f"][j].min())
            c_max = float(ev["c"][j].max())
            if f_min < 1.0:
                bound = (f"< r_koz = {p.r_koz_m:g} m" if g.koz.is_sphere else
                         f"< 1 ({g.koz.describe()})")
                note = (waypoint_overlap_note(p.chief, g.koz, p.r_koz_m,
                                              p.wp_states_m[wp_of[j]]) if j in wp_of else "")
                msgs.append(f"{what} (node {j}) drifts to {g.describe_distance(f_min)} "
                            f"{bound}{within}{note}")
            elif c_max > self.cfg.violation_tol:
                msgs.append(f"{what} (node {j}) drifts to {g.describe_distance(f_min)},"
                            f" inside the keep-out zone + 3 sigma{within} even at the "
                            f"smallest covariance any impulse allows (c = {c_max:.3g} > 0)")
        return ("structurally infeasible: " + "; ".join(msgs)) if msgs else ""

    # --- merit ---------------------------------------------------------------------------
    def violation(self, x: np.ndarray, u: np.ndarray, phase: Phase | None = None
                  ) -> np.ndarray:
        """Per-node max over drift samples of c + m, clipped at 0: (N+1,)."""
        ph = phase or self._optimizer_phase()
        c = self._values(ph.grid, x, u).max(axis=1)
        if self.cfg.missed_burn_safe:
            c = np.maximum(c, self._values(ph.missed, x, np.zeros_like(u)).max(axis=1))
        return np.maximum(c + ph.margin, 0.0)

    def _values(self, grid: DriftGrid, x: np.ndarray, u: np.ndarray) -> np.ndarray:
        """c (J, I) of `grid` at (x, u); the last few evaluations are kept (the merit of a
        point, its linearisation and the stopping test ask for the same one)."""
        key = (x.tobytes(), u.tobytes())
        for g, k, c in self._memo:
            if g is grid and k == key:
                return c
        c = grid.evaluate(x, u)["c"]
        self._memo = [(grid, key, c), *self._memo[:3]]
        return c

    def merit(self, x: np.ndarray, u: np.ndarray, w: float, phase: Phase | None = None
              ) -> tuple[float, float]:
        v = self.violation(x, u, phase)
        return fuel(u) + w * float(v.sum()), float(v.max())

    def _merit_bound(self, x: np.ndarray, u: np.ndarray, w: float, phase: Phase,
                     ref: tuple[np.ndarray, np.ndarray]) -> float | None:
        """A lower bound of merit(x, u)[0] from the watched samples of the reference
        iterate ref (module docstring, step 3), or None where the grid is too short to
        screen (the full merit is as cheap)."""
        if phase.grid.M1.shape[1] < SCREEN_MIN_SAMPLES:
            return None
        x_ref, u_ref = ref
        grids = [(phase.grid, u, u_ref)]      # (grid, its impulses here, at the reference)
        if self.cfg.missed_burn_safe:         # the missed-burn rows: no impulse
            grids.append((phase.missed, np.zeros_like(u), np.zeros_like(u_ref)))
        c = np.full(x.shape[0], -np.inf)
        for grid, uu, uu_ref in grids:
            sel = self._watched(grid, x_ref, uu_ref)
            c = np.maximum(c, grid.evaluate(x, uu, select=sel)["c"].max(axis=1))
        return fuel(u) + w * float(np.maximum(c + phase.margin, 0.0).sum())

    def _watched(self, grid: DriftGrid, x: np.ndarray, u: np.ndarray) -> np.ndarray:
        """Per node (J, SCREEN_MAXIMA) the samples of the largest local maxima of c at
        (x, u) (the full grid, memoised; a node with fewer repeats its largest)."""
        key = (x.tobytes(), u.tobytes())
        held = self._watch.get(id(grid))
        if held is not None and held[0] is grid and held[1] == key:
            return held[2]
        c = self._values(grid, x, u)
        pad = np.pad(c, ((0, 0), (1, 1)), constant_values=-np.inf)
        peak = np.where((c >= pad[:, :-2]) & (c >= pad[:, 2:]), c, -np.inf)
        m = min(SCREEN_MAXIMA, c.shape[1])
        sel = np.argpartition(-peak, m - 1, axis=1)[:, :m]
        self._watch[id(grid)] = (grid, key, sel)
        return sel

    def _trial_merit(self, x: np.ndarray, u: np.ndarray, st: LoopState, phase: Phase,
                     passes: Callable[[float], bool]) -> tuple[float, float]:
        """(merit, max violation) of a trial point for a test `passes(merit)` that is
        monotone (a lower merit passes whenever a higher one does): the screening bound
        when it already fails the test (max violation inf), else the full merit."""
        lo = self._merit_bound(x, u, st.weight, phase, (st.x, st.u))
        if lo is not None and not passes(lo):
            return lo, float("inf")
        return self.merit(x, u, st.weight, phase)

    def _optimizer_phase(self) -> Phase:
        return self._opt

    # --- 1. linearise ------------------------------------------------------------------
    def _linearize(self, x: np.ndarray, u: np.ndarray, phase: Phase | None = None):
        """Rows a_x . x_j + a_u . u_j <= rhs for the K worst drift samples of each node."""
        ph = phase or self._optimizer_phase()
        k = self.cfg.k_worst
        full = self._values(ph.grid, x, u)
        sel = np.argpartition(-full, k - 1, axis=1)[:, :k]
        lin = ph.grid.evaluate(x, u, grad=True, select=sel)
        a_x, a_u, c = lin["dc_dx"], lin["dc_du"], lin["c"]
        if self.cfg.missed_burn_safe:   # rows of the drift from x_j with burn j missed
            miss, u0 = ph.missed, np.zeros_like(u)
            selm = np.argpartition(-self._values(miss, x, u0), k - 1, axis=1)[:, :k]
            lm = miss.evaluate(x, u0, grad=True, select=selm)
            a_x = np.concatenate([a_x, lm["dc_dx"]], axis=1)
            a_u = np.concatenate([a_u, np.zeros_like(lm["dc_du"])], axis=1)
            c = np.concatenate([c, lm["c"]], axis=1)
        uu = np.zeros((x.shape[0], 3))
        uu[:-1] = u
        rhs = (np.einsum("jka,ja->jk", a_x, x) + np.einsum("jka,ja->jk", a_u, uu) - c)
        rhs[0] -= a_x[0] @ x[0]  # x_0 is data, not a variable: its term is constant
        rhs -= self.cfg.row_margin + ph.margin
        return a_x, a_u, rhs

    # --- 2. solve the subproblem --------------------------------------------------------
    def _solve_subproblem(self, st: LoopState, phase: Phase, tm: _Timer) -> ConicSolution:
        t0 = time.perf_counter()
        a_x, a_u, rhs = self._linearize(st.x, st.u, phase)
        self.sub.set_safety(a_x, a_u, rhs)
        self.sub.set_trust(st.x, st.radius_m)
        tm.lin += time.perf_counter() - t0
        sol = self.sub.solve()
        tm.conic_solves += 1
        tm.conic += sol.solve_s
        return sol

    # --- 3. evaluate the ratio (and backtrack) -------------------------------------------
    def _evaluate_step(self, st: LoopState, sol: ConicSolution, phase: Phase,
                       tm: _Timer) -> Step:
        cfg = self.cfg
        t0 = time.perf_counter()
        model = fuel(sol.u) + st.weight * float(np.sum(sol.nu))
        pred = st.merit - model
        small = pred <= cfg.tol_rel * abs(st.merit) + cfg.tol_abs_mps

        def ratio_of(act: float) -> float:
            if pred > 0:
                return act / pred
            return 1.0 if abs(act) <= cfg.ratio_exact_tol else -1.0

        def accepts(merit: float) -> bool:   # monotone in the merit (screening, step 3)
            act = st.merit - merit
            return (ratio_of(act) >= cfg.rho0) or (small and act >= -cfg.tol_abs_mps)

        Jn, vn = self._trial_merit(sol.x, sol.u, st, phase, accepts)
        act = st.merit - Jn
        ratio = ratio_of(act)
        accepted = accepts(Jn)
        step_m = float(np.max(np.abs(sol.x - st.x)))
        out = Step(sol.x, sol.u, Jn, vn, pred, act, ratio, accepted, small, step_m)
        if not accepted and not small:
            # Backtrack along the step: z + a (z* - z) keeps the (linear) dynamics and
            # waypoints, and the convex model predicts at least a * pred there.
            for a in cfg.line_search:
                xa, ua = st.x + a * (sol.x - st.x), st.u + a * (sol.u - st.u)

                def enough(merit: float, a: float = a) -> bool:
                    return (st.merit - merit) >= cfg.rho1 * a * pred

                Ja, va = self._trial_merit(xa, ua, st, phase, enough)
                if enough(Ja):
                    out = Step(xa, ua, Ja, va, pred, act, (st.merit - Ja) / (a * pred), True,
                               small, a * step_m)
                    break
        tm.lin += time.perf_counter() - t0
        return out

    # --- 4. update the trust region -----------------------------------------------------
    def _update_trust(self, r: float, step: Step) -> float:
        cfg = self.cfg
        if step.ratio < cfg.rho1:   # shrink from the step actually taken, not the radius
            return max(min(r, step.step_m) * cfg.trust_shrink, cfg.trust_min_m)
        if step.ratio > cfg.rho2:
            return min(max(r, step.step_m) * cfg.trust_growth, cfg.trust_max_m)
        return r

    # --- 5. stopping predicate ----------------------------------------------------------
    def _stopping(self, st: LoopState, step: Step, phase: Phase) -> str:
        """'continue' | 'done' (phase converged) | 'infeasible' | 'raise_weight'."""
        cfg = self.cfg
        stationary = (step.small or st.radius_m <= cfg.trust_min_m
                      or step.step_m <= cfg.step_tol_m)
        if not stationary:
            return "continue"
        if st.vmax <= cfg.violation_tol:
            return "done"
        viol_nodes = set(np.nonzero(self.violation(st.x, st.u, phase) > cfg.violation_tol)[0])
        if viol_nodes <= self.pinned_nodes:
            return "infeasible"   # only pinned states violate: no weight can help
        if st.weight < cfg.weight_max:
            return "raise_weight"
        return "infeasible"

    def _run_phase(self, st: LoopState, phase: Phase, tm: _Timer,
                   hist: list[IterationRecord]) -> str:
        """The loop of steps 1-5 on one phase from st (updated in place); returns 'done',
        'infeasible', 'max_iterations' or 'solver_error'."""
        cfg = self.cfg
        self.sub.set_weight(st.weight)
        st.merit, st.vmax = self.merit(st.x, st.u, st.weight, phase)
        while st.iteration < cfg.max_iterations:
            st.iteration += 1
            sol = self._solve_subproblem(st, phase, tm)
            if not sol.ok:
                if st.radius_m > cfg.trust_min_m * cfg.retry_floor_factor:
                    st.radius_m *= cfg.retry_shrink   # numerical trouble: smaller region
                    continue
                return "solver_error"
            step = self._evaluate_step(st, sol, phase, tm)
            if step.accepted:
                st.x, st.u, st.merit, st.vmax = step.x, step.u, step.merit, step.vmax
            st.radius_m = self._update_trust(st.radius_m, step)
            hist.append(IterationRecord(st.iteration, fuel(st.u), st.merit, st.vmax,
                                        st.radius_m, float(step.ratio), bool(step.accepted),
                                        st.weight, time.perf_counter() - tm.start,
                                        step.predicted, step.actual, step.step_m, phase.name))
            decision = self._stopping(st, step, phase)
            if decision == "raise_weight":
                st.weight = min(st.weight * cfg.weight_growth, cfg.weight_max)
                self.sub.set_weight(st.weight)
                st.merit, st.vmax = self.merit(st.x, st.u, st.weight, phase)
                st.radius_m = max(st.radius_m, cfg.trust_radius_m)
            elif decision != "continue":
                return decision
        return "max_iterations"

    def _dense_values(self, x: np.ndarray, u: np.ndarray, tm: _Timer
                      ) -> tuple[np.ndarray, float]:
        """c on the dense (verification) grid (J, I_dense) and its largest value, between
        samples included by the parabola through neighbouring samples
        (passive.interpolated_peak)."""
        t0 = time.perf_counter()
        p = self.prob
        spo = self.cfg.samples_per_orbit * self.cfg.dense_factor

        reuse = coarse_matches(p.drift_orbits, self.cfg.samples_per_orbit,
                               self.cfg.dense_factor)

        def values(missed: bool) -> np.ndarray:
            coarse = None
            if reuse:   # the optimizer grid's samples are the dense grid's coarse ones
                grid = self._opt.missed if missed else self._opt.grid
                ev = grid.evaluate(x, np.zeros_like(u) if missed else u)
                coarse = (ev["c"], ev["f"])
            return dense_values(p.chief, p.t_s, x, u, p.koz, p.beta, p.drift_orbits, spo,
                                model=self.cfg.safety_model, factor=self.cfg.dense_factor,
                                missed=missed, coarse_cf=coarse)[0]

        c = values(False)
        peak = float(interpolated_peak(c).max())
        if self.cfg.missed_burn_safe:
            cm = values(True)
            peak = max(peak, float(interpolated_peak(cm).max()))
            c = np.maximum(c, cm)
        tm.dense += time.perf_counter() - t0
        return c, peak

    def _dense_pass(self, st: LoopState, tm: _Timer, hist: list[IterationRecord]
                    ) -> tuple[str, float, bool]:
        """Check-and-tighten (module docstring): exchange rounds that add, per node, the
        dense_add worst dense samples to the optimizer grid and rerun the loop asking
        c <= -dense_margin there, until the dense peak is <= 0. Returns (outcome, dense
        peak, tightened)."""
        cfg = self.cfg
        c, peak = self._dense_values(st.x, st.u, tm)
        if peak <= 0.0:
            return "done", peak, False
        spo = cfg.samples_per_orbit * cfg.dense_factor
        added = np.zeros((c.shape[0], 0), dtype=np.int64)
        outcome = "infeasible"
        for _ in range(cfg.dense_rounds):
            t0 = time.perf_counter()
            worst = np.argpartition(-c, cfg.dense_add - 1, axis=1)[:, :cfg.dense_add]
            added = np.concatenate([added, worst], axis=1)
            grid = self.grid.with_dense_samples(added, self.prob.chief, spo)
            st.radius_m = max(st.radius_m, cfg.trust_radius_m)
            tm.dense += time.perf_counter() - t0
            phase_out = self._run_phase(st, Phase("dense", grid, cfg.dense_margin), tm, hist)
            c, peak = self._dense_values(st.x, st.u, tm)
            if peak <= 0.0:
                # certified, whatever stopped the pass (e.g. only pinned nodes above
                # -dense_margin, which no iteration can move)
                return "done", peak, True
            outcome = "infeasible" if phase_out == "done" else phase_out
            if phase_out in ("solver_error", "max_iterations"):
                break
        return outcome, peak, True

    def restart(self, x0_m: np.ndarray) -> None:
        """The same problem from another start state x_0 (a re-plan from a navigation
        estimate): the drift grids, transition matrices and conic programs built for this
        shape are kept, only x_0 in their data changes (clarabel backend). The next solve
        equals that of a new SCPSolver from x_0, bit for bit (tests/scp)."""
        if self.cfg.backend != "clarabel":
            raise ValueError("restart needs the clarabel backend")
        x0 = np.asarray(x0_m, float)
        self.prob = replace(self.prob, x0_m=x0.copy())
        for sub in (self.sub, self.sub_region, self.warm):
            if sub is not None:
                sub.set_x0(x0)
        self._memo = []
        self._watch = {}

    def _first_iterate(self, reference: tuple[np.ndarray, np.ndarray] | None
                       ) -> ConicSolution:
        """The SCP's start: the convex problem without safety or, given a reference
        (x, u) (a previous plan carried to the new start), the safety subproblem linearised
        at it inside the largest trust region (falls back to the former if that fails)."""
        if reference is not None:
            x_ref, u_ref = (np.asarray(v, float) for v in reference)
            a_x, a_u, rhs = self._linearize(x_ref, u_ref, self._optimizer_phase())
            self.sub.set_weight(self.cfg.weight)
            self.sub.set_safety(a_x, a_u, rhs)
            self.sub.set_trust(x_ref, self.cfg.trust_max_m)
            sol = self.sub.solve()
            if sol.ok:
                return sol
        return self.warm.solve()

    # --- the loop --------------------------------------------------------------------------
    def solve(self, reference: tuple[np.ndarray, np.ndarray] | None = None) -> SCPResult:
        """The pinned problem (every waypoint where its stage put it); then, when some
        waypoints may move (TransferProblem.wp_regions), the region phase: the same loop
        and dense pass on the subproblem whose waypoints lie in their boxes, started from
        the pinned phase's last iterate (a converged pinned plan is its feasible start, so
        moving waypoints can only lower the fuel; a structurally infeasible pinned problem
        starts it from the warm start). The region result is taken when it converges,
        else a converged pinned one. reference: start from it (`_first_iterate`) instead
        of the convex problem without safety. A start certificate (`start_certificate`)
        ends it before any solve."""
        self.active = [None] * len(self.regions)
        self._reference = reference
        start = self.start_certificate()
        if start:
            p = self.prob
            res = self._result("infeasible", np.vstack([p.x0_m] * (p.N + 1)),
                               np.zeros((p.N, 3)), np.inf, 0, _Timer(), [], start)
            res.waypoints_moved_m = [0.0] * len(self.regions)
            return res
        if self.sub_region is None:
            return self._solve_pinned()
        tm = _Timer()
        hist: list[IterationRecord] = []
        cert = self.pinned_certificate()
        pinned = self._solve_pinned(tm, hist, skip_loop=bool(cert), cert=cert)
        if not hist:  # the convex problem without safety failed: nothing to start from
            return pinned
        self.active = list(self.regions)
        sub, self.sub = self.sub, self.sub_region
        try:
            # a failed pinned phase has already raised the penalty weight: its waypoints
            # were the obstacle, so the region phase goes on at that weight
            weight = (hist[-1].weight if pinned.status != "converged" and hist
                      else self.cfg.weight)
            st = LoopState(pinned.x.copy(), pinned.u.copy(), 0.0, 0.0, self.cfg.trust_radius_m,
                           weight, pinned.iterations)
            region = self._finish(st, tm, hist, warm_safe=False)
        finally:
            self.sub = sub
        if region.status == "converged":
            if pinned.status == "converged":   # kept: the intent may prefer it
                pinned.waypoints_moved_m = [0.0] * len(self.regions)
                region.pinned = pinned
            return region
        self.active = [None] * len(self.regions)
        pinned.waypoints_moved_m = [0.0] * len(self.regions)
        if cert:  # as without regions: the start state drifting, no solve of its own
            p = self.prob
            pinned = self._result("infeasible", np.vstack([p.x0_m] * (p.N + 1)),
                                  np.zeros((p.N, 3)), np.inf, 0, tm, [], cert)
            pinned.waypoints_moved_m = [0.0] * len(self.regions)
        if pinned.status != "converged":
            # neither converged: the pinned problem's status and diagnosis (a certificate
            # or the nodes that violate), with what moving the waypoints reached
            pinned.diagnosis = (f"{pinned.diagnosis}; with the waypoints moved inside "
                                f"their domains: {region.status}"
                                + (f" ({region.diagnosis})" if region.diagnosis else ""))
            pinned.iterations = region.iterations
            pinned.wall_s = region.wall_s
            pinned.history = region.history
        return pinned

    def solve_from(self, reference: tuple[np.ndarray, np.ndarray]) -> SCPResult:
        """A re-solve from a reference (x, u) (a previous plan carried to a new start:
        near-feasible, so the pinned phase that `solve` runs first to find a feasible
        start is skipped): with waypoint regions, the region problem alone, started at the
        safety subproblem linearised at the reference (`_first_iterate`), its loop and
        dense pass; if that does not converge, `solve(reference)`. Without regions,
        `solve(reference)` (and so a start certificate ends it at once)."""
        if self.sub_region is None or self.start_certificate():
            return self.solve(reference)
        cfg = self.cfg
        self.active = list(self.regions)
        tm = _Timer()
        hist: list[IterationRecord] = []
        sub, self.sub = self.sub, self.sub_region
        try:
            sol0 = self._first_iterate(reference)
            tm.conic += sol0.solve_s
            tm.conic_solves = 1
            res = None
            if sol0.ok:
                opt = self._optimizer_phase()
                st = LoopState(sol0.x, sol0.u, 0.0, 0.0, cfg.trust_radius_m, cfg.weight)
                st.merit, st.vmax = self.merit(st.x, st.u, st.weight, opt)
                hist.append(IterationRecord(0, fuel(st.u), st.merit, st.vmax,
                                            cfg.trust_radius_m, np.nan, True, st.weight,
                                            time.perf_counter() - tm.start))
                res = self._finish(st, tm, hist, st.vmax <= cfg.violation_tol)
        finally:
            self.sub = sub
        if res is not None and res.status == "converged":
            return res
        return self.solve(reference)

    def _solve_pinned(self, tm: _Timer | None = None,
                      hist: list[IterationRecord] | None = None, skip_loop: bool = False,
                      cert: str | None = None) -> SCPResult:
        """Warm start, loop and dense pass with every waypoint pinned. skip_loop: only the
        warm start (its iterate starts the region phase). cert: `pinned_certificate()`
        when the caller has it (the region solve computes it first), else computed here."""
        cfg = self.cfg
        tm = tm or _Timer()
        hist = [] if hist is None else hist
        if cert is None:
            cert = self.pinned_certificate()
        pinned_cert = cert
        cert = "" if skip_loop else cert
        if cert:
            empty = ConicSolution(False, "", np.vstack([self.prob.x0_m] * (self.prob.N + 1)),
                                  np.zeros((self.prob.N, 3)), np.zeros(self.prob.N + 1), 0.0, 0,
                                  0.0)
            tm.conic_solves = 0
            return self._result("infeasible", empty.x, empty.u, np.inf, 0, tm, hist, cert)
        sol0 = self._first_iterate(self._reference)
        tm.conic += sol0.solve_s
        tm.conic_solves = 1
        if not sol0.ok:
            status = "infeasible" if "Infeasible" in sol0.status else "solver_error"
            return self._result(status, sol0.x, sol0.u, np.inf, 0, tm, hist,
                                f"convex problem without safety: {sol0.status}")
        opt = self._optimizer_phase()
        t0 = time.perf_counter()
        st = LoopState(sol0.x, sol0.u, 0.0, 0.0, cfg.trust_radius_m, cfg.weight)
        st.merit, st.vmax = self.merit(st.x, st.u, st.weight, opt)
        tm.lin += time.perf_counter() - t0
        hist.append(IterationRecord(0, fuel(st.u), st.merit, st.vmax, cfg.trust_radius_m,
                                    np.nan, True, st.weight, time.perf_counter() - tm.start))
        warm_safe = st.vmax <= cfg.violation_tol
        if skip_loop:
            return self._result("infeasible", st.x, st.u, st.vmax, 0, tm, hist, pinned_cert)
        return self._finish(st, tm, hist, warm_safe)

    def _finish(self, st: LoopState, tm: _Timer, hist: list[IterationRecord],
                warm_safe: bool) -> SCPResult:
        """The loop (unless the start is already safe) and the dense pass from st."""
        cfg = self.cfg
        opt = self._optimizer_phase()
        outcome = "done" if warm_safe else self._run_phase(st, opt, tm, hist)
        dense_c, tightened = float("nan"), False
        if outcome == "done" and cfg.dense_check:
            outcome, dense_c, tightened = self._dense_pass(st, tm, hist)
        status = "converged" if outcome == "done" else outcome
        diag = self.diagnose(st.x, st.u) if status != "converged" else ""
        res = self._result(status, st.x, st.u, float(self.violation(st.x, st.u).max()),
                           st.iteration, tm, hist, diag)
        res.warm_start_safe = warm_safe and not tightened
        res.dense_max_c, res.dense_tightened = dense_c, tightened
        return res

    def _result(self, status: str, x: np.ndarray, u: np.ndarray, vmax: float, iters: int,
                tm: _Timer, hist: list[IterationRecord], diagnosis: str = "") -> SCPResult:
        moved = [float(np.linalg.norm(x[j] - w))
                 for j, w in zip(self.prob.wp_nodes, self.prob.wp_states_m, strict=True)]
        return SCPResult(status, x, u, fuel(u), float(vmax), iters,
                         time.perf_counter() - tm.start, tm.lin, tm.conic, tm.conic_solves,
                         hist, diagnosis, time_dense_s=tm.dense,
                         drift_orbits=self.prob.drift_orbits,
                         safety_model=self.cfg.safety_model, waypoints_moved_m=moved,
                         missed_burn_safe=self.cfg.missed_burn_safe)

    def diagnose(self, x: np.ndarray, u: np.ndarray) -> str:
        """Explain a failure: pinned post-impulse states that cannot be passively safe."""
        ev = self.grid.evaluate(x, u)
        c = ev["c"].max(axis=1)
        bad = np.nonzero(c > self.cfg.violation_tol)[0]
        if bad.size == 0:
            if self.cfg.dense_check:
                c_d, peak = self._dense_values(x, u, _Timer())
                if peak > 0.0:
                    jd = int(np.argmax(c_d.max(axis=1)))
                    return (f"passive safety violated between the optimizer's drift samples:"
                            f" dense-grid peak c = {peak:.3g} > 0 (node {jd}) after "
                            f"{self.cfg.dense_rounds} tightening rounds")
            return "no safety violation at the returned iterate"
        pinned = {jk - 1: k for k, jk in enumerate(self.prob.wp_nodes)
                  if self.active[k] is None}
        pinned_final = self.prob.N if self.active[-1] is None else -1
        parts = []
        for j in bad[:5]:
            what = (f"node {j}: drift min {self.grid.describe_distance(ev['f'][j].min())}, "
                    f"max c {c[j]:.3f}")
            if j in pinned:
                what += (f" (post-impulse state pinned by waypoint {pinned[j] + 1}: "
                         "z = Phi^-1 w_k cannot be made passively safe)")
            elif j == pinned_final:
                what += " (final waypoint itself: its free drift is not passively safe)"
            parts.append(what)
        more = f"; {bad.size - 5} more" if bad.size > 5 else ""
        return f"{bad.size} node(s) violate passive safety: " + "; ".join(parts) + more
