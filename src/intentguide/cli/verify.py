"""Verb `verify`: independent checks of a trajectory file and its passive-safety report
(exit 0 if every check passes, 3 if one fails: the file was read and checked, the
trajectory failed verification, interfaces.md "Exit codes")."""

from __future__ import annotations

import json
from pathlib import Path

import typer

from ..errors import InputError
from ..limits import MAX_MC
from ..safety.draws import MC_DRAWS_VERIFY, check_mc_method
from .common import (
    EXIT_NOT_CONVERGED,
    EXIT_OK,
    MC_METHOD_OPTION,
    check_out_dir,
    check_size,
    command,
    console,
    fmt_value,
    read_trajectory,
)

VERIFY_EXIT_HELP = ("Exit codes: 0 every check passed; 3 a check failed (the trajectory "
                    "failed verification); 2 bad input (nothing written); 1 internal error.")


@command("verify", epilog=VERIFY_EXIT_HELP)
def verify_cmd(
    trajectory: Path = typer.Argument(..., help="trajectory JSON file"),
    mc: int = typer.Option(MC_DRAWS_VERIFY, "--mc", help="Monte Carlo draws per burn of the "
                           f"navigation and execution errors (0 = none, at most {MAX_MC})"),
    seed: int = typer.Option(0, "--seed", help="seed of the Monte Carlo draws"),
    mc_method: str = MC_METHOD_OPTION,
    out: Path | None = typer.Option(None, "--out", help="folder to write the safety report "
                                    "into (safety.json, safety.png)"),
    as_json: bool = typer.Option(False, "--json", help="print the report as JSON"),
) -> None:
    """Independent checks of a trajectory file and its passive safety (the free drift
    after every burn over the scenario's horizon, in the linear model and the nonlinear
    truth, with Monte Carlo); exit 0 if all pass, 3 otherwise."""
    check_size("--mc", mc, MAX_MC, "draws per burn", zero_ok=True)
    if seed < 0:
        raise InputError("--seed", f"must be a non-negative integer (got {seed})")
    check_mc_method(mc_method, "--mc-method")
    if out is not None:
        check_out_dir(out)
    traj = read_trajectory(trajectory)
    from ..scp.certify import trajectory_safety, write_safety
    from ..scp.verify import plan_truth, verify

    traj.check_grid()  # before the truth drifts are computed on its nodes
    shared = plan_truth(traj)  # one truth drift for both reports
    report = verify(traj, mc=mc, seed=seed, shared=shared)
    safety = trajectory_safety(traj, mc=mc, seed=seed, shared=shared, mc_method=mc_method)
    written = write_safety(safety, out) if out is not None else []
    if as_json:
        print(json.dumps({**report.to_dict(), "safety": safety.to_json()}, indent=1))
    else:
        from rich.markup import escape
        from rich.table import Table

        table = Table(title=escape(f"verify {trajectory.name}"))
        for col in ("check", "passed", "value", "limit", "detail"):
            table.add_column(col)
        for c in report.checks:
            table.add_row(*(escape(v) for v in (str(c.name), "yes" if c.passed else "NO",
                                                fmt_value(c.value), fmt_value(c.limit),
                                                str(c.detail or ""))))
        console.print(table)
        console.print(f"guarantee: {safety.guarantee}", markup=False)
        console.print("PASSED" if report.passed else "FAILED")
        for p in written:
            console.print(f"wrote {p}", markup=False)
    raise typer.Exit(code=EXIT_OK if report.passed else EXIT_NOT_CONVERGED)
