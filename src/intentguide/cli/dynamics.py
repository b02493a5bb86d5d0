"""Verb `propagate`: the linear J2 model of a scenario over N steps, optionally with given
impulses and the independent nonlinear truth at the nodes."""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING, Annotated, Any

import typer
from pydantic import BaseModel, ConfigDict, Field

from ..errors import InputError
from ..schemas import Vec3
from .common import check_out_file, check_size, command, console

if TYPE_CHECKING:  # the verb imports the solver stack, not the CLI's start
    from ..scp.trajectory import Trajectory

DEFAULT_STEPS = 24
"""Default horizon of `propagate`: 24 steps of 900 s = 6 h, about four chief orbits."""
STEPS_MAX = 10_000
"""Most steps of one `propagate` (104 days at dt = 900 s; the JSON is about 4 MB, and
--truth takes about a minute)."""


class DvFile(BaseModel):
    """`--dv FILE`: {"dv_rtn_mps": [[r, t, n], ...]}, one RTN impulse [m/s] per step."""

    model_config = ConfigDict(extra="forbid", allow_inf_nan=False)
    dv_rtn_mps: Annotated[list[Vec3], Field(min_length=1)]


def read_dv(path: Path, steps: int | None) -> list[list[float]]:
    """Impulses of a --dv file; N rows when steps = N is given (field `dv.dv_rtn_mps`)."""
    from ..schemas import read_model

    rows = read_model(path, DvFile, "dv").dv_rtn_mps
    if steps is not None and len(rows) != steps:
        raise InputError("dv.dv_rtn_mps", f"expected {steps} rows (one per step, --steps "
                         f"{steps}), got {len(rows)}")
    return rows


def propagate_trajectory(scenario: Any, steps: int, dv: Any = None, truth: bool = False
                         ) -> Trajectory:
    """The trajectory (status "propagated") of the linear model; with truth=True also
    `truth_rtn_m`, the nonlinear J2 relative position at the nodes (pre-impulse)."""
    import numpy as np

    from ..astro.stm import propagate_linear
    from ..metrics.trajectory import trajectory_of
    from ..scenario.context import chief_elements

    chief = chief_elements(scenario)
    t = np.arange(steps + 1) * scenario.dt_s
    u = np.zeros((steps, 3)) if dv is None else np.asarray(dv, float)
    x0 = np.asarray(scenario.x0_roe_m, float)
    x = propagate_linear(chief, x0, t, u)
    extra: dict[str, Any] = {}
    if truth:
        from ..astro.truth import propagate_relative

        impulses = [(float(t[j]), u[j]) for j in range(steps) if np.any(u[j] != 0.0)]
        extra["truth_rtn_m"] = propagate_relative(chief, x0, t, impulses).rtn_m.tolist()
    return trajectory_of(scenario, t, x, u, "propagated", with_metrics=True, **extra)


@command("propagate")
def propagate_cmd(
    scenario: str = typer.Option(..., "--scenario", help="scenario JSON file, or 'default'"),
    steps: int | None = typer.Option(None, "--steps", help=f"number of steps N of dt_s "
                                     f"(default {DEFAULT_STEPS}, or the rows of --dv; at "
                                     f"most {STEPS_MAX:,})"),
    dv: Path | None = typer.Option(None, "--dv", help='JSON {"dv_rtn_mps": [[r,t,n], ...]}'
                                   ", N impulses [m/s] at nodes 0..N-1"),
    truth: bool = typer.Option(False, "--truth", help="add truth_rtn_m from the nonlinear "
                               "two-body + J2 propagation"),
    out: Path = typer.Option(..., "--out", help="trajectory JSON to write"),
    plot: Path | None = typer.Option(None, "--plot", help="also draw the trajectory (PNG)"),
) -> None:
    """Propagate a scenario's x0 with the linear J2 model (qnsROE STM); writes a
    trajectory JSON with status "propagated"."""
    from ..scenario.inputs import load_scenario
    from ..schemas import write_json_atomic

    if steps is not None:
        check_size("--steps", steps, STEPS_MAX, "steps")
    check_out_file(out)
    check_out_file(plot, "--plot")
    sc = load_scenario(scenario)
    rows = read_dv(dv, steps) if dv is not None else None
    if rows is not None and steps is None:
        check_size("dv.dv_rtn_mps", len(rows), STEPS_MAX, "rows (steps)")
    n = steps if steps is not None else (len(rows) if rows is not None else DEFAULT_STEPS)
    traj = propagate_trajectory(sc, n, rows, truth)
    write_json_atomic(out, traj.to_json())
    m = traj.metrics
    assert m is not None  # a propagation of N >= 1 steps has impulses (zeros) and metrics
    console.print(f"propagated {n} steps of {sc.dt_s:g} s: fuel {m['fuel_mps']:.4g} m/s, "
                  f"safety margin {m['safety_margin_m']:.4g} m", markup=False)
    if plot is not None:
        from ..plotting import plot_trajectory

        plot_trajectory(traj, plot)
    console.print(f"wrote {out}", markup=False)
