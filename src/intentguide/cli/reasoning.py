"""Verbs of the reasoning stage: `reasoning-data` (rollouts + derived examples),
`train-reasoner` (fine-tuning) and `evaluate reasoner` (held-out measures)."""

from __future__ import annotations

import json
import sys
import time
from pathlib import Path
from typing import Any

import typer

from ..errors import InputError
from ..vocab import STATUSES
from .common import check_out_dir, check_workers, command, console, mission_and_scp, positive
from .evaluate import evaluate_command

_EVERY_S = 20.0


class _Lines:
    """Progress as a line on stderr at most every 20 s (and at the end)."""

    def __init__(self, what: str, unit: str) -> None:
        self.what, self.unit = what, unit
        self.t0 = time.perf_counter()
        self.last = 0.0

    def __call__(self, done: int, total: int) -> None:
        now = time.perf_counter()
        if now - self.last < _EVERY_S and done < total:
            return
        self.last = now
        print(f"{self.what}: {done}/{total} {self.unit}, {now - self.t0:.0f} s", file=sys.stderr,
              flush=True)


@command("reasoning-data")
def reasoning_data_cmd(
    scenarios: int = typer.Option(..., "--scenarios", help="number of scenarios (each gives "
                                  "its candidates' rollouts and up to 24 examples); a "
                                  "rerun with another count keeps the shards it shares"),
    labels: str = typer.Option("grid", "--labels", help="grid: candidates = every "
                               "admissible sequence x --tf-grid t_f values, label = the "
                               "strict lexicographic best (the decision stage's rule); "
                               "paper: M = 4 random candidates, tolerance lexicographic "
                               "label (the paper's table)"),
    tf_grid_n: int = typer.Option(6, "--tf-grid", help="t_f values per sequence of the "
                                  "grid labels"),
    seed: int = typer.Option(0, "--seed", help="dataset seed"),
    out: Path = typer.Option(..., "--out", help="dataset directory: rollouts/ and examples/"),
    waypointer: str = typer.Option("neural", "--waypointer", help="neural (the frozen "
                                   "learned model) | heuristic"),
    waypointer_model: Path | None = typer.Option(None, "--waypointer-model",
                                                 help="neural waypointer model dir "
                                                 "(default: the shipped one)"),
    workers: int = typer.Option(1, "--workers", help="worker processes"),
    backend: str = typer.Option("local", "--backend", help="local | dask"),
    address: str | None = typer.Option(None, "--address", help="Dask scheduler address"),
    shard_size: int = typer.Option(50, "--shard-size", help="scenarios per shard"),
    mission: str | None = typer.Option(None, "--mission", help="fix the mission (default: "
                                       "drawn per scenario)"),
    max_iterations: int | None = typer.Option(None, "--max-iterations",
                                              help="SCP iteration limit"),
    annotator: str = typer.Option("rule", "--annotator", help="rule | openai"),
    base_url: str | None = typer.Option(None, "--base-url", help="OpenAI-compatible "
                                        "endpoint, e.g. http://127.0.0.1:8000/v1"),
    model: str | None = typer.Option(None, "--model", help="model name at --base-url"),
    intents_per_scenario: int = typer.Option(24, "--intents-per-scenario",
                                             help="intent orderings per scenario (1-24; "
                                             "a seeded subset below 24)"),
    prompt_layout: int = typer.Option(2, "--prompt-layout", help="prompt layout of the "
                                      "examples: 2 states the chief's mean argument of "
                                      "latitude (the shipped model's), 1 the paper's lines"),
    force: bool = typer.Option(False, "--force", help="replace a dataset with another "
                               "config in --out"),
) -> None:
    """Reasoning dataset: admissible candidates per scenario (the admissible grid, or the
    paper's M = 4 random ones) through the waypointer and the SCP (intent-free,
    resumable), then annotated (input, target) examples for every intent ordering.
    Rerunning the same command resumes."""
    from functools import partial

    from pydantic import ValidationError

    from ..data.backends import check_backend
    from ..data.reasoning import RolloutsConfig, generate_rollouts
    from ..learning.reasoning.examples import ExamplesConfig, derive_examples
    from ..learning.waypoints import load_neural_waypointer, waypointer_sha256
    from ..schemas import error_line

    positive("--scenarios", scenarios)
    check_out_dir(out)
    positive("--seed", seed, zero_ok=True)
    positive("--shard-size", shard_size)
    check_workers(workers)
    check_backend(backend, address, workers)
    if waypointer not in ("neural", "heuristic"):
        raise InputError("--waypointer", f"expected neural or heuristic, got {waypointer!r}")
    if labels not in ("grid", "paper"):
        raise InputError("--labels", f"expected grid or paper, got {labels!r}")
    positive("--tf-grid", tf_grid_n)
    if annotator not in ("rule", "openai"):
        raise InputError("--annotator", f"expected rule or openai, got {annotator!r}")
    if annotator == "openai" and (not base_url or not model):
        raise InputError("--annotator", "openai needs --base-url URL and --model NAME")
    if not 1 <= intents_per_scenario <= 24:
        raise InputError("--intents-per-scenario", f"must lie in 1..24 (got "
                         f"{intents_per_scenario})")
    from ..learning.reasoning.prompt import PROMPT_VERSIONS

    if prompt_layout not in PROMPT_VERSIONS:
        raise InputError("--prompt-layout", f"expected one of "
                         f"{', '.join(map(str, PROMPT_VERSIONS))}, got {prompt_layout}")
    scp = mission_and_scp(mission, max_iterations)
    sha = waypointer_sha256(waypointer_model) if waypointer == "neural" else None
    try:
        rcfg = RolloutsConfig.model_validate({
            "scenarios": scenarios, "seed": seed, "shard_size": shard_size,
            "mission": mission, "waypointer": waypointer, "waypointer_sha256": sha,
            "candidate_set": "grid" if labels == "grid" else "random",
            "tf_grid": tf_grid_n, "scp": scp})
        ecfg = ExamplesConfig.model_validate({
            "seed": seed, "intents_per_scenario": intents_per_scenario,
            "selection": "strict" if labels == "grid" else "tolerance",
            "annotator": annotator, "openai_base_url": base_url, "openai_model": model,
            "prompt": prompt_layout})
    except ValidationError as err:
        raise error_line("config", err) from None
    try:
        neural = partial(load_neural_waypointer,
                         None if waypointer_model is None else str(waypointer_model))
        rep = generate_rollouts(out / "rollouts", rcfg, neural_waypointer=neural,
                                backend=backend, workers=workers, address=address,
                                force=force, progress=_Lines("rollouts", "scenarios"))
    except KeyboardInterrupt:
        print(f"reasoning-data: interrupted; rerun the same command to resume ({out})",
              file=sys.stderr)
        raise typer.Exit(code=130) from None
    st = rep.manifest["stats"]
    n_cand = sum(st.get(f"candidates_{k}", 0) for k in STATUSES)
    console.print(f"rollouts: {st.get('scenarios', 0)} scenarios ({rep.new_items} new) in "
                  f"{rep.wall_s:.1f} s; {st.get('candidates_converged', 0)} of {n_cand} "
                  f"candidates converged; content {str(rep.manifest['content_hash'])[:16]}",
                  markup=False, soft_wrap=True)
    m = derive_examples(out / "rollouts", out / "examples", ecfg, force=force)
    s = m["stats"]
    console.print(f"examples: {s.get('examples', 0)} (train {s.get('split_train', 0)}, val "
                  f"{s.get('split_val', 0)}, test {s.get('split_test', 0)}); dropped "
                  f"{s.get('dropped_no_converged', 0)} with no converged candidate; "
                  f"annotator {annotator}"
                  + (f", {s.get('openai_fallbacks', 0)} fallbacks" if annotator == "openai"
                     else "") + f"; {out}", markup=False, soft_wrap=True)


@command("train-reasoner")
def train_reasoner_cmd(
    data: Path = typer.Option(..., "--data", help="reasoning-data directory"),
    out: Path = typer.Option(..., "--out", help="model directory to write"),
    base_model: str | None = typer.Option(None, "--base-model", help="pretrained causal LM "
                                          "(name or local path; nothing is downloaded). "
                                          "Default: a small Qwen2 model from scratch"),
    lora: bool = typer.Option(False, "--lora", help="LoRA r 16, alpha 32 on q/v (with "
                              "--base-model)"),
    load_in_4bit: bool = typer.Option(False, "--load-in-4bit", help="4-bit base weights "
                                      "(needs bitsandbytes and --lora)"),
    epochs: float | None = typer.Option(None, "--epochs", help="epochs (without "
                                        "--time-budget-min: no time budget)"),
    time_budget_min: float | None = typer.Option(None, "--time-budget-min",
                                                 help="wall-clock budget of the training "
                                                 "loop [min] (default 25 without --epochs)"),
    max_steps: int | None = typer.Option(None, "--max-steps", help="optimizer step limit"),
    threads: int = typer.Option(2, "--threads", help="torch CPU threads (1 on a machine "
                                "whose cores are busy)"),
    seed: int = typer.Option(0, "--seed", help="training seed"),
    batch_size: int = typer.Option(16, "--batch-size"),
    lr: float | None = typer.Option(None, "--lr", help="peak learning rate (default 1e-3 "
                                    "from scratch, 2e-4 for a pretrained base)"),
    w_dec: float = typer.Option(2.0, "--w-dec", help="loss weight of the decision tokens"),
    w_reason: float = typer.Option(1.0, "--w-reason", help="loss weight of the reasoning "
                                   "tokens"),
    eval_examples: int = typer.Option(200, "--eval-examples", help="held-out examples "
                                      "evaluated into the model card"),
    device: str = typer.Option("auto", "--device", help="auto | cpu | cuda"),
) -> None:
    """Fine-tune the reasoning model on the train split of --data and write a model
    directory (weights, tokenizer, train_config.json, model_card.json)."""
    from pydantic import ValidationError

    from ..learning.reasoning.config import ReasonerTrainConfig
    from ..learning.reasoning.train import train_reasoner
    from ..schemas import error_line

    if time_budget_min is None and epochs is None and max_steps is None:
        time_budget_min = 25.0
    try:
        cfg = ReasonerTrainConfig.model_validate({
            "base_model": base_model, "lora": lora, "load_in_4bit": load_in_4bit,
            "epochs": epochs, "time_budget_min": time_budget_min, "max_steps": max_steps,
            "threads": threads, "seed": seed, "batch_size": batch_size, "lr": lr,
            "w_dec": w_dec, "w_reason": w_reason, "eval_examples": eval_examples,
            "device": device})
    except ValidationError as err:
        e = error_line("config", err)
        raise InputError("train-reasoner", e.expected) from None
    check_out_dir(out)

    def progress(rec: dict[str, Any]) -> None:
        if rec["step"] % 100 == 0:
            print(f"train-reasoner: step {rec['step']} epoch {rec['epoch']:.2f} loss "
                  f"{rec['loss']:.4f} lr {rec['lr']:.2e} {rec['elapsed_s']:.0f} s",
                  file=sys.stderr, flush=True)

    card = train_reasoner(data, out, cfg, progress)
    t = card["training"]
    ev = card.get("eval") or {}
    console.print(f"train-reasoner: {t['steps']} steps ({t['epochs']} epochs) in "
                  f"{t['train_s']:.0f} s ({t['s_per_step']:.3f} s/step, {t['threads']} "
                  f"threads), loss {t['first_loss']:.3f} -> {t['final_loss']:.3f}, peak RSS "
                  f"{t['peak_rss_mb']:.0f} MiB"
                  + (f"; held-out b_seq exact match {ev['exact_match_b_seq']:.3f}, "
                     f"admissible {ev['admissible_constrained']:.3f} constrained / "
                     f"{ev.get('admissible_unconstrained', float('nan')):.3f} unconstrained"
                     if ev else "") + f"; {out}", markup=False, soft_wrap=True)


@evaluate_command("reasoner")
def evaluate_reasoner_cmd(
    data: Path = typer.Option(..., "--data", help="reasoning-data directory"),
    model: Path | None = typer.Option(None, "--model", help="model directory (default: "
                                      "the shipped reasoner)"),
    out: Path = typer.Option(..., "--out", help="output directory"),
    limit: int = typer.Option(500, "--limit", help="held-out examples (test split, a "
                              "seeded random sample)"),
    threads: int = typer.Option(1, "--threads", help="torch CPU threads while decoding"),
    unconstrained: bool = typer.Option(True, "--unconstrained/--no-unconstrained",
                                       help="also decode without the constraint"),
) -> None:
    """Held-out measures of a reasoning model: exact match of b_seq with the annotator,
    |t_f error|, admissibility with and without the constraint, decoding latency. Writes
    reasoner_eval.json (summary and per-example rows) into --out."""
    from ..learning.reasoning.examples import read_examples
    from ..schemas import write_json_atomic

    positive("--limit", limit)
    positive("--threads", threads)
    check_out_dir(out)
    all_rows, manifest = read_examples(data)
    rows = [r for r in all_rows if r["split"] == "test"]
    if not rows:
        raise InputError("--data", "has no test-split examples")
    from ..data.reasoning import read_rollouts
    from ..learning.reasoning.decode import Decoder
    from ..learning.reasoning.evaluate import baselines, evaluate_decoder, sample_rows
    from ..learning.reasoning.model import load_reasoner
    from ..learning.threads import torch_threads

    loaded = load_reasoner(model)
    dec = Decoder.of(loaded)
    picked = sample_rows(rows, limit)
    with torch_threads(threads):
        res = evaluate_decoder(dec, picked, unconstrained=unconstrained,
                               progress=_Lines("evaluate reasoner", "examples"))
    rollouts = None
    if (data / "rollouts" / "manifest.json").is_file():
        table, _ = read_rollouts(data / "rollouts")
        rollouts = {r["index"]: r for r in table.to_pylist()}
    res["baselines"] = baselines([r for r in all_rows if r["split"] == "train"], picked,
                                 rollouts)
    res["meta"] = {"command": " ".join(["intentguide", *sys.argv[1:]]),
                   "model_dir": str(loaded.model_dir), "threads": threads,
                   "data": str(data), "examples_config": manifest.get("config")}
    out.mkdir(parents=True, exist_ok=True)
    write_json_atomic(out / "reasoner_eval.json", res)
    console.print(json.dumps({"summary": res["summary"], "baselines": res["baselines"]},
                             indent=1), markup=False)
    console.print(f"wrote {out / 'reasoner_eval.json'}", markup=False)
