"""The admissibility rules of plans and waypoints against the scenario model (paper
supplement, Tables 1-4), in one place: the domain of x0 (within the x0 tolerance
`domains.X0_TOL_M`, a navigation state is near, not in, its domain; waypoints are exact,
`DOMAIN_TOL_M`), the admissible sequences from there (or the real cause when there are
none, `missions.no_sequence_error`), the plan (an admissible
behaviour sequence from there for the mission, N = round(tf_s / dt) in its window sums
and N_MAX) and the waypoints (one per behaviour, in the target domains, steps in the
phase windows and summing to N). Every violation is an InputError naming its field."""

from __future__ import annotations

from typing import Any

import numpy as np

from ..errors import InputError
from ..schemas import Plan, Scenario, Waypoints, parse_model
from .context import ScenarioContext
from .domains import DOMAIN_TOL_M, X0_TOL_M, distance_to_domain, domain_of, domain_scale
from .missions import SequenceSpec, check_sequence, no_domain_message, no_sequence_error


def x0_domain(scenario: Scenario, tol_m: float = X0_TOL_M) -> str:
    """The Table-1 domain holding x0: the nearest domain when x0 is within tol_m of it
    (InputError `scenario.x0_roe_m` if none, with the nearest domain, its distance and
    the tolerance)."""
    scale = domain_scale(scenario.r_koz_m)
    name, nearest, dist = domain_of(np.asarray(scenario.x0_roe_m, float), tol_m, scale)
    if name is None:
        raise InputError("scenario.x0_roe_m", no_domain_message(nearest, dist, tol_m, scale))
    return name


def start_sequences(scenario: Scenario, tol_m: float = X0_TOL_M
                    ) -> tuple[str, list[SequenceSpec]]:
    """(x0's domain, the mission's admissible sequences from it), never empty: InputError
    naming the real cause otherwise (x0 in no domain; no Table-3 sequence from there; every
    one longer than the N_max cap at this dt_s and chief period)."""
    start = x0_domain(scenario, tol_m)
    ctx = ScenarioContext.of(scenario)
    specs = ctx.sequences(start)
    if not specs:
        raise no_sequence_error(ctx.mission, start, period_s=ctx.period_s, dt_s=ctx.dt_s)
    return start, specs


WHOLE_STEPS_TOL = 1e-6
"""|tf_s / dt - N| above which an operator's or heuristic plan's tf_s is refused as not a
whole number of steps (floating-point slack only: an error, not a silent rounding)."""


def check_plan(scenario: Scenario, plan: Plan, tol_m: float = X0_TOL_M) -> SequenceSpec:
    """SequenceSpec of an admissible plan: check_sequence (x0 within tol_m of its
    domain); tf_s a whole number N of steps
    (except a reasoner's plan, source "neural", whose t_f in whole seconds is rounded to
    N = round(tf_s / dt)); N within the sequence's windows and N_MAX (InputError field
    `plan.tf_s`)."""
    ctx = ScenarioContext.of(scenario)
    dt = ctx.dt_s
    spec = check_sequence(plan.b_seq, scenario.x0_roe_m, scenario.mission, tol_m,
                          period_s=ctx.period_s, dt_s=dt,
                          scale=domain_scale(scenario.r_koz_m))
    lo, hi = ctx.n_range(spec)
    n = round(plan.tf_s / dt)
    if plan.source != "neural" and abs(plan.tf_s / dt - n) > WHOLE_STEPS_TOL:
        raise InputError("plan.tf_s", f"must be a whole number of steps of dt_s = {dt:g} s "
                         f"(got {plan.tf_s:g} s = {plan.tf_s / dt:.6g} steps; nearest "
                         f"{n * dt:g} s)")
    if not lo <= n <= hi:
        raise InputError("plan.tf_s", f"gives N = {n} steps of {dt:g} s, expected {lo} to "
                         f"{hi} steps ({lo * dt:g} to {hi * dt:g} s) for this sequence")
    return spec


def check_waypoints(scenario: Scenario, plan: Plan, waypoints: Waypoints | dict[str, Any],
                    tol_m: float = DOMAIN_TOL_M, x0_tol_m: float = X0_TOL_M,
                    warnings: list[str] | None = None) -> SequenceSpec:
    """Validate waypoints against an admissible plan; InputError naming the first bad field.

    Checks (in order): the plan (check_plan); dt_s equal to the scenario's; one waypoint per
    behaviour; each waypoint's behaviour equal to the plan's, its domain equal to the
    plan's target domain, its roe_m within tol_m of that domain, its steps inside the
    behaviour's window; the steps summing to N = round(tf_s / dt). tol_m is the exact
    waypoint tolerance, x0_tol_m the plan's x0 tolerance. With a `warnings` list (an
    operator's waypoints, solved pinned), a waypoint outside its domain's box is a warning
    appended there, not an error (e.g. dey != diy, as the paper's own code samples them).
    """
    if not isinstance(waypoints, Waypoints):
        waypoints = parse_model(waypoints, Waypoints, "waypoints")
    spec = check_plan(scenario, plan, x0_tol_m)
    dt = scenario.dt_s
    if abs(waypoints.dt_s - dt) > 1e-9 * dt:
        raise InputError("waypoints.dt_s", f"must equal the scenario's dt_s {dt:g} "
                         f"(got {waypoints.dt_s:g})")
    wps = waypoints.waypoints
    K = len(spec.b_seq)
    if len(wps) != K:
        raise InputError("waypoints.waypoints", f"expected {K} waypoints (one per behaviour "
                         f"of the plan), got {len(wps)}")
    windows = ScenarioContext.of(scenario).windows(spec)
    scale = domain_scale(scenario.r_koz_m)
    for k, wp in enumerate(wps):
        f = f"waypoints.waypoints[{k}]"
        if wp.behavior != spec.b_seq[k]:
            raise InputError(f"{f}.behavior", f"expected {spec.b_seq[k]!r} (plan.b_seq[{k}])"
                             f", got {wp.behavior!r}")
        target = spec.domains[k + 1]
        if wp.domain != target:
            raise InputError(f"{f}.domain", f"expected {target!r}, the target domain of "
                             f"{wp.behavior!r} from {spec.domains[k]!r}, got {wp.domain!r}")
        dist = float(distance_to_domain(np.asarray(wp.roe_m), target, scale))
        if dist > tol_m:
            _outside(f"{f}.roe_m", dist, target, tol_m, warnings)
        lo, hi = windows[k]
        if not lo <= wp.steps <= hi:
            raise InputError(f"{f}.steps", f"expected {lo} to {hi} steps for "
                             f"{wp.behavior!r} (phase {spec.phases[k] + 1} of "
                             f"{spec.mission}), got {wp.steps}")
    n = round(plan.tf_s / dt)
    total = sum(wp.steps for wp in wps)
    if total != n:
        raise InputError("waypoints.waypoints", f"steps sum to {total}, expected N = "
                         f"round(plan.tf_s / dt_s) = {n}")
    return spec


def _outside(field: str, dist: float, domain: str, tol_m: float,
             warnings: list[str] | None) -> None:
    msg = f"lies {dist:.3g} m from domain {domain!r} (tolerance {tol_m:g} m)"
    if warnings is None:
        raise InputError(field, msg)
    warnings.append(f"warning: {field} {msg}: solved where it is, outside Table 1's box")


def check_waypoints_alone(scenario: Scenario, waypoints: Waypoints,
                          warnings: list[str] | None = None) -> None:
    """Checks of waypoints without a plan: dt_s equal to the scenario's and each waypoint
    inside the domain it names (steps >= 1 is part of the schema; outside the box: as
    `check_waypoints`)."""
    dt = scenario.dt_s
    if abs(waypoints.dt_s - dt) > 1e-9 * dt:
        raise InputError("waypoints.dt_s", f"must equal the scenario's dt_s {dt:g} "
                         f"(got {waypoints.dt_s:g})")
    scale = domain_scale(scenario.r_koz_m)
    for k, wp in enumerate(waypoints.waypoints):
        dist = float(distance_to_domain(np.asarray(wp.roe_m, float), wp.domain, scale))
        if dist > DOMAIN_TOL_M:
            _outside(f"waypoints.waypoints[{k}].roe_m", dist, wp.domain, DOMAIN_TOL_M,
                     warnings)


TF_GRID = 6
"""N values per sequence of the reasoning labels' grid (`data.reasoning`, a finer grid
changes the label rarely: `benchmarks/label_grid.py`, docs/RESULTS.md)."""


def tf_grid(scenario: Scenario, per_sequence: int = TF_GRID, tol_m: float = X0_TOL_M
            ) -> list[tuple[SequenceSpec, int]]:
    """The admissible grid of a scenario: every admissible sequence from x0's domain (in
    Table-3 order) x `per_sequence` N values spread evenly over its admissible N range
    (`ScenarioContext.n_range`), rounded to whole steps, distinct, increasing. The
    reasoning labels (`data.reasoning`, candidate set "grid") and the e2e exhaustive row
    choose from it."""
    if per_sequence < 1:
        raise InputError("tf_grid", f"must be >= 1 (got {per_sequence})")
    _, specs = start_sequences(scenario, tol_m)
    ctx = ScenarioContext.of(scenario)
    out: list[tuple[SequenceSpec, int]] = []
    for spec in specs:
        lo, hi = ctx.n_range(spec)
        picks = np.unique(np.round(np.linspace(lo, hi, per_sequence)).astype(int))
        out.extend((spec, int(n)) for n in picks)
    return out
