"""Verbs of the learned waypoint stage: `train-waypointer` and `evaluate waypoints`."""

from __future__ import annotations

import sys
from pathlib import Path
from typing import Any

import typer

from ..errors import InputError
from .common import check_out_dir, check_workers, command, console, err_console
from .evaluate import evaluate_command

_LOG_EVERY_EPOCHS = 10


@command("train-waypointer")
def train_waypointer_cmd(
    data: list[Path] = typer.Option(..., "--data", help="rollout dataset directory (shards + "
                                    "manifest.json, from `intentguide datagen`); repeat it to "
                                    "train on several datasets concatenated"),
    out: Path = typer.Option(..., "--out", help="model directory to write (model.safetensors, "
                             "config.json, model_card.json)"),
    weighted: bool = typer.Option(True, "--weighted/--unweighted",
                                  help="reward-weighted (paper) or plain maximum likelihood"),
    seed: int = typer.Option(0, "--seed", help="split, initialisation and shuffling seed"),
    epochs: int | None = typer.Option(None, "--epochs", help="most epochs (default: "
                                      "TrainConfig; early stopping ends sooner)"),
    threads: int | None = typer.Option(None, "--threads", help="torch threads (default: "
                                       "TrainConfig)"),
    batch_size: int | None = typer.Option(None, "--batch-size", help="batch size (default: "
                                          "TrainConfig)"),
    max_time: float | None = typer.Option(None, "--max-time", help="wall-clock budget [s] "
                                          "(default: none; a budget makes a run "
                                          "timing-dependent)"),
) -> None:
    """Train the conditional Gaussian MLP waypoint generator on the converged rollouts of a
    dataset (90/10 split, early stopping), torch on CPU; weights in safetensors."""
    from pydantic import ValidationError

    from ..schemas import error_line

    check_out_dir(out)
    overrides: dict[str, Any] = {"variant": "weighted" if weighted else "unweighted",
                                 "seed": seed}
    for key, v in (("epochs", epochs), ("threads", threads), ("batch_size", batch_size),
                   ("max_time_s", max_time)):
        if v is not None:
            overrides[key] = v
    from ..learning.waypoints.config import TrainConfig

    try:
        config = TrainConfig(**overrides)
    except ValidationError as err:
        e = error_line("config", err)
        flag = {"variant": "--weighted", "seed": "--seed", "epochs": "--epochs",
                "threads": "--threads", "batch_size": "--batch-size",
                "max_time_s": "--max-time"}.get(e.field.removeprefix("config."), e.field)
        raise InputError(flag, e.expected) from None

    from ..learning.waypoints.train import train_waypointer

    def log(rec: dict[str, Any]) -> None:
        if rec["epoch"] == 1 or rec["epoch"] % _LOG_EVERY_EPOCHS == 0:
            print(f"train-waypointer: epoch {rec['epoch']:4d}  train {rec['train_loss']:.4f}"
                  f"  val {rec['val_loss']:.4f}  best epoch {rec['best_epoch']}  "
                  f"{rec['elapsed_s']:.1f} s", file=sys.stderr, flush=True)

    rep = train_waypointer(data if len(data) > 1 else data[0], out, config, log)
    c = rep.card
    tr, ds, mt = c["training"], c["dataset"], c["metrics"]
    skipped = sum(ds["skipped"].values())
    console.print(
        f"train-waypointer: {config.variant}, {ds['used']} converged samples of "
        f"{ds['rows']} ({skipped} skipped), train {c['split']['train']} / val "
        f"{c['split']['val']}; {tr['epochs_run']} epochs ({tr['stopped']}, best "
        f"{tr['best_epoch']}) in {tr['train_s']:.1f} s ({tr['s_per_epoch']:.2f} s/epoch, "
        f"{tr['threads']} threads); val loss {mt['val_loss']:.4f}; {out}",
        markup=False, soft_wrap=True)


class _Progress:
    """A rich progress bar on a terminal; nothing elsewhere (the summary follows)."""

    def __init__(self) -> None:
        from rich.progress import (
            BarColumn,
            MofNCompleteColumn,
            Progress,
            TextColumn,
            TimeElapsedColumn,
            TimeRemainingColumn,
        )

        self.bar = Progress(TextColumn("evaluate waypoints"), BarColumn(),
                            MofNCompleteColumn(), TimeElapsedColumn(), TextColumn("ETA"),
                            TimeRemainingColumn(), console=err_console,
                            disable=not err_console.is_terminal)
        self.task: Any = None

    def __enter__(self) -> _Progress:
        self.bar.__enter__()
        return self

    def __exit__(self, *exc: Any) -> None:
        self.bar.__exit__(*exc)

    def __call__(self, done: int, total: int) -> None:
        if self.task is None:
            self.task = self.bar.add_task("cases", total=total)
        self.bar.update(self.task, completed=done)


@evaluate_command("waypoints")
def evaluate_waypoints_cmd(
    cases: int = typer.Option(500, "--cases", help="independently sampled test cases"),
    seed: int = typer.Option(777, "--seed", help="test-case seed (must differ from the "
                             "training dataset's)"),
    out: Path = typer.Option(..., "--out", help="output directory"),
    models_dir: Path | None = typer.Option(None, "--models-dir", help="directory holding "
                                           "waypointer-unweighted/ and waypointer-weighted/ "
                                           "(default: the shipped models)"),
    workers: int = typer.Option(1, "--workers", help="worker processes"),
) -> None:
    """The paper's waypoint-generation table: SCP success, reward mean/std and max waypoint
    error for the unweighted and weighted models and the heuristic; Markdown, JSON,
    per-case Parquet and the reward histogram PNG in --out."""
    from ..eval.waypoints import LEARNED, evaluate_waypoints

    check_out_dir(out)
    check_workers(workers)
    dirs = None
    if models_dir is not None:
        if not models_dir.is_dir():
            raise InputError("--models-dir", f"{str(models_dir)!r} is not a directory")
        dirs = {m: str(models_dir / f"waypointer-{m}") for m in LEARNED}
    command_line = (f"intentguide evaluate waypoints --cases {cases} --seed {seed} "
                    f"--out {out}" + (f" --models-dir {models_dir}" if models_dir else "")
                    + (f" --workers {workers}" if workers != 1 else ""))
    with _Progress() as prog:
        rep = evaluate_waypoints(cases, seed, out, dirs, workers, prog, command_line)
    for m, s in rep.summary.items():
        rew = ("-" if s["reward_mean"] is None
               else f"{s['reward_mean']:.2f} ± {s['reward_std']:.2f}")
        console.print(f"{m:>10}: SCP success {s['scp_success_pct']:.1f} %, reward {rew}, "
                      f"max wp error 0 m {s['wp_error_0m_pct']:.1f} % / < 5 m "
                      f"{s['wp_error_lt5m_pct']:.1f} % / < 10 m {s['wp_error_lt10m_pct']:.1f} %",
                      markup=False, soft_wrap=True)
    console.print(f"evaluate waypoints: {cases} cases in {rep.result['wall_s']:.1f} s; "
                  f"{out}/waypoints_eval.md", markup=False, soft_wrap=True)
