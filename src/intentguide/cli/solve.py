"""Verb `solve`: run the SCP on given waypoints and write the trajectory JSON."""

from __future__ import annotations

import sys
from pathlib import Path
from typing import TYPE_CHECKING

import typer

from .common import (
    EXIT_CODES_HELP,
    EXIT_NOT_CONVERGED,
    EXIT_OK,
    SolveOptions,
    check_out_file,
    command,
    console,
    fmt_value,
    user_line,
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
    drift_orbits: float | None = SolveOptions.drift_orbits,
    safety_model: str = SolveOptions.safety_model,
    waypoint_regions: str | None = SolveOptions.waypoint_regions,
    missed_burn_safe: bool = SolveOptions.missed_burn_safe,
    min_impulse_mps: float | None = SolveOptions.min_impulse_mps,
) -> None:
    """Chance-constrained safe SCP through the waypoints; writes a trajectory JSON.

    A run that does not converge still writes its file (with its status) and exits 3."""
    from ..jobs import solve, solve_request
    from ..scenario.inputs import load_scenario
    from ..schemas import Plan, Waypoints, read_model, write_json_atomic

    check_out_file(out)
    check_out_file(plot, "--plot")
    request = solve_request(
        load_scenario(scenario), read_model(waypoints, Waypoints, "waypoints"),
        read_model(plan, Plan, "plan") if plan is not None else None,
        drift_orbits=drift_orbits, safety_model=safety_model,
        waypoint_regions=waypoint_regions, missed_burn_safe=missed_burn_safe,
        min_impulse_mps=min_impulse_mps)
    outcome = solve(request)
    burns = outcome.burns
    sol = outcome.solution
    for line in outcome.warnings:
        print(user_line(line), file=sys.stderr)
    traj = outcome.trajectory
    write_json_atomic(out, traj.to_json())
    _summary(sol)
    console.print(burns.summary(), markup=False)
    if sol.status != "converged":
        console.print(f"status {sol.status}: {sol.diagnosis}", markup=False)
    if plot is not None:
        from ..plotting import plot_trajectory

        plot_trajectory(traj, plot)
    console.print(f"wrote {out}", markup=False)
    raise typer.Exit(code=EXIT_OK if outcome.ok else EXIT_NOT_CONVERGED)
