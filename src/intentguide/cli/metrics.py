"""Verb `metrics`: the metrics of a trajectory file, recomputed from its states alone."""

from __future__ import annotations

import json
from pathlib import Path

import typer

from .common import MIN_IMPULSE_OPTION, command, console, read_trajectory


@command("metrics")
def metrics_cmd(
    trajectory: Path = typer.Argument(..., help="trajectory JSON file"),
    as_json: bool = typer.Option(False, "--json", help="print the metrics as JSON"),
    min_impulse_mps: float | None = MIN_IMPULSE_OPTION,
) -> None:
    """Metrics of a trajectory recomputed from its scenario, states and impulses alone, and
    its burn count: impulses of at least the minimum impulse (scp.burns)."""
    from ..metrics import metrics_from_trajectory
    from ..scp.burns import burn_mask, check_min_impulse

    traj = read_trajectory(trajectory)
    mi = (traj.min_impulse_mps if min_impulse_mps is None
          else check_min_impulse(min_impulse_mps, "--min-impulse-mps"))
    m = metrics_from_trajectory(traj)
    m["burns"] = int(burn_mask(traj.dv_rtn_mps, mi).sum())
    m["min_impulse_mps"] = mi
    if as_json:
        print(json.dumps(m, indent=1))
        return
    from rich.table import Table

    table = Table(title=f"metrics {trajectory.name}")
    table.add_column("metric")
    table.add_column("value", justify="right")
    for k, v in m.items():
        table.add_row(k, f"{v:.6g}" if isinstance(v, float) else str(v))
    console.print(table)
