"""A from-scratch byte-level BPE tokenizer for the default reasoning model.

Trained (Hugging Face `tokenizers`) on the training texts: the system and user messages,
the reasons and the JSON answers, plus the chat roles. Byte-level, so any text encodes;
the special tokens of `prompt.SPECIAL_TOKENS` are whole tokens; `<|im_end|>` is the end of
sequence and `<|pad|>` the padding. The Qwen-style chat template (`prompt.QWEN_CHAT_TEMPLATE`)
is set so that `apply_chat_template` renders prompts as for Qwen2.5.

Pre-tokenization: runs of digits, each newline and each double quote are pieces of their
own; everything else may merge across words (no GPT-2 word regex). The prompt's fixed
sentences, the same in every example, then become a few long tokens (about 100 tokens per
example instead of about 240 with the word regex: less than half the compute per step),
while
- the places where the constrained decoder switches between forced and generated text
  (after a newline, before the t_f digits) are always token boundaries, so decoding sees
  the tokenization of training;
- the reason has the same tokens in the think block (between newlines) and in the JSON
  string (between quotes), so repeating it is a copy of tokens.
"""

from __future__ import annotations

from collections.abc import Iterable
from typing import Any

from .prompt import IM_END, PAD, QWEN_CHAT_TEMPLATE, SPECIAL_TOKENS

DEFAULT_VOCAB_SIZE = 2048
SPLIT_PATTERNS: dict[bool, str] = {True: r'[0-9]+|\n|"', False: r"[0-9]+|\n"}
"""Pieces of their own in pre-tokenization, with / without double quotes split off."""
ROLES = ("system", "user", "assistant")


def train_tokenizer(texts: Iterable[str], vocab_size: int = DEFAULT_VOCAB_SIZE,
                    split_quotes: bool = True) -> Any:
    """A PreTrainedTokenizerFast trained on `texts` (see the module docstring)."""
    from tokenizers import Regex, Tokenizer, decoders, models, pre_tokenizers, trainers
    from transformers import PreTrainedTokenizerFast

    tok = Tokenizer(models.BPE())
    tok.pre_tokenizer = pre_tokenizers.Sequence([
        pre_tokenizers.Split(Regex(SPLIT_PATTERNS[split_quotes]), behavior="isolated"),
        pre_tokenizers.ByteLevel(add_prefix_space=False, use_regex=False)])
    tok.decoder = decoders.ByteLevel()
    trainer = trainers.BpeTrainer(vocab_size=vocab_size, special_tokens=list(SPECIAL_TOKENS),
                                  initial_alphabet=pre_tokenizers.ByteLevel.alphabet(),
                                  show_progress=False)
    tok.train_from_iterator(_with_roles(texts), trainer)
    fast = PreTrainedTokenizerFast(tokenizer_object=tok, pad_token=PAD, eos_token=IM_END,
                                   additional_special_tokens=[t for t in SPECIAL_TOKENS
                                                              if t not in (PAD, IM_END)])
    fast.chat_template = QWEN_CHAT_TEMPLATE
    return fast


def _with_roles(texts: Iterable[str]) -> Iterable[str]:
    yield from ROLES
    yield from texts


def load_scratch_tokenizer(path: str) -> Any:
    """A tokenizer saved by `train_tokenizer(...).save_pretrained(path)`. Loaded as
    PreTrainedTokenizerFast: AutoTokenizer would pick Qwen2Tokenizer from config.json,
    which adds an unknown token and changes the vocabulary size."""
    from transformers import PreTrainedTokenizerFast

    return PreTrainedTokenizerFast.from_pretrained(path, local_files_only=True)
