"""Training of the waypoint model by (reward-weighted) maximum likelihood, torch on CPU.

`train_waypointer(data_dir, out_dir, config)`: the converged rows of the dataset
(`dataset.load_training_arrays`) are split 90/10 by a permutation seeded with
config.seed; AdamW with a cosine learning-rate decay over `epochs`; after every epoch the
validation loss (the variant's own loss over validation batches in a fixed order) decides
early stopping with `patience`, and the best epoch's weights are kept. torch.manual_seed
and a seeded torch.Generator for the shuffling make a run bit-reproducible for a given
seed and thread count (unless a wall-clock budget `max_time_s` cuts it short).
"""

from __future__ import annotations

import copy
import math
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from datetime import UTC, datetime
from pathlib import Path
from typing import Any

import numpy as np
import torch

from ... import VERSION_STRING, seeds
from ...errors import InputError
from ...seeds import stream_rng
from ..threads import torch_threads
from .artefacts import save_model
from .config import ModelConfig, TrainConfig
from .dataset import TrainingArrays, load_training_arrays
from .encoding import (
    ENCODING_VERSION,
    INPUT_DIM,
    INPUT_FEATURES,
    OUTPUT_FIELDS,
    feature_slices,
)
from .model import WaypointMLP, batch_loss, count_parameters, sample_nll

CARD_SCHEMA = "intentguide.waypointer-card/1"
LogFn = Callable[[dict[str, Any]], None]


@dataclass
class FitResult:
    model: WaypointMLP
    history: list[dict[str, Any]]
    best_epoch: int
    stopped: str                  # "early_stopping" | "max_epochs" | "time_budget"
    n_train: int
    n_val: int
    wall_s: float
    val_metrics: dict[str, float | None] = field(default_factory=dict)


def _tensors(a: TrainingArrays) -> dict[str, torch.Tensor]:
    return {k: torch.from_numpy(np.ascontiguousarray(getattr(a, k)))
            for k in ("x", "y", "mask", "sign", "sign_free", "reward")}


def _loss(model: WaypointMLP, t: dict[str, torch.Tensor], idx: torch.Tensor | slice,
          weighted: bool) -> tuple[torch.Tensor, torch.Tensor]:
    out = model(t["x"][idx])
    nll = sample_nll(out, t["y"][idx], t["mask"][idx], t["sign"][idx], t["sign_free"][idx])
    return batch_loss(nll, t["reward"][idx] if weighted else None), nll


@torch.no_grad()
def evaluate_loss(model: WaypointMLP, t: dict[str, torch.Tensor], batch_size: int,
                  weighted: bool) -> tuple[float, float]:
    """(the variant's loss averaged over batches in order, mean nll per sample)."""
    model.eval()
    n = int(t["x"].shape[0])
    losses, nll_sum = [], 0.0
    for b in range(0, n, batch_size):
        loss, nll = _loss(model, t, slice(b, b + batch_size), weighted)
        losses.append(float(loss))
        nll_sum += float(nll.sum())
    return float(np.mean(losses)), nll_sum / n


@torch.no_grad()
def _val_metrics(model: WaypointMLP, t: dict[str, torch.Tensor]) -> dict[str, float | None]:
    """Mean-prediction errors on the validation set: box parameters, shares, free signs."""
    model.eval()
    out = model(t["x"])
    m = t["mask"]
    p_err = (torch.sigmoid(out.mean[..., :2]) - torch.sigmoid(t["y"][..., :2])).abs()
    share_err = (torch.exp(out.mean[..., 2]) - torch.exp(t["y"][..., 2])).abs()
    free = t["sign_free"]
    right = ((out.sign_logit >= 0).float() == t["sign"]).float()
    return {"val_box_param_mae": float((p_err.mean(-1) * m).sum() / m.sum()),
            "val_share_mae": float((share_err * m).sum() / m.sum()),
            "val_free_sign_accuracy": (float((right * free).sum() / free.sum())
                                       if float(free.sum()) > 0 else None)}


def split_indices(n: int, val_fraction: float, seed: int) -> tuple[np.ndarray, np.ndarray]:
    """(train, val) row indices: a permutation seeded with `seed`, the first
    round(val_fraction n) (at least 1) rows for validation."""
    if n < 2:
        raise InputError("data_dir", f"needs at least 2 usable rows to split, got {n}")
    perm = stream_rng(seed, seeds.WAYPOINTER_VAL_SPLIT).permutation(n)
    n_val = min(n - 1, max(1, round(val_fraction * n)))
    return np.sort(perm[n_val:]), np.sort(perm[:n_val])


def fit(arrays: TrainingArrays, config: TrainConfig, log: LogFn | None = None) -> FitResult:
    """Train on arrays (module docstring); the returned model holds the best epoch. torch
    runs on config.threads threads; the process's count is restored afterwards."""
    with torch_threads(config.threads):
        return _fit(arrays, config, log)


def _fit(arrays: TrainingArrays, config: TrainConfig, log: LogFn | None) -> FitResult:
    t0 = time.perf_counter()
    tr_idx, va_idx = split_indices(len(arrays), config.val_fraction, config.seed)
    tr, va = _tensors(arrays.subset(tr_idx)), _tensors(arrays.subset(va_idx))
    weighted = config.variant == "weighted"
    torch.manual_seed(config.seed)
    gen = torch.Generator().manual_seed(config.seed)
    model = WaypointMLP(config.hidden, config.layers, config.log_std_min, config.log_std_max)
    opt = torch.optim.AdamW(model.parameters(), lr=config.lr,
                            weight_decay=config.weight_decay)
    n_tr = len(tr_idx)
    steps_per_epoch = math.ceil(n_tr / config.batch_size)
    total_steps = config.epochs * steps_per_epoch
    lr_min = config.lr * config.lr_min_fraction

    def lr_at(step: int) -> float:  # cosine decay from lr to lr_min over all epochs
        return lr_min + 0.5 * (config.lr - lr_min) * (1.0 + math.cos(math.pi * step / total_steps))

    best, best_epoch, best_state, bad = math.inf, 0, copy.deepcopy(model.state_dict()), 0
    history: list[dict[str, Any]] = []
    stopped, step = "max_epochs", 0
    for epoch in range(1, config.epochs + 1):
        model.train()
        order = torch.randperm(n_tr, generator=gen)
        tot, nb = 0.0, 0
        for b in range(0, n_tr, config.batch_size):
            for g in opt.param_groups:
                g["lr"] = lr_at(step)
            loss, _ = _loss(model, tr, order[b:b + config.batch_size], weighted)
            opt.zero_grad(set_to_none=True)
            loss.backward()
            opt.step()
            tot += loss.item()
            nb += 1
            step += 1
        val_loss, val_nll = evaluate_loss(model, va, config.batch_size, weighted)
        rec = {"epoch": epoch, "train_loss": tot / nb, "val_loss": val_loss,
               "val_nll": val_nll, "elapsed_s": time.perf_counter() - t0}
        history.append(rec)
        if not math.isfinite(val_loss):
            raise RuntimeError(f"validation loss is not finite at epoch {epoch}")
        if val_loss < best - config.min_delta:
            best, best_epoch, bad = val_loss, epoch, 0
            best_state = copy.deepcopy(model.state_dict())
        else:
            bad += 1
        rec["best_epoch"] = best_epoch
        if log:
            log(rec)
        if bad >= config.patience:
            stopped = "early_stopping"
            break
        if config.max_time_s is not None and rec["elapsed_s"] >= config.max_time_s:
            stopped = "time_budget"
            break
    model.load_state_dict(best_state)
    model.eval()
    return FitResult(model, history, best_epoch, stopped, n_tr, len(va_idx),
                     time.perf_counter() - t0, _val_metrics(model, va))


@dataclass
class TrainReport:
    model_dir: Path
    card: dict[str, Any]
    fit: FitResult


def model_card(arrays: TrainingArrays, config: TrainConfig, res: FitResult,
               data_dir: Any, load_s: float) -> dict[str, Any]:
    """The JSON model card: inputs, outputs, dataset identity (several datasets: the first
    one's identity, the totals, and `parts` with each one's), split, losses, timings."""
    best = res.history[res.best_epoch - 1] if res.best_epoch else res.history[-1]
    m = arrays.manifest
    sl = feature_slices()
    return {
        "schema": CARD_SCHEMA, "name": f"waypointer-{config.variant}",
        "description": ("Conditional Gaussian MLP waypoint generator (paper, 'Waypoint "
                        "generation model'), trained by "
                        + ("reward-weighted" if config.variant == "weighted" else "unweighted")
                        + " maximum likelihood on converged SCP rollouts. Deterministic "
                        "mean prediction; waypoints lie in their target domains by "
                        "construction (bounded box parametrisation)."),
        "variant": config.variant, "encoding_version": ENCODING_VERSION,
        "inputs": {"dim": INPUT_DIM, "features": [
            {"name": n, "slice": list(sl[n]), "encoding": e} for n, _, e in INPUT_FEATURES]},
        "outputs": {"per_slot": [{"name": n, "shape": s} for n, s in OUTPUT_FIELDS],
                    "decoding": "waypoint = domain_param_to_roe(target domain, sigmoid(mean "
                                "z), E/I sign); durations = integer projection of "
                                "softmax(mean log-shares) * N onto the windows, sum N"},
        "parameters": count_parameters(res.model),
        "dataset": {"dir": str(arrays.parts[0]["dir"]) if arrays.parts else str(data_dir),
                    "manifest_sha256": arrays.manifest_sha256,
                    "content_hash": m.get("content_hash"), "config": m.get("config"),
                    "rows": arrays.rows_total, "converged": arrays.rows_converged,
                    "used": len(arrays), "skipped": arrays.skipped,
                    **({"parts": arrays.parts} if len(arrays.parts) > 1 else {})},
        "split": {"train": res.n_train, "val": res.n_val, "val_fraction": config.val_fraction,
                  "seed": config.seed},
        "training": {"epochs_run": len(res.history), "best_epoch": res.best_epoch,
                     "stopped": res.stopped, "train_s": round(res.wall_s, 3),
                     "load_s": round(load_s, 3),
                     "s_per_epoch": round(res.wall_s / max(1, len(res.history)), 4),
                     "threads": config.threads, "torch": torch.__version__},
        "metrics": {"train_loss": best["train_loss"], "val_loss": best["val_loss"],
                    "val_nll": best["val_nll"], **res.val_metrics},
        "files": {"weights": "model.safetensors", "config": "config.json"},
        "version": VERSION_STRING,
        "created": datetime.now(UTC).strftime("%Y-%m-%dT%H:%M:%SZ"),
    }


def train_waypointer(data_dir: str | Path | Sequence[str | Path], out_dir: str | Path,
                     config: TrainConfig, log: LogFn | None = None) -> TrainReport:
    """Load the dataset(s), fit, and write model.safetensors, config.json, model_card.json."""
    out = Path(out_dir)
    if out.exists() and not out.is_dir():
        raise InputError("out_dir", f"{str(out)!r} is a file, expected a directory")
    t0 = time.perf_counter()
    arrays = load_training_arrays(data_dir)
    load_s = time.perf_counter() - t0
    res = fit(arrays, config, log)
    card = model_card(arrays, config, res, data_dir, load_s)
    save_model(out, res.model, ModelConfig.model_validate({"train": config}), card)
    return TrainReport(out, card, res)
