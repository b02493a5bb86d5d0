"""What the two lean runtimes (`lean_numpy`, `lean_torch`) share: the output of one forward
pass (the logits and the key/value cache, shaped as transformers' CausalLMOutputWithPast
fields), the dimensions read from a Qwen2 config.json, with the features they refuse, and
the key/value cache step of a layer."""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any


def extend_cache(past: Sequence[tuple[Any, Any]] | None, layer: int, k: Any, v: Any,
                 cat: Callable[[Any, Any], Any], new_past: list[tuple[Any, Any]] | None
                 ) -> tuple[Any, Any]:
    """Layer `layer`'s keys and values (batch, heads, tokens, dim) with the cached
    prefix's joined before them (`cat` joins along the token axis, numpy's or torch's),
    and appended to new_past when a cache is being built (None: no cache)."""
    if past is not None:
        pk, pv = past[layer]
        k, v = cat(pk, k), cat(pv, v)
    if new_past is not None:
        new_past.append((k, v))
    return k, v


@dataclass
class LeanOutput:
    logits: Any
    past_key_values: Any


@dataclass(frozen=True)
class Qwen2Dims:
    """The sizes of a Qwen2 config (`from_config`: ValueError for a feature the lean
    runtimes do not implement)."""

    hidden: int
    n_layers: int
    n_heads: int
    n_kv: int
    head_dim: int
    eps: float
    rope_theta: float

    @classmethod
    def from_config(cls, config: dict[str, Any]) -> Qwen2Dims:
        hidden, heads = int(config["hidden_size"]), int(config["num_attention_heads"])
        rope = config.get("rope_parameters") or {}
        if rope.get("rope_type", "default") != "default":
            raise ValueError(f"rope_type {rope.get('rope_type')!r} is not supported")
        if config.get("hidden_act", "silu") != "silu":
            raise ValueError(f"hidden_act {config.get('hidden_act')!r} is not supported")
        if config.get("use_sliding_window"):
            raise ValueError("sliding-window attention is not supported")
        return cls(hidden, int(config["num_hidden_layers"]), heads,
                   int(config["num_key_value_heads"]),
                   int(config.get("head_dim") or hidden // heads),
                   float(config["rms_norm_eps"]),
                   float(rope.get("rope_theta", config.get("rope_theta", 10000.0))))
