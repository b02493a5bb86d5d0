"""`intentguide evaluate generalisation`: the learned and heuristic stages on shifted
scenario distributions, resumable like datagen."""

from __future__ import annotations

import time
from pathlib import Path

import typer

from .common import case_progress, check_size, check_workers, console
from .evaluate import evaluate_command


@evaluate_command("generalisation")
def evaluate_generalisation_cmd(
    cases: int = typer.Option(200, "--cases", help="Cases per row (a rerun with more cases "
                              "keeps the finished shards)."),
    seed: int = typer.Option(1515, "--seed", help="Seed of the test cases (not a training "
                             "seed)."),
    out: Path = typer.Option(..., "--out", help="Output directory (resumable)."),
    rows: str | None = typer.Option(None, "--rows", help="Comma-separated rows (default: "
                                    "all; see eval.generalisation.SHIFTS)."),
    search: int = typer.Option(8, "--search", help="Proposals of the decision stage."),
    workers: int = typer.Option(1, "--workers", help="Worker processes."),
    backend: str = typer.Option("local", "--backend", help="local | dask"),
    shard_cases: int = typer.Option(5, "--shard-cases", help="Cases of every row per shard."),
    force: bool = typer.Option(False, "--force", help="Discard an existing evaluation."),
) -> None:
    """SCP success, verification, fuel and reward against the heuristic and the decision's
    top-metric win per shifted distribution (altitude, inclination, eccentricity, r_koz,
    beta, off-domain start), with 95 % Wilson intervals."""
    from ..eval.generalisation import ROWS, evaluate_generalisation, markdown

    t0 = time.perf_counter()
    progress = case_progress("generalisation")

    from ..errors import InputError

    names = ROWS if rows is None else tuple(r.strip() for r in rows.split(","))
    bad = [r for r in names if r not in ROWS]
    if bad:
        raise InputError("--rows", f"unknown row {bad[0]!r} (expected some of "
                         f"{', '.join(ROWS)})")
    if shard_cases < 1:
        raise InputError("--shard-cases", f"must be a positive integer (got {shard_cases})")
    from ..limits import MAX_SEARCH

    check_size("--search", search, MAX_SEARCH, "proposals")
    check_workers(workers)
    res = evaluate_generalisation(cases, seed, out, rows=names, search=search,
                                  workers=workers, backend=backend, shard_cases=shard_cases,
                                  force=force, progress=progress)
    console.print(markdown(res["rows"], res["meta"]), markup=False)
    console.print(f"wrote {out}/generalisation.md, generalisation.json, per_case.parquet "
                  f"in {time.perf_counter() - t0:.0f} s", markup=False)
