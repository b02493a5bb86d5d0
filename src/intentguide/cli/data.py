"""Verbs `datagen` (the resumable rollout generator) and `dataset-info` (check a dataset)."""

from __future__ import annotations

import signal
import sys
import time
from pathlib import Path
from typing import Any

import typer

from ..limits import MAX_WORKERS
from .common import (
    check_out_dir,
    check_workers,
    command,
    console,
    err_console,
    mission_and_scp,
    positive,
)

_NON_TTY_EVERY_S = 30.0


class _Progress:
    """A rich progress bar (samples, rate, ETA) on a terminal; on anything else, a line
    per shard at most every 30 s, so logs stay short."""

    def __init__(self) -> None:
        from rich.progress import (
            BarColumn,
            MofNCompleteColumn,
            Progress,
            TaskProgressColumn,
            TextColumn,
            TimeElapsedColumn,
            TimeRemainingColumn,
        )

        self.tty = err_console.is_terminal
        self.bar = Progress(TextColumn("datagen"), BarColumn(), MofNCompleteColumn(),
                            TaskProgressColumn(), TextColumn("{task.fields[rate]}"),
                            TimeElapsedColumn(), TextColumn("ETA"), TimeRemainingColumn(),
                            console=err_console, disable=not self.tty)
        self.task: Any = None
        self.t0 = time.perf_counter()
        self.start_done = 0
        self.last_line = 0.0
        self.done = self.total = 0

    def __enter__(self) -> _Progress:
        self.bar.__enter__()
        return self

    def __exit__(self, *exc: Any) -> None:
        self.bar.__exit__(*exc)

    def rate(self, done: int) -> float:
        dt = time.perf_counter() - self.t0
        return (done - self.start_done) / dt if dt > 0 else 0.0

    def __call__(self, done: int, total: int) -> None:
        self.done, self.total = done, total
        if self.task is None:
            self.task = self.bar.add_task("datagen", total=total, completed=done, rate="")
            self.start_done = done
            self.t0 = time.perf_counter()
            return
        self.bar.update(self.task, completed=done, rate=f"{self.rate(done):.2f} samples/s")

    def shard(self, k: int) -> None:
        done, total = self.done, self.total
        if self.tty:
            return
        now = time.perf_counter()
        if now - self.last_line < _NON_TTY_EVERY_S and done < total:
            return
        self.last_line = now
        r = self.rate(done)
        eta = (total - done) / r if r > 0 else float("nan")
        print(f"datagen: shard {k} written, {done}/{total} samples, {r:.2f} samples/s, "
              f"ETA {eta:.0f} s", file=sys.stderr, flush=True)


def _terminate(signum: int, frame: Any) -> None:
    raise KeyboardInterrupt


def _cpus() -> int:
    import os

    return os.cpu_count() or 1


@command("datagen")
def datagen_cmd(
    count: int = typer.Option(..., "--count", help="number of samples"),
    seed: int = typer.Option(0, "--seed", help="dataset seed; sample i depends only on "
                             "(seed, i)"),
    out: Path = typer.Option(..., "--out", help="dataset directory (shards + manifest)"),
    workers: int | None = typer.Option(None, "--workers", help="worker processes "
                                       "(default: the number of CPUs)"),
    backend: str = typer.Option("local", "--backend", help="local | dask (ray: not "
                                "supported, use dask)"),
    address: str | None = typer.Option(None, "--address", help="Dask scheduler address, "
                                       "e.g. tcp://host:8786 (default: a local cluster)"),
    shard_size: int = typer.Option(500, "--shard-size", help="samples per Parquet shard"),
    mission: str | None = typer.Option(None, "--mission", help="circumnavigation | flyby | "
                                       "ducking (default: drawn per sample)"),
    distribution: str = typer.Option("paper", "--distribution", help="paper (Table 4: the "
                                     "ISS-like chief, r_koz 20-40 m, beta 0.75-2) | broad "
                                     "(chief altitude 350-1250 km, inclination 0.5-98 deg, "
                                     "eccentricity 0-0.01, r_koz 10-100 m, beta 0.75-3; "
                                     "scenario.sampling)"),
    max_iterations: int | None = typer.Option(None, "--max-iterations",
                                              help="SCP iteration limit (default: "
                                              "SCPSettings)"),
    force: bool = typer.Option(False, "--force", help="replace a dataset with a different "
                               "config in --out"),
) -> None:
    """Generate (or resume) a dataset of SCP rollouts: randomised scenario, heuristic plan
    and waypoints, SCP result, metrics and reward per sample; Parquet shards + manifest.

    Rerunning the same command after an interruption keeps the finished shards."""
    from pydantic import ValidationError

    from ..data import DatagenConfig, generate_dataset
    from ..data.backends import check_backend
    from ..schemas import error_line

    positive("--count", count)
    positive("--seed", seed, zero_ok=True)
    positive("--shard-size", shard_size)
    check_out_dir(out)
    w = min(_cpus(), MAX_WORKERS) if workers is None else workers
    check_workers(w)
    check_backend(backend, address, w)
    scp = mission_and_scp(mission, max_iterations)
    from ..scenario.sampling import check_distribution

    check_distribution(distribution, "--distribution")
    try:
        config = DatagenConfig.model_validate({"count": count, "seed": seed,
                                               "shard_size": shard_size, "mission": mission,
                                               "distribution": distribution, "scp": scp})
    except ValidationError as err:
        raise error_line("config", err) from None

    prog = _Progress()
    old_term = signal.signal(signal.SIGTERM, _terminate)  # `kill PID` = Ctrl-C
    try:
        with prog:
            report = generate_dataset(out, config, backend=backend, workers=w,
                                      address=address, force=force, progress=prog,
                                      on_shard=prog.shard)
    except KeyboardInterrupt:
        from ..data.store import read_manifest

        m = read_manifest(out) or {}
        print(f"datagen: interrupted; {m.get('shards_done', 0)} of {config.n_shards} "
              f"shards are finished in {out}; rerun the same command to resume",
              file=sys.stderr)
        raise typer.Exit(code=130) from None
    finally:
        signal.signal(signal.SIGTERM, old_term)
    m = report.manifest
    st = m["stats"]
    counts = ", ".join(f"{k} {v}" for k, v in st["status"].items() if v)
    console.print(
        f"datagen: {m['shards_done']}/{m['shards_total']} shards, {st['rows']} samples "
        f"({report.new_samples} new, {len(report.kept_shards)} shards kept) in "
        f"{report.wall_s:.1f} s, {report.samples_per_s:.2f} samples/s; {counts}; "
        f"content {str(m['content_hash'])[:16]}; {out}", markup=False, highlight=False,
        soft_wrap=True)


@command("dataset-info")
def dataset_info_cmd(
    directory: Path = typer.Argument(..., metavar="DIR", help="dataset directory"),
) -> None:
    """Print a dataset's manifest and statistics recomputed from its shards; exit 1 if a
    shard or a statistic does not match the manifest."""
    from rich.markup import escape
    from rich.table import Table

    from ..data import dataset_info

    info = dataset_info(directory)
    m = info.manifest
    cfg = m.get("config", {})
    head = Table(title=escape(f"dataset {directory}"), show_header=False)
    head.add_column("key", style="bold")
    head.add_column("value", overflow="fold")
    for k, v in (("schema", m.get("schema")), ("code version", m.get("code_version")),
                 ("created / updated", f"{m.get('created')} / {m.get('updated')}"),
                 ("count / seed / shard size",
                  f"{cfg.get('count')} / {cfg.get('seed')} / {cfg.get('shard_size')}"),
                 ("mission", cfg.get("mission") or "drawn per sample"),
                 ("reward lambda", cfg.get("reward_lambda")),
                 ("SCP max iterations", (cfg.get("scp") or {}).get("max_iterations")),
                 ("shards", f"{m.get('shards_done')} of {m.get('shards_total')}"
                  + ("" if info.complete else "  (incomplete: rerun datagen to finish)")),
                 ("content hash", m.get("content_hash") or "-")):
        head.add_row(escape(k), escape(str(v)))
    console.print(head)

    stats = Table(title="statistics")
    for col in ("statistic", "manifest", "recomputed from shards"):
        stats.add_column(col)
    ms, rs = m.get("stats", {}), info.recomputed
    stats.add_row("rows", str(ms.get("rows")), str(rs["rows"]))
    for s, n in rs["status"].items():
        stats.add_row(f"status {s}", str(ms.get("status", {}).get(s)), str(n))
    for k in ("count", "mean", "std", "min", "max"):
        a, b = ms.get("reward", {}).get(k), rs["reward"][k]
        fa = f"{a:.6g}" if isinstance(a, float) else str(a)
        fb = f"{b:.6g}" if isinstance(b, float) else str(b)
        stats.add_row(f"reward {k} (converged)", fa, fb)
    console.print(stats)
    versions = sorted({str(e.get("code_version")) for e in m.get("shards", [])})
    if len(versions) > 1:
        console.print(f"note: shards were written by {len(versions)} code versions: "
                      f"{'; '.join(versions)}", markup=False)
    for p in info.shard_problems:
        console.print(f"shard problem: {p}", markup=False)
    if info.stat_mismatches:
        console.print(f"mismatch: {', '.join(info.stat_mismatches)}", markup=False)
    console.print("OK: shards and statistics match the manifest" if info.ok
                  else "FAILED: the shards do not match the manifest", markup=False)
    raise typer.Exit(code=0 if info.ok else 1)
