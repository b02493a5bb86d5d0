"""Supervised fine-tuning of the reasoning model (paper, "Reasoning model"; supplement
"Supervised Fine-tuning").

Each example is the chat prompt (system + user, through the tokenizer's chat template
with the generation prompt) followed by the answer and the end-of-sequence token. The
loss is token-wise cross-entropy over the answer only (prompt tokens have weight 0),
with weight `w_dec` on the tokens of the JSON values of tf and b_seq (the decision) and
`w_reason` on the other answer tokens, normalised by the sum of the weights; the decision
tokens are found from character spans through the fast tokenizer's offset mapping.

AdamW, linear warm-up then a cosine decay to `min_lr_ratio` over the run's progress,
which is the larger of step / total steps (--epochs, --max-steps) and elapsed time /
time budget (--time-budget-min): a wall-clock budget gets the full schedule whatever the
machine's speed. bf16 autocast (CPU AMX or CUDA), batches of 16,
seeded shuffling. The time budget makes the number of steps machine-dependent; with
--epochs and no budget the run is a deterministic function of the seed.

Early stopping: every `eval_every` steps and at the end, the loss on `val_examples`
validation examples (scenarios never trained on) is measured and the trained weights of
the lowest one are kept and restored at the end. With the paper's labels the targets are
noisy (the annotator's choice depends on four random candidates the model never sees) and
held-out loss rises once the model memorises the training scenarios' outcomes; with the
grid labels (the default data) the target is a function of the input, but its decision
part still stops improving on held-out scenarios before the training one does
(docs/RESULTS.md, "Reasoning model").
"""

from __future__ import annotations

import math
import resource
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from ...data.provenance import code_version, utc_now
from ...errors import InputError
from ..threads import torch_threads
from .config import ReasonerTrainConfig
from .examples import read_examples
from .prompt import messages, prompt_version_of

CARD_SCHEMA = "intentguide.reasoner-card/1"
VAL_LOSS_SEED = 1
LOG_EVERY = 25


@dataclass
class Encoded:
    ids: list[int]
    weights: list[float]
    decision: list[bool]


def decision_spans(answer: str) -> list[tuple[int, int]]:
    """Character spans [a, b) of the tf and b_seq JSON values inside an answer text."""
    a = answer.rindex('"tf":') + len('"tf":')
    b = answer.index(",", a)
    c = answer.rindex('"b_seq":') + len('"b_seq":')
    d = answer.index("]", c) + 1
    return [(a, b), (c, d)]


def prompt_text(tokenizer: Any, system: str, user: str) -> str:
    msgs = messages(user)
    msgs[0]["content"] = system
    return str(tokenizer.apply_chat_template(msgs, tokenize=False, add_generation_prompt=True))


def encode_example(tokenizer: Any, system: str, user: str, answer: str, w_dec: float,
                   w_reason: float) -> Encoded:
    """Token ids and loss weights of one example (module docstring)."""
    head = prompt_text(tokenizer, system, user)
    text = head + answer + tokenizer.eos_token
    enc = tokenizer(text, return_offsets_mapping=True, add_special_tokens=False)
    spans = [(len(head) + a, len(head) + b) for a, b in decision_spans(answer)]
    weights, dec = [], []
    for s, e in enc["offset_mapping"]:
        if s < len(head):
            weights.append(0.0)
            dec.append(False)
            continue
        is_dec = any(s < b and e > a for a, b in spans)
        weights.append(w_dec if is_dec else w_reason)
        dec.append(is_dec)
    return Encoded(list(enc["input_ids"]), weights, dec)


def lr_factor(step: int, progress: float, warmup: int, min_ratio: float) -> float:
    warm = min(1.0, (step + 1) / warmup) if warmup > 0 else 1.0
    p = min(max(progress, 0.0), 1.0)
    return warm * (min_ratio + (1.0 - min_ratio) * 0.5 * (1.0 + math.cos(math.pi * p)))


def _batch(items: Sequence[Encoded], pad_id: int, device: Any) -> tuple[Any, Any, Any, Any]:
    import torch

    n = max(len(e.ids) for e in items)
    ids = torch.full((len(items), n), pad_id, dtype=torch.long)
    att = torch.zeros((len(items), n), dtype=torch.long)
    w = torch.zeros((len(items), n), dtype=torch.float32)
    dec = torch.zeros((len(items), n), dtype=torch.bool)
    for r, e in enumerate(items):
        k = len(e.ids)
        ids[r, :k] = torch.tensor(e.ids)
        att[r, :k] = 1
        w[r, :k] = torch.tensor(e.weights)
        dec[r, :k] = torch.tensor(e.decision)
    return ids.to(device), att.to(device), w.to(device), dec.to(device)


def batch_loss(model: Any, batch: tuple[Any, Any, Any, Any], bf16: bool
               ) -> tuple[Any, dict[str, float]]:
    """(weighted loss, {answer_ce, decision_ce}) of one batch (next-token targets)."""
    import torch
    import torch.nn.functional as F

    ids, att, w, dec = batch
    with torch.autocast(ids.device.type, dtype=torch.bfloat16, enabled=bf16):
        logits = model(input_ids=ids, attention_mask=att).logits
    logits = logits[:, :-1].float()
    tgt, wt, dt = ids[:, 1:], w[:, 1:], dec[:, 1:]
    ce = F.cross_entropy(logits.reshape(-1, logits.shape[-1]), tgt.reshape(-1),
                         reduction="none").view_as(wt)
    loss = (ce * wt).sum() / wt.sum().clamp_min(1e-9)
    ce = ce.detach()
    ans = wt > 0
    stats = {"answer_ce": float(ce[ans].mean()) if ans.any() else float("nan"),
             "decision_ce": float(ce[dt].mean()) if dt.any() else float("nan")}
    return loss, stats


def _device(config: ReasonerTrainConfig) -> str:
    import torch

    if config.device == "auto":
        return "cuda" if torch.cuda.is_available() else "cpu"
    if config.device == "cuda" and not torch.cuda.is_available():
        raise InputError("device", "cuda is not available on this machine")
    return config.device


def peak_rss_mb() -> float:
    """Peak resident memory of this process [MiB] (ru_maxrss is in KiB on Linux)."""
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0


def evaluate_loss(model: Any, data: Sequence[Encoded], pad_id: int, device: Any,
                  bf16: bool, batch_size: int) -> dict[str, float]:
    import torch

    model.eval()
    tot: dict[str, float] = {"loss": 0.0, "answer_ce": 0.0, "decision_ce": 0.0}
    n = 0
    with torch.no_grad():
        for a in range(0, len(data), batch_size):
            items = data[a:a + batch_size]
            loss, st = batch_loss(model, _batch(items, pad_id, device), bf16)
            tot["loss"] += float(loss) * len(items)
            tot["answer_ce"] += st["answer_ce"] * len(items)
            tot["decision_ce"] += st["decision_ce"] * len(items)
            n += len(items)
    model.train()
    return {k: v / max(n, 1) for k, v in tot.items()}


ProgressFn = Callable[[dict[str, Any]], None]


def train_reasoner(data_dir: str | Path, out_dir: str | Path, config: ReasonerTrainConfig,
                   progress: ProgressFn | None = None) -> dict[str, Any]:
    """Train on DATA's train split (validation loss on its val split, evaluation on its
    test split), save to out_dir, return the model card."""
    rows, manifest = read_examples(data_dir)
    dataset = {"dir": str(data_dir), "schema": manifest.get("schema"),
               "examples_config": manifest.get("config"),
               "rollouts_content_hash": manifest["config"].get("rollouts_content_hash"),
               "examples_sha256": [e["sha256"] for e in manifest.get("shards", [])]}
    return train_on_rows(rows, out_dir, config, dataset, progress)


def train_on_rows(rows: Sequence[dict[str, Any]], out_dir: str | Path,
                  config: ReasonerTrainConfig, dataset: dict[str, Any] | None = None,
                  progress: ProgressFn | None = None) -> dict[str, Any]:
    """Train on example rows (`split` says train / val / test), save, return the card.
    torch runs on config.threads threads; the process's count is restored afterwards."""
    with torch_threads(config.threads):
        return _train_on_rows(rows, out_dir, config, dataset, progress)


def _train_on_rows(rows: Sequence[dict[str, Any]], out_dir: str | Path,
                   config: ReasonerTrainConfig, dataset: dict[str, Any] | None,
                   progress: ProgressFn | None) -> dict[str, Any]:
    import torch

    from .model import build_default_model, load_base, save_reasoner, update_card
    from .tokenizer import train_tokenizer

    t_start = time.perf_counter()
    torch.manual_seed(config.seed)
    train_rows = [r for r in rows if r["split"] == "train"]
    val_rows = [r for r in rows if r["split"] == "val"]
    if not train_rows:
        raise InputError("data_dir", "holds no training examples")
    layouts = {prompt_version_of(r["user"]) for r in rows}
    if len(layouts) != 1:
        raise InputError("data_dir", f"mixes prompt layouts {sorted(layouts)}")
    layout = layouts.pop()
    device = _device(config)
    if config.scratch:
        texts = [t for r in train_rows for t in (r["system"], r["user"], r["answer"])]
        tok = train_tokenizer(texts, config.vocab_size, config.split_quotes)
        model = build_default_model(tok, config)
    else:
        model, tok = load_base(config)
    if not (config.load_in_4bit and device == "cuda"):
        model.to(device)
    t_tok = time.perf_counter()
    enc = [encode_example(tok, r["system"], r["user"], r["answer"], config.w_dec,
                          config.w_reason) for r in train_rows]
    from .evaluate import sample_rows

    val = [encode_example(tok, r["system"], r["user"], r["answer"], config.w_dec,
                          config.w_reason)
           for r in sample_rows(val_rows, config.val_examples, VAL_LOSS_SEED)]
    t_setup = time.perf_counter() - t_start
    longest = max(len(e.ids) for e in enc)
    limit = getattr(model.config, "max_position_embeddings", None)
    if limit is not None and longest > limit:
        raise InputError("data_dir", f"an example has {longest} tokens, the model takes {limit}")

    params = [p for p in model.parameters() if p.requires_grad]
    opt = torch.optim.AdamW(params, lr=config.peak_lr, weight_decay=config.weight_decay)
    steps_per_epoch = math.ceil(len(enc) / config.batch_size)
    total_steps = None
    if config.epochs is not None:
        total_steps = math.ceil(config.epochs * steps_per_epoch)
    if config.max_steps is not None:
        total_steps = min(total_steps or config.max_steps, config.max_steps)
    budget_s = None if config.time_budget_min is None else 60.0 * config.time_budget_min
    gen = torch.Generator().manual_seed(config.seed)
    pad_id = tok.pad_token_id
    history: list[dict[str, Any]] = []
    val_history: list[dict[str, Any]] = []
    best: dict[str, Any] = {"loss": math.inf, "step": 0, "state": None}

    def validate() -> None:
        """Validation loss now; keep a copy of the trained weights if it is the best."""
        if not val:
            return
        v = evaluate_loss(model, val, pad_id, device, config.bf16, config.batch_size)
        val_history.append({"step": step, **{k: round(x, 5) for k, x in v.items()}})
        if v["loss"] < best["loss"]:
            best.update(loss=v["loss"], step=step, stats=v, state={
                n: p.detach().clone() for n, p in model.named_parameters() if p.requires_grad})

    model.train()
    step, epoch, t0 = 0, 0, time.perf_counter()
    first_loss = last_loss = float("nan")
    recent: list[float] = []
    done = False
    while not done:
        order = torch.randperm(len(enc), generator=gen).tolist()
        for a in range(0, len(order), config.batch_size):
            elapsed = time.perf_counter() - t0
            prog = max(step / total_steps if total_steps else 0.0,
                       elapsed / budget_s if budget_s else 0.0)
            if prog >= 1.0:
                done = True
                break
            for g in opt.param_groups:
                g["lr"] = config.peak_lr * lr_factor(step, prog, config.warmup_steps,
                                                     config.min_lr_ratio)
            batch = _batch([enc[i] for i in order[a:a + config.batch_size]], pad_id, device)
            loss, st = batch_loss(model, batch, config.bf16)
            opt.zero_grad(set_to_none=True)
            loss.backward()
            torch.nn.utils.clip_grad_norm_(params, config.grad_clip)
            opt.step()
            last_loss = float(loss.detach())
            if step == 0:
                first_loss = last_loss
            recent.append(last_loss)
            step += 1
            if step % LOG_EVERY == 0:
                rec = {"step": step, "epoch": round(step / steps_per_epoch, 3),
                       "elapsed_s": round(time.perf_counter() - t0, 2),
                       "loss": round(sum(recent) / len(recent), 5),
                       "lr": opt.param_groups[0]["lr"], **{k: round(v, 5)
                                                           for k, v in st.items()}}
                recent = []
                history.append(rec)
                if progress:
                    progress(rec)
            if config.eval_every and step % config.eval_every == 0:
                validate()
        epoch += 1
    train_s = time.perf_counter() - t0
    validate()
    if best["state"] is not None:  # early stopping: the weights of the best validation loss
        with torch.no_grad():
            for n, p in model.named_parameters():
                if n in best["state"]:
                    p.copy_(best["state"][n])
    val_stats = best.get("stats", {})
    card: dict[str, Any] = {
        "schema": CARD_SCHEMA, "created": utc_now(), "code_version": code_version(),
        "model": {"kind": "from-scratch Qwen2" if config.scratch else "pretrained",
                  "base_model": config.base_model, "lora": config.lora,
                  "load_in_4bit": config.load_in_4bit,
                  "parameters": sum(p.numel() for p in model.parameters()),
                  "trainable_parameters": sum(p.numel() for p in params),
                  "vocab_size": len(tok), "prompt_version": layout},
        "dataset": {**(dataset or {}), "train_examples": len(enc), "val_examples": len(val_rows),
                    "test_examples": sum(r["split"] == "test" for r in rows),
                    "mean_tokens": round(sum(len(e.ids) for e in enc) / len(enc), 1),
                    "max_tokens": longest},
        "training": {"steps": step, "epochs": round(step / steps_per_epoch, 3),
                     "batch_size": config.batch_size, "device": device,
                     "threads": config.threads, "bf16": config.bf16,
                     "setup_s": round(t_setup, 2), "tokenize_s": round(t0 - t_tok, 2),
                     "train_s": round(train_s, 2),
                     "s_per_step": round(train_s / max(step, 1), 4),
                     "first_loss": first_loss, "final_loss": last_loss,
                     "val": val_stats, "best_step": best["step"],
                     "val_examples": len(val), "peak_rss_mb": round(peak_rss_mb(), 1),
                     "history": history, "val_history": val_history},
    }
    card["training"]["total_s"] = round(time.perf_counter() - t_start, 2)
    save_reasoner(out_dir, model, tok, config, card)  # the weights are safe from here on
    test_rows = [r for r in rows if r["split"] == "test"]
    if config.eval_examples > 0 and test_rows:
        from .decode import Decoder
        from .evaluate import evaluate_decoder, sample_rows

        model.eval()
        dec = Decoder(model, tok, config.max_reason_tokens, prompt_version=layout)
        card["eval"] = evaluate_decoder(dec, sample_rows(test_rows,
                                                         config.eval_examples))["summary"]
        card = update_card(out_dir, card)
    return card
