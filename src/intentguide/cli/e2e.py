"""`intentguide evaluate e2e`: the end-to-end tables (the paper's four pipelines, the
searches, exhaustive, oracle and random rows; strict and tolerance readings), resumable
like datagen."""

from __future__ import annotations

import time
from pathlib import Path

import typer

from .common import case_progress, check_workers, console
from .evaluate import evaluate_command


@evaluate_command("e2e")
def evaluate_e2e_cmd(
    cases: int = typer.Option(500, "--cases", help="Number of test inputs."),
    seed: int = typer.Option(8, "--seed", help="Seed of the test inputs (not a training seed)."),
    out: Path = typer.Option(..., "--out", help="Output directory (resumable)."),
    workers: int = typer.Option(1, "--workers", help="Worker processes."),
    backend: str = typer.Option("local", "--backend", help="local | dask"),
    reasoner_dir: str | None = typer.Option(None, "--reasoner-model",
                                            help="Reasoner model dir (default: shipped)."),
    waypointer_dir: str | None = typer.Option(None, "--waypointer-model",
                                              help="Waypointer model dir (default: shipped)."),
    shard_size: int = typer.Option(25, "--shard-size", help="Cases per shard."),
    force: bool = typer.Option(False, "--force", help="Discard an existing evaluation."),
    partial: bool = typer.Option(False, "--partial", help="Run nothing: tabulate the "
                                 "finished shards of an unfinished run of this config."),
    waypoint_regions: str = typer.Option(
        "none", "--waypoint-regions", help="none (the paper's: waypoints pinned) | learned "
        "(every row's waypoints may move inside their domain boxes; the same safety row)"),
) -> None:
    """Feasibility, SCP success, intent-reasoning match and win rates (strict and
    tolerance readings) of the paper's four pipelines, the K-proposal searches, the
    exhaustive ceiling, the oracle and random rows over independently sampled inputs."""
    from ..eval.e2e import evaluate_e2e, markdown

    check_workers(workers)
    t0 = time.perf_counter()
    progress = case_progress("e2e")

    res = evaluate_e2e(cases, seed, out, workers=workers, backend=backend,
                       model_dirs={"reasoner": reasoner_dir, "waypointer": waypointer_dir},
                       shard_size=shard_size, force=force, progress=progress,
                       partial=partial, waypoint_regions=waypoint_regions)
    console.print(markdown(res["rows"], res["meta"]))
    console.print(f"wrote {out}/e2e_eval.md, e2e_eval.json, per_case.parquet, e2e_wins.png "
                  f"in {time.perf_counter() - t0:.0f} s")
