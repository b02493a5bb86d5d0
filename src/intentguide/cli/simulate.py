"""Verb `simulate`: a plan folder flown in closed loop (Monte Carlo runs in the nonlinear J2
truth with navigation and execution errors, re-planning, faults); writes simulation.json,
simulation_runs.parquet and simulation.png (docs/FORMATS.md, "Simulation")."""

from __future__ import annotations

import sys
import time
from pathlib import Path

import typer

from ..errors import InputError
from ..limits import MAX_SIM_RUNS, MAX_WORKERS
from .common import (
    EXIT_NOT_CONVERGED,
    EXIT_OK,
    check_out_dir,
    check_size,
    check_workers,
    command,
    console,
    read_trajectory,
)

SIMULATE_EXIT_HELP = ("Exit codes: 0 simulated (the files written); 3 the plan was refused "
                      "(its trajectory did not converge; nothing written); 2 bad input "
                      "(nothing written); 1 internal error.")
PROGRESS_EVERY_S = 10.0


def _missed_burn(value: str | None, burns: int) -> int | str | None:
    """--missed-burn K|random: a burn index of the plan (0..burns-1) or 'random'."""
    if value is None or value == "random":
        return value
    try:
        k = int(value)
    except ValueError:
        raise InputError("--missed-burn", f"expected a burn index or 'random' (got "
                         f"{value!r})") from None
    if not 0 <= k < burns:
        raise InputError("--missed-burn", f"the plan has {burns} burns: expected an index "
                         f"in 0..{burns - 1} or 'random' (got {k})")
    return k


def _progress() -> object:
    t0 = time.perf_counter()
    last = [0.0]

    def report(done: int, total: int) -> None:
        now = time.perf_counter()
        if now - last[0] >= PROGRESS_EVERY_S or done == total:
            last[0] = now
            print(f"simulate: {done}/{total} runs, {done / max(now - t0, 1e-9):.2f} runs/s",
                  file=sys.stderr, flush=True)

    return report


@command("simulate", epilog=SIMULATE_EXIT_HELP)
def simulate_cmd(
    plan_dir: Path = typer.Argument(..., metavar="PLANDIR",
                                    help="a folder written by `plan` (its trajectory.json)"),
    runs: int = typer.Option(100, "--runs", help=f"Monte Carlo runs, at most {MAX_SIM_RUNS:,}"),
    seed: int = typer.Option(0, "--seed", help="master seed (run i has its own seed, "
                             "recorded per run)"),
    replan: str = typer.Option("every-burn", "--replan", help="every-burn (re-solve the "
                               "remaining plan from the navigation estimate at every burn) "
                               "| none (open loop: the nominal burns)"),
    replan_waypoints: str = typer.Option("domains", "--replan-waypoints", help="domains (a "
                                         "re-solve may move the stages' waypoints inside "
                                         "their domain boxes) | pinned (the plan's waypoint "
                                         "states)"),
    workers: int = typer.Option(1, "--workers", help=f"processes, at most {MAX_WORKERS}"),
    backend: str = typer.Option("local", "--backend", help="local (a process pool) | dask"),
    address: str | None = typer.Option(None, "--address", help="a Dask scheduler to use "
                                       "(default: a local cluster of --workers)"),
    missed_burn: str | None = typer.Option(None, "--missed-burn", help="miss the plan's burn "
                                           "K (0-based, in time order) or a random one per "
                                           "run"),
    thrust_scale_sigma: float = typer.Option(0.0, "--thrust-scale-sigma", help="1-sigma "
                                             "thrust scale error per run, e.g. 0.05"),
    nav_bias_sigma: float = typer.Option(0.0, "--nav-bias-sigma", help="1-sigma constant "
                                         "navigation bias per run, in navigation standard "
                                         "deviations"),
    safe_mode: bool = typer.Option(False, "--safe-mode", help="a safe mode at a random node "
                                   "per run: no burn for the passive-safety horizon"),
    after_safe_mode: str = typer.Option("resume", "--after-safe-mode", help="resume (the "
                                        "remaining plan, delayed) | stop"),
    error_scale: float = typer.Option(1.0, "--error-scale", help="factor on the navigation "
                                      "and execution errors (0: none)"),
    replay_seed: int | None = typer.Option(None, "--replay-seed", help="fly the one run of "
                                           "this seed (a run's `seed` in the per-run table)"),
    out: Path | None = typer.Option(None, "--out", help="folder for the files (default "
                                    "PLANDIR)"),
    no_figure: bool = typer.Option(False, "--no-figure", help="skip simulation.png"),
) -> None:
    """Fly a plan in closed loop: N Monte Carlo runs in the nonlinear J2 truth with the
    scenario's navigation errors and Gates execution errors, re-planning at every burn by
    the plan's own SCP (or open loop), with optional faults; writes simulation.json,
    simulation_runs.parquet and simulation.png."""
    from ..sim.settings import SimSettings

    check_size("--runs", runs, MAX_SIM_RUNS, "runs")
    check_workers(workers)
    if seed < 0:
        raise InputError("--seed", f"must be a non-negative integer (got {seed})")
    if replay_seed is not None and replay_seed < 0:
        raise InputError("--replay-seed", f"must be a non-negative integer (got "
                         f"{replay_seed})")
    from ..data.backends import check_backend

    check_backend(backend, address, workers)
    if after_safe_mode not in ("resume", "stop"):
        raise InputError("--after-safe-mode", f"expected resume or stop (got "
                         f"{after_safe_mode!r})")
    if not plan_dir.is_dir():
        raise InputError("PLANDIR", f"{str(plan_dir)!r} is not a folder written by `plan`")
    traj_path = plan_dir / "trajectory.json"
    if not traj_path.is_file():
        raise InputError("PLANDIR", f"no trajectory.json in {str(plan_dir)!r}")
    out_dir = out if out is not None else plan_dir
    check_out_dir(out_dir)
    traj = read_trajectory(traj_path)
    from ..sim import flown_plan, simulate, write_simulation

    if traj.status != "converged":
        print(f"error: {traj_path}: the trajectory did not converge ({traj.status}); "
              "only a converged plan is flown", file=sys.stderr)
        raise typer.Exit(code=EXIT_NOT_CONVERGED)
    flown = flown_plan(traj)
    settings = SimSettings(replan=replan,
                           missed_burn=_missed_burn(missed_burn, len(flown.burn_nodes)),
                           thrust_scale_sigma=thrust_scale_sigma, nav_bias_sigma=nav_bias_sigma,
                           safe_mode=after_safe_mode if safe_mode else None,
                           error_scale=error_scale, replan_waypoints=replan_waypoints)
    seeds = [replay_seed] if replay_seed is not None else None
    sim = simulate(flown, settings, runs if seeds is None else 1, seed, workers=workers,
                   backend=backend, address=address, seeds=seeds,
                   progress=_progress())  # type: ignore[arg-type]
    doc, paths = write_simulation(sim, out_dir, figure=not no_figure)
    rates = doc["rates"]
    ti = rates["terminal_in_domain"]
    console.print(f"{doc['runs']} runs, replan {doc['replan']}: keep-out entries "
                  f"{doc['koz_entries']} (runs), final state in the target domain "
                  f"{doc['terminal_in_domain']} ({100 * ti['p']:.1f} %, 95 % interval "
                  f"{100 * ti['ci'][0]:.1f}-{100 * ti['ci'][1]:.1f} %)", markup=False)
    mr, dv, rs = doc["min_range_m"], doc["dv_mps"], doc["resolve_s"]
    console.print(f"min true range {mr['min']:.2f} m (p1 {mr['p1']:.2f}, median "
                  f"{mr['median']:.2f}); delta-v median {dv['median']:.5f} m/s (nominal "
                  f"{dv['nominal']:.5f}, p95 {dv['p95']:.5f}); re-solves "
                  f"{doc['resolves']['total']}, failed {doc['resolve_failures']}"
                  + (f", median {1e3 * rs['median']:.1f} ms, p90 {1e3 * rs['p90']:.1f} ms"
                     if rs["median"] is not None else ""), markup=False)
    w = doc["worst_run"]
    console.print(f"worst run {w['index']} (seed {w['seed']}): min range "
                  f"{w['min_range_m']:.2f} m", markup=False)
    for p in paths:
        console.print(f"wrote {p}", markup=False)
    raise typer.Exit(code=EXIT_OK)
