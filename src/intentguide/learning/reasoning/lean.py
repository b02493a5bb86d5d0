"""A lean inference runtime for the shipped from-scratch reasoner: the Qwen2 forward pass
in plain torch and the tokenizer on Hugging Face `tokenizers` alone, so that a `plan` run
imports neither `transformers` (about 3.8 s of a 6.7 s run) nor its model classes.

- `lean_torch.LeanQwen2` (and `lean_numpy.NumpyQwen2`, the same in numpy, no torch):
  the decoder-only Qwen2 of transformers' `modeling_qwen2` for inference
  (RMSNorm, rotary embeddings, grouped-query attention with q/k/v biases, SwiGLU MLP, tied
  embeddings), loading the same model.safetensors + config.json; called like the
  transformers model (`model(input_ids=..., past_key_values=..., use_cache=True)` ->
  `.logits`, `.past_key_values`), with the KV cache a tuple of (k, v) per layer. Tested to
  give the logits of transformers' Qwen2ForCausalLM within float tolerance
  (tests/learning/test_lean_runtime.py). Batched calls with right padding need no mask:
  a causal mask keeps every real token from seeing the padding after it.
- `LeanTokenizer`: tokenizer.json through `tokenizers.Tokenizer`, the chat template
  through jinja2 (or, when it is exactly `prompt.QWEN_CHAT_TEMPLATE`, the shipped
  model's, through `render_chatml`, the same text without jinja2's import: 0.07 s of every
  plan), the special-token bookkeeping of `PreTrainedTokenizerFast` that the decoder and
  the loader use.
- `load_lean_reasoner(dir)`: the checks of `model.load_reasoner` (config, card, sha256 of
  the weights, special tokens, vocabulary size) for a from-scratch model directory.

Only from-scratch (`scratch`, non-LoRA) models run here; a pretrained base or a LoRA
adapter loads through transformers (`model.load_reasoner`).
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

from ...errors import InputError
from .lean_output import LeanOutput  # noqa: F401  (re-exported)
from .model import (
    WEIGHTS,
    LoadedReasoner,
    checked_card,
    model_directory,
    read_train_config,
)
from .prompt import QWEN_CHAT_TEMPLATE, SPECIAL_TOKENS

CHAT_TEMPLATE_FILE = "chat_template.jinja"


def render_chatml(messages: list[dict[str, str]], add_generation_prompt: bool = False
                  ) -> str:
    """What jinja2 renders from `prompt.QWEN_CHAT_TEMPLATE`: each message as
    <|im_start|>role\ncontent<|im_end|>\n, then <|im_start|>assistant\n when asked
    (tested against jinja2)."""
    text = "".join(f"<|im_start|>{m['role']}\n{m['content']}<|im_end|>\n" for m in messages)
    return text + "<|im_start|>assistant\n" if add_generation_prompt else text


class LeanTokenizer:
    """The subset of PreTrainedTokenizerFast used by decoding, on `tokenizers` alone."""

    def __init__(self, model_dir: str | Path) -> None:
        from tokenizers import Tokenizer

        d = Path(model_dir)
        self._tok = Tokenizer.from_file(str(d / "tokenizer.json"))
        cfg = json.loads((d / "tokenizer_config.json").read_text())
        tmpl = cfg.get("chat_template")
        if tmpl is None and (d / CHAT_TEMPLATE_FILE).is_file():
            tmpl = (d / CHAT_TEMPLATE_FILE).read_text()
        if tmpl is None:
            raise ValueError("no chat template (chat_template.jinja or tokenizer_config)")
        self.chat_template = tmpl
        self._template: Any = None   # a jinja2 Template, unless the template is ChatML's
        if tmpl != QWEN_CHAT_TEMPLATE:
            import jinja2

            self._template = jinja2.Environment(trim_blocks=True, lstrip_blocks=True
                                                ).from_string(tmpl)
        added = self._tok.get_added_tokens_decoder()
        self.all_special_ids = sorted(i for i, t in added.items() if t.special)
        self.pad_token = cfg.get("pad_token")
        self.eos_token = cfg.get("eos_token")
        self.unk_token_id = None
        self.pad_token_id = self.convert_tokens_to_ids(self.pad_token)
        self.eos_token_id = self.convert_tokens_to_ids(self.eos_token)

    def __len__(self) -> int:
        return int(self._tok.get_vocab_size(with_added_tokens=True))

    def convert_tokens_to_ids(self, token: str | None) -> int | None:
        return None if token is None else self._tok.token_to_id(token)

    def encode(self, text: str, add_special_tokens: bool = False) -> list[int]:
        return list(self._tok.encode(text, add_special_tokens=add_special_tokens).ids)

    def decode(self, ids: list[int], clean_up_tokenization_spaces: bool = False,
               skip_special_tokens: bool = False) -> str:
        del clean_up_tokenization_spaces
        return str(self._tok.decode(list(ids), skip_special_tokens=skip_special_tokens))

    def apply_chat_template(self, messages: list[dict[str, str]], tokenize: bool = False,
                            add_generation_prompt: bool = False) -> Any:
        if self._template is None:
            text = render_chatml(messages, add_generation_prompt)
        else:
            text = self._template.render(messages=messages,
                                         add_generation_prompt=add_generation_prompt)
        return self.encode(text) if tokenize else text


BACKENDS = ("numpy", "torch")


def load_lean_reasoner(model_dir: str | Path | None = None, backend: str = "torch"
                       ) -> LoadedReasoner:
    """A from-scratch reasoner directory on the lean runtime (`backend` numpy:
    `lean_numpy.NumpyQwen2`, torch: `lean_torch.LeanQwen2`), with the checks of
    `model.load_reasoner` (one InputError line naming the problem)."""
    if backend not in BACKENDS:
        raise ValueError(f"unknown backend {backend!r}")
    d = model_directory(model_dir)
    config = read_train_config(d)
    if not config.scratch or config.lora:
        raise InputError(str(d), "the lean runtime runs from-scratch models only; load a "
                         "pretrained or LoRA reasoner with runtime 'transformers'")
    card = checked_card(d, WEIGHTS)
    try:
        tok = LeanTokenizer(d)
    except (OSError, ValueError, TypeError) as exc:
        raise InputError(str(d / "tokenizer.json"), f"cannot be loaded ({exc})") from None
    from safetensors import SafetensorError

    try:
        cfg = json.loads((d / "config.json").read_text())
        if backend == "numpy":
            from .lean_numpy import NumpyQwen2, read_safetensors

            model: Any = NumpyQwen2(cfg, read_safetensors(d / WEIGHTS))
        else:
            from safetensors.torch import load_file

            from .lean_torch import LeanQwen2

            model = LeanQwen2(cfg, load_file(str(d / WEIGHTS)))
    except (OSError, ValueError, KeyError, RuntimeError, SafetensorError) as exc:
        raise InputError(str(d / WEIGHTS), f"cannot be loaded "
                         f"({str(exc).splitlines()[0]})") from None
    missing = [t for t in SPECIAL_TOKENS if tok.convert_tokens_to_ids(t) is None
               or len(tok.encode(t, add_special_tokens=False)) != 1]
    if missing:
        raise InputError(str(d / "tokenizer.json"), f"lacks the special tokens {missing}")
    rows = model.get_input_embeddings().weight.shape[0]
    if rows != len(tok):
        raise InputError(str(d), f"tokenizer has {len(tok)} tokens but the model's embedding "
                         f"has {rows} rows: tokenizer and weights do not belong together")
    model.eval()
    return LoadedReasoner(model, tok, config, card, d)
