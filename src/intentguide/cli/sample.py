"""Verb `sample`: seeded random scenarios, optionally with heuristic plans and waypoints."""

from __future__ import annotations

import sys
from pathlib import Path

import typer

from ..errors import InputError
from .common import check_out_dir, check_size, command, console

SAMPLE_COUNT_MAX = 100_000
"""Most cases one `sample` run writes (about 0.1 GB of scenario files; case i depends only
on (seed, i), so more cases are several runs)."""
PROGRESS_EVERY = 1000
"""A progress line on stderr every this many cases."""


def _progress(done: int, count: int) -> None:
    if count >= PROGRESS_EVERY and (done % PROGRESS_EVERY == 0 or done == count):
        print(f"sample: {done}/{count} cases", file=sys.stderr, flush=True)


@command("sample")
def sample_cmd(
    seed: int = typer.Option(..., "--seed", help="seed (non-negative integer)"),
    count: int = typer.Option(..., "--count", help=f"number of cases, 1 to "
                              f"{SAMPLE_COUNT_MAX:,}"),
    out: Path = typer.Option(..., "--out", help="directory to write (must be empty)"),
    mission: str | None = typer.Option(None, "--mission", help="circumnavigation, flyby "
                                       "or ducking (default: drawn per case)"),
    with_heuristics: bool = typer.Option(False, "--with-heuristics", help="also write the "
                                         "heuristic plan and waypoints of each case"),
    force: bool = typer.Option(False, "--force", help="overwrite a non-empty directory "
                               "(removes its earlier NNNNN.*.json and index.jsonl)"),
) -> None:
    """Seeded random scenarios (paper Table 4): DIR/NNNNN.scenario.json and DIR/index.jsonl;
    case i depends only on (seed, i)."""
    from ..data.cases import INDEX_FILE, prepare_cases_dir, sample_cases  # pyarrow: lazy
    from ..vocab import MISSIONS

    if seed < 0:
        raise InputError("--seed", f"must be a non-negative integer (got {seed})")
    check_size("--count", count, SAMPLE_COUNT_MAX, "cases per run")
    if mission is not None and mission not in MISSIONS:
        raise InputError("--mission", f"unknown mission {mission!r} (expected one of "
                         f"{', '.join(MISSIONS)})")
    check_out_dir(out)
    prepare_cases_dir(out, force)
    out.mkdir(parents=True, exist_ok=True)
    sample_cases(seed, count, out, mission, with_heuristics, progress=_progress)
    what = "scenarios, plans and waypoints" if with_heuristics else "scenarios"
    console.print(f"wrote {count} {what} to {out}/ (index in {out / INDEX_FILE})",
                  markup=False)
