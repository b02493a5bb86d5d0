"""Verb `solve`: run the SCP on given waypoints and write the trajectory JSON."""

from __future__ import annotations

import sys
from pathlib import Path
from typing import TYPE_CHECKING

import typer

from .common import (
    DRIFT_ORBITS_OPTION,
    EXIT_CODES_HELP,
    EXIT_NOT_CONVERGED,
    EXIT_OK,
    MIN_IMPULSE_OPTION,
    MISSED_OPTION,
    REGIONS_OPTION,
    SAFETY_MODEL_OPTION,
    check_out_file,
    command,
    console,
    fmt_value,
    with_drift_orbits,
)

if TYPE_CHECKING:  # the solver stack is imported by the verb, not at CLI start
    from ..metrics.trajectory import MeasuredSolution


def _summary(sol: MeasuredSolution) -> None:
    from rich.table import Table

    m = sol.metrics or {}
    table = Table(title="solve", show_header=False)
    table.add_column("key")
    table.add_column("value", justify="right")
    converged = sol.status == "converged"
    rows = [("status", sol.status), ("iterations", sol.iterations),
            ("wall time (s)", sol.wall_s)]
    rows += [(k, m.get(key) if converged else NOT_CONVERGED) for k, key in (
        ("fuel (m/s)", "fuel_mps"), ("safety margin (m)", "safety_margin_m"),
        ("observation", "observation"), ("observation steps", "observation_steps"))]
    for k, v in rows:
        table.add_row(k, fmt_value(v))
    console.print(table)


NOT_CONVERGED = "- (not converged)"
"""What the summary shows for a metric of a run that did not converge."""


@command("solve", epilog=EXIT_CODES_HELP)
def solve_cmd(
    scenario: str = typer.Option(..., "--scenario", help="scenario JSON file, or 'default'"),
    waypoints: Path = typer.Option(..., "--waypoints", help="waypoints JSON file"),
    plan: Path | None = typer.Option(None, "--plan", help="plan JSON file (checks the "
                                     "waypoints against its admissible sequence)"),
    out: Path = typer.Option(..., "--out", help="trajectory JSON to write"),
    plot: Path | None = typer.Option(None, "--plot", help="also draw the trajectory (PNG)"),
    drift_orbits: float | None = DRIFT_ORBITS_OPTION,
    safety_model: str = SAFETY_MODEL_OPTION,
    waypoint_regions: str | None = REGIONS_OPTION,
    missed_burn_safe: bool = MISSED_OPTION,
    min_impulse_mps: float | None = MIN_IMPULSE_OPTION,
) -> None:
    """Chance-constrained safe SCP through the waypoints; writes a trajectory JSON.

    A run that does not converge still writes its file (with its status) and exits 3."""
    from ..metrics.trajectory import measure
    from ..scenario.admissibility import check_plan, check_waypoints, check_waypoints_alone
    from ..scenario.inputs import load_scenario
    from ..schemas import Plan, Waypoints, read_model, write_json_atomic
    from ..scp.api import solve
    from ..scp.burns import check_min_impulse, with_burn_plan
    from ..scp.solver import operator_settings

    check_out_file(out)
    check_out_file(plot, "--plot")
    if min_impulse_mps is not None:
        check_min_impulse(min_impulse_mps, "--min-impulse-mps")
    sc = with_drift_orbits(load_scenario(scenario), drift_orbits)
    wps = read_model(waypoints, Waypoints, "waypoints")
    pl = read_model(plan, Plan, "plan") if plan is not None else None
    warnings: list[str] = []   # the operator's waypoints: off a domain box is solved, said
    if pl is not None:
        check_plan(sc, pl)
        check_waypoints(sc, pl, wps, warnings=warnings)
    else:
        check_waypoints_alone(sc, wps, warnings)
    cfg = operator_settings(safety_model, waypoint_regions or "none", missed_burn_safe)
    sol = measure(solve(sc, wps, pl, cfg))
    for line in warnings:
        print(line, file=sys.stderr)
    traj, burns = with_burn_plan(sol.to_json(), min_impulse_mps)  # the file's JSON, made here
    write_json_atomic(out, traj)
    _summary(sol)
    console.print(burns.summary(), markup=False)
    if sol.status != "converged":
        console.print(f"status {sol.status}: {sol.diagnosis}", markup=False)
    if plot is not None:
        from ..plotting import plot_trajectory

        plot_trajectory(traj, plot)
    console.print(f"wrote {out}", markup=False)
    raise typer.Exit(code=EXIT_OK if sol.status == "converged" else EXIT_NOT_CONVERGED)
