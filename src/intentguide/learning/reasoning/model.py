"""Building, saving and loading the reasoning model (transformers + peft, one code path).

A model directory holds:
- from scratch: model.safetensors + config.json + generation_config.json (save_pretrained,
  weights in bf16: exact for a bf16-trained model and half the size), the tokenizer
  files (tokenizer.json, tokenizer_config.json, chat_template.jinja);
- LoRA: adapter_model.safetensors + adapter_config.json (which names the base model) and
  the tokenizer; the base weights stay where they are;
- always: train_config.json (`ReasonerTrainConfig`) and model_card.json (dataset hash,
  sizes, losses, timings, memory, evaluation, and the sha256 of every weight file).

`load_reasoner(dir)` checks, in order, and raises InputError with one line naming the
problem: directory missing; train_config.json missing, not JSON or not of schema
intentguide.reasoner/1; model_card.json missing or not JSON; a weight file missing or
whose sha256 differs from the card's (corrupt or mismatched); tokenizer unreadable;
weights unreadable; tokenizer size different from the model's embedding rows, or a
special token missing. Nothing is downloaded (local_files_only).
"""

from __future__ import annotations

import hashlib
import importlib.util
import json
import os
import shutil
import tempfile
from dataclasses import dataclass
from importlib import resources
from pathlib import Path
from typing import Any

from pydantic import ValidationError

from ...errors import InputError
from ...schemas import error_line, write_bytes_atomic, write_json_atomic
from .config import ReasonerTrainConfig
from .prompt import SPECIAL_TOKENS

TRAIN_CONFIG = "train_config.json"
CARD = "model_card.json"
WEIGHTS = "model.safetensors"
ADAPTER = "adapter_model.safetensors"
SHIPPED_NAME = "reasoner"


def shipped_model_dir() -> Path:
    """intentguide/assets/models/reasoner (importlib.resources)."""
    return Path(str(resources.files("intentguide") / "assets" / "models" / SHIPPED_NAME))


def reasoner_sha256(model_dir: str | Path | None) -> str:
    """sha256 over the (name, content) of the files of a reasoner directory (None: the
    shipped one): what a resumable evaluation keys its results by, so a retrained model
    in the same directory is never mistaken for the old one."""
    from ...data.store import directory_sha256

    d = shipped_model_dir() if model_dir is None else Path(model_dir)
    if not d.is_dir():
        raise InputError("reasoner_model", f"{str(d)!r} is not a directory")
    return directory_sha256(d)


def _quiet() -> None:
    from transformers.utils import logging as hf_logging

    hf_logging.disable_progress_bar()
    hf_logging.set_verbosity_error()


def build_default_model(tokenizer: Any, config: ReasonerTrainConfig | None = None) -> Any:
    """A randomly initialised Qwen2ForCausalLM sized for `tokenizer` (config: the
    architecture fields of ReasonerTrainConfig; defaults: hidden 256, 4 layers, 4 heads,
    2 KV heads, FFN 1024, tied embeddings, 512 positions)."""
    import torch
    from transformers import Qwen2Config, Qwen2ForCausalLM

    c = config or ReasonerTrainConfig.model_validate({})
    torch.manual_seed(c.seed)
    qcfg = Qwen2Config(vocab_size=len(tokenizer), hidden_size=c.hidden,
                       num_hidden_layers=c.layers, num_attention_heads=c.heads,
                       num_key_value_heads=c.kv_heads, intermediate_size=c.ffn,
                       tie_word_embeddings=True, max_position_embeddings=c.max_positions,
                       pad_token_id=tokenizer.pad_token_id,
                       eos_token_id=tokenizer.eos_token_id, bos_token_id=None)
    return Qwen2ForCausalLM(qcfg)


def load_base(config: ReasonerTrainConfig) -> tuple[Any, Any]:
    """(model, tokenizer) of a pretrained base (local files only), with LoRA and 4-bit
    loading as the config says; InputError if it cannot be loaded."""
    import torch
    from transformers import AutoModelForCausalLM, AutoTokenizer

    _quiet()
    name = str(config.base_model)
    model: Any
    if (Path(name) / TRAIN_CONFIG).is_file():  # one of our own model directories
        loaded = load_reasoner(name)
        if loaded.config.lora:
            raise InputError("base_model", "a LoRA reasoner cannot be a base model")
        model, tok = loaded.model, loaded.tokenizer
    else:
        kw: dict[str, Any] = {"local_files_only": True}
        if config.load_in_4bit:
            if importlib.util.find_spec("bitsandbytes") is None:
                raise InputError("load_in_4bit", "needs the bitsandbytes package (pip "
                                 "install bitsandbytes); it is not a dependency of "
                                 "intentguide")
            from transformers import BitsAndBytesConfig

            kw["quantization_config"] = BitsAndBytesConfig(
                load_in_4bit=True, bnb_4bit_quant_type="nf4", bnb_4bit_use_double_quant=True,
                bnb_4bit_compute_dtype=torch.bfloat16)
        try:
            tok = AutoTokenizer.from_pretrained(name, local_files_only=True)
            model = AutoModelForCausalLM.from_pretrained(name, **kw)
        except (OSError, ValueError) as exc:
            raise InputError("base_model", f"cannot load {name!r} from local files "
                             f"(no download is attempted): {str(exc).splitlines()[0]}"
                             ) from None
        if tok.pad_token_id is None:
            tok.pad_token = tok.eos_token
        if len(tok) > model.get_input_embeddings().weight.shape[0]:
            model.resize_token_embeddings(len(tok))  # tokens the checkpoint lacks rows for
        if tok.chat_template is None:
            from .prompt import QWEN_CHAT_TEMPLATE

            tok.chat_template = QWEN_CHAT_TEMPLATE
    if config.lora:
        from peft import LoraConfig, get_peft_model, prepare_model_for_kbit_training

        if config.load_in_4bit:
            model = prepare_model_for_kbit_training(model)
        model = get_peft_model(model, LoraConfig(
            r=config.lora_r, lora_alpha=config.lora_alpha, lora_dropout=config.lora_dropout,
            target_modules=list(config.lora_targets), task_type="CAUSAL_LM"))
    return model, tok


def sha256_file(p: Path) -> str:
    h = hashlib.sha256()
    with p.open("rb") as fh:
        for block in iter(lambda: fh.read(1 << 20), b""):
            h.update(block)
    return h.hexdigest()


def save_reasoner(out_dir: str | Path, model: Any, tokenizer: Any,
                  config: ReasonerTrainConfig, card: dict[str, Any]) -> Path:
    """Write the model directory (module docstring) into a temporary sibling, then swap it
    in, so a reader never sees a half-written directory."""
    import torch

    _quiet()
    out = Path(out_dir)
    if out.exists() and not out.is_dir():
        raise InputError("out_dir", f"{str(out)!r} is a file, expected a directory")
    out.parent.mkdir(parents=True, exist_ok=True)
    tmp = Path(tempfile.mkdtemp(prefix=f".{out.name}.", dir=out.parent))
    try:
        if not config.scratch:
            model.save_pretrained(tmp, safe_serialization=True)
        else:
            state = {k: v.detach().to(torch.bfloat16) for k, v in model.state_dict().items()}
            model.save_pretrained(tmp, state_dict=state, safe_serialization=True)
            cfg_path = tmp / "config.json"
            cfg = json.loads(cfg_path.read_text())
            cfg["dtype"] = "bfloat16"
            cfg_path.write_text(json.dumps(cfg, indent=2) + "\n")
        tokenizer.save_pretrained(tmp)
        write_json_atomic(tmp / TRAIN_CONFIG, config.to_json())
        card = dict(card)
        card["files"] = {p.name: sha256_file(p) for p in sorted(tmp.glob("*.safetensors"))}
        write_json_atomic(tmp / CARD, card)
        (tmp / "README.md").write_text(card_markdown(card))
        umask = os.umask(0)
        os.umask(umask)
        for p in tmp.iterdir():  # mkdtemp and some writers create 0700 / 0600
            p.chmod(0o666 & ~umask)
        tmp.chmod(0o777 & ~umask)
        if out.exists():
            old = out.with_name(f".{out.name}.old")
            shutil.rmtree(old, ignore_errors=True)
            out.rename(old)
            tmp.rename(out)
            shutil.rmtree(old, ignore_errors=True)
        else:
            tmp.rename(out)
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise
    return out


def update_card(model_dir: str | Path, card: dict[str, Any]) -> dict[str, Any]:
    """Rewrite model_card.json (keeping its weight checksums) and README.md."""
    d = Path(model_dir)
    old = _read_json(d / CARD, "the model card")
    card = {**card, "files": old.get("files", {})}
    write_json_atomic(d / CARD, card)
    write_bytes_atomic(d / "README.md", card_markdown(card).encode())
    return card


def _num(v: Any) -> str:
    return f"{v:.3f}" if isinstance(v, float) else str(v)


def card_markdown(card: dict[str, Any]) -> str:
    """A short human-readable model card (README.md) from model_card.json."""
    m, d, t = card.get("model", {}), card.get("dataset", {}), card.get("training", {})
    ev = card.get("eval") or {}
    lines = [
        "# intentguide reasoning model", "",
        "Maps the scenario context (x0 in qnsROE, r_koz, beta, mission; in prompt layout 2 "
        "also the chief's mean argument of latitude) and an ordered "
        "intent to a one-sentence reason, t_f and a behaviour sequence (paper, \"Reasoning "
        "model\"). Decoding is constrained: every answer is admissible "
        "(`intentguide.learning.reasoning.decode`).", "",
        f"- model: {m.get('kind')}, {m.get('parameters')} parameters "
        f"({m.get('trainable_parameters')} trained), vocabulary {m.get('vocab_size')}"
        + (f", base {m.get('base_model')}" if m.get("base_model") else "")
        + (", LoRA" if m.get("lora") else "")
        + f", prompt layout {m.get('prompt_version', 1)}",
        f"- data: {d.get('train_examples')} training examples from `{d.get('dir')}` "
        f"(rollouts {str(d.get('rollouts_content_hash'))[:16]})",
        f"- training: {t.get('steps')} steps, {t.get('epochs')} epochs, "
        f"{t.get('train_s')} s on {t.get('device')} with {t.get('threads')} threads "
        f"({t.get('s_per_step')} s/step), loss {_num(t.get('first_loss'))} -> "
        f"{_num(t.get('final_loss'))}, peak RSS {t.get('peak_rss_mb')} MiB",
        f"- created {card.get('created')} by {card.get('code_version')}"]
    if ev:
        lines += ["", f"Held-out ({ev.get('examples')} examples): b_seq exact match "
                  f"{ev.get('exact_match_b_seq'):.3f}, mean |t_f error| "
                  f"{ev.get('tf_abs_err_mean_s'):.0f} s, admissible "
                  f"{ev.get('admissible_constrained'):.3f} (constrained); unconstrained: "
                  f"admissible decision "
                  f"{ev.get('decision_admissible_unconstrained', float('nan')):.3f}, whole "
                  f"answer well-formed "
                  f"{ev.get('admissible_unconstrained', float('nan')):.3f}; median latency "
                  f"{ev.get('latency_median_s'):.3f} s."]
    lines += ["", "Files: model.safetensors or adapter_model.safetensors (weights), "
              "config.json, tokenizer files, train_config.json (the typed training config), "
              "model_card.json (all of the above and the weights' sha256, checked on load).",
              ""]
    return "\n".join(lines)


@dataclass
class LoadedReasoner:
    model: Any
    tokenizer: Any
    config: ReasonerTrainConfig
    card: dict[str, Any]
    model_dir: Path


def card_prompt_version(card: dict[str, Any]) -> int:
    """The prompt layout a model was trained on (`prompt.PROMPT_VERSIONS`); a card from
    before layouts were recorded: 1, the paper's."""
    return int((card.get("model") or {}).get("prompt_version", 1))


def _read_json(p: Path, what: str) -> Any:
    if not p.is_file():
        raise InputError(str(p), f"is missing ({what}): not a reasoner model directory")
    try:
        return json.loads(p.read_text())
    except (OSError, UnicodeDecodeError, ValueError) as exc:
        raise InputError(str(p), f"is not valid JSON ({exc})") from None


def read_train_config(model_dir: str | Path) -> ReasonerTrainConfig:
    p = Path(model_dir) / TRAIN_CONFIG
    data = _read_json(p, "the training config")
    try:
        return ReasonerTrainConfig.model_validate(data)
    except ValidationError as err:
        e = error_line("train_config", err)
        raise InputError(str(p), f"is not a reasoner config of schema intentguide.reasoner/1 "
                         f"({e})") from None


def model_directory(model_dir: str | Path | None) -> Path:
    """The reasoner directory to load (None: the shipped one); InputError if it is not
    there (field `reasoner` for the shipped model, `model_dir` for a given one)."""
    d = shipped_model_dir() if model_dir is None else Path(model_dir)
    if not d.is_dir():
        if model_dir is None:
            raise InputError("reasoner", f"the shipped model {str(d)!r} is missing (it is "
                             "built by `make train-reasoner`)")
        raise InputError("model_dir", f"{str(d)!r} is not a directory")
    return d


def checked_card(d: Path, required: str | None) -> Any:
    """The model card of d, after checking every file it lists against its sha256 (and
    that `required`, when given, is among them); InputError naming the file otherwise."""
    card = _read_json(d / CARD, "the model card")
    files = card.get("files") if isinstance(card, dict) else None
    if not isinstance(files, dict) or not files or (required is not None
                                                    and required not in files):
        raise InputError(str(d / CARD), "has no checksums of the weight files")
    for name, digest in files.items():
        p = d / name
        if not p.is_file():
            raise InputError(str(p), "is missing")
        if sha256_file(p) != digest:
            raise InputError(str(p), f"does not match {CARD} (sha256 differs): the weights "
                             "are corrupt or from another model")
    return card


def load_reasoner(model_dir: str | Path | None = None) -> LoadedReasoner:
    """Load and check a model directory (module docstring); default: the shipped one."""
    import torch

    _quiet()
    d = model_directory(model_dir)
    config = read_train_config(d)
    card = checked_card(d, (ADAPTER if config.lora else WEIGHTS)
                        if config.scratch or config.lora else None)
    try:
        if config.scratch:
            from .tokenizer import load_scratch_tokenizer

            tok = load_scratch_tokenizer(str(d))
        else:
            from transformers import AutoTokenizer

            tok = AutoTokenizer.from_pretrained(str(d), local_files_only=True)
    except (OSError, ValueError, TypeError) as exc:
        raise InputError(str(d / "tokenizer.json"), f"cannot be loaded ({exc})") from None
    model: Any = None
    if not config.lora:
        from safetensors import SafetensorError
        from transformers import AutoModelForCausalLM

        try:
            model = AutoModelForCausalLM.from_pretrained(
                str(d), local_files_only=True, dtype=torch.float32 if config.scratch else "auto")
        except (OSError, ValueError, RuntimeError, SafetensorError) as exc:
            raise InputError(str(d / WEIGHTS), f"cannot be loaded "
                             f"({str(exc).splitlines()[0]})") from None
    if config.scratch:
        missing = [t for t in SPECIAL_TOKENS if tok.convert_tokens_to_ids(t) in
                   (None, tok.unk_token_id) or len(tok.encode(t, add_special_tokens=False)) != 1]
        if missing:
            raise InputError(str(d / "tokenizer.json"), f"lacks the special tokens {missing}")
    if config.lora:
        from peft import PeftModel

        base, _ = load_base(config.model_copy(update={"lora": False}))
        try:
            model = PeftModel.from_pretrained(base, str(d), is_trainable=False)
        except (OSError, ValueError, RuntimeError) as exc:
            raise InputError(str(d / ADAPTER), f"cannot be loaded ({exc})") from None
    rows = model.get_input_embeddings().weight.shape[0]
    if rows < len(tok) or (config.scratch and rows != len(tok)):
        raise InputError(str(d), f"tokenizer has {len(tok)} tokens but the model's embedding "
                         f"has {rows} rows: tokenizer and weights do not belong together")
    model.eval()
    return LoadedReasoner(model, tok, config, card, d)
