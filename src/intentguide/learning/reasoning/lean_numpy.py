"""The shipped reasoner's Qwen2 forward in numpy: the `lean.LeanQwen2` computation without
torch, so a `plan` run imports neither torch nor transformers (torch's import alone is
about 1.1 s of the CLI's wall time; docs/BENCHMARKS.md, "Decision latency").

`NumpyQwen2` takes and returns numpy arrays (`model(input_ids=(B, T) int array,
past_key_values=..., use_cache=...)` -> `.logits` (B, T, V) float32, `.past_key_values`
a tuple of (k, v) per layer), with the shared-prefix batch and the tree attention of
`LeanQwen2` (same arguments). `backend = "numpy"` tells the decoder and the scorer to use
numpy ops (`LeanQwen2.backend` is "torch"). Tested to give the logits of transformers'
Qwen2ForCausalLM within float32 tolerance (tests/learning/test_reasoning_lean.py).

`read_safetensors` reads F32 / BF16 tensors as float32 arrays (numpy has no bfloat16: a
bf16 value is the upper 16 bits of the float32 with the same bits).
"""

from __future__ import annotations

import json
import struct
from pathlib import Path
from typing import Any

import numpy as np

from .lean_output import LeanOutput, Qwen2Dims, extend_cache

_DTYPES = {"F32": np.float32, "BF16": np.uint16, "F16": np.float16}


def read_safetensors(path: str | Path) -> dict[str, np.ndarray]:
    """Tensors of a safetensors file (8-byte little-endian header size, JSON header,
    payload; huggingface/safetensors format) as float32 numpy arrays; ValueError on a
    malformed file or an unsupported dtype."""
    data = Path(path).read_bytes()
    if len(data) < 8:
        raise ValueError("file too short for a safetensors header")
    (n,) = struct.unpack("<Q", data[:8])
    if n > len(data) - 8:
        raise ValueError("header size beyond the end of the file")
    header = json.loads(data[8:8 + n])
    body = memoryview(data)[8 + n:]
    out: dict[str, np.ndarray] = {}
    for name, info in header.items():
        if name == "__metadata__":
            continue
        dt = _DTYPES.get(info["dtype"])
        if dt is None:
            raise ValueError(f"tensor {name!r}: unsupported dtype {info['dtype']}")
        a, b = info["data_offsets"]
        if not 0 <= a <= b <= len(body):
            raise ValueError(f"tensor {name!r}: data offsets beyond the payload")
        arr = np.frombuffer(body[a:b], dtype=dt)
        if info["dtype"] == "BF16":
            arr = (arr.astype(np.uint32) << 16).view(np.float32)
        arr = arr.astype(np.float32).reshape(info["shape"])
        out[name] = arr
    return out


def _rms_norm(x: np.ndarray, w: np.ndarray, eps: float) -> np.ndarray:
    """Qwen2RMSNorm: x / sqrt(mean(x^2) + eps) * w (modeling_qwen2)."""
    return w * (x / np.sqrt(np.mean(x * x, axis=-1, keepdims=True) + eps))


def _cat_tokens(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """a then b along the token axis of (batch, heads, tokens, dim) arrays."""
    return np.concatenate((a, b), axis=2)


def _rotate_half(x: np.ndarray) -> np.ndarray:
    h = x.shape[-1] // 2
    return np.concatenate((-x[..., h:], x[..., :h]), axis=-1)


def _softmax_parts(*scores: np.ndarray) -> list[np.ndarray]:
    """Weights of one softmax over the concatenation of `scores` (last axis), per part."""
    m = np.max([s.max(axis=-1, keepdims=True) for s in scores], axis=0)
    es = [np.exp(s - m) for s in scores]
    den = sum(e.sum(axis=-1, keepdims=True) for e in es)
    return [e / den for e in es]


def _silu(x: np.ndarray) -> np.ndarray:
    return x / (1.0 + np.exp(-x))


class _Emb:
    def __init__(self, w: np.ndarray) -> None:
        self.weight = w


class NumpyQwen2:
    """Qwen2ForCausalLM's inference forward in numpy (module docstring)."""

    backend = "numpy"

    def __init__(self, config: dict[str, Any], state: dict[str, np.ndarray]) -> None:
        dims = Qwen2Dims.from_config(config)
        self.hidden, self.n_layers, self.n_heads = dims.hidden, dims.n_layers, dims.n_heads
        self.n_kv, self.head_dim, self.eps = dims.n_kv, dims.head_dim, dims.eps
        theta = dims.rope_theta
        # inv_freq = theta^(-2i/d) (RoFormer, Su et al. 2021; modeling_rope_utils default)
        self.inv_freq = (1.0 / theta ** (np.arange(0, self.head_dim, 2, dtype=np.float32)
                                         / self.head_dim)).astype(np.float32)
        self.w = {k: np.ascontiguousarray(v, dtype=np.float32) for k, v in state.items()}
        self.wt = {k: np.ascontiguousarray(v.T) for k, v in self.w.items() if v.ndim == 2}
        tied = config.get("tie_word_embeddings", False)
        if "lm_head.weight" not in self.w and not tied:
            raise ValueError("lm_head.weight missing and embeddings not tied")
        self.head = "model.embed_tokens.weight" if tied else "lm_head.weight"
        if "model.embed_tokens.weight" not in self.w:
            raise KeyError("model.embed_tokens.weight")

    def get_input_embeddings(self) -> _Emb:
        return _Emb(self.w["model.embed_tokens.weight"])

    def eval(self) -> NumpyQwen2:
        return self

    def _lin(self, x: np.ndarray, name: str, bias: bool = False) -> np.ndarray:
        y = x @ self.wt[name + ".weight"]
        return y + self.w[name + ".bias"] if bias else y

    def __call__(self, input_ids: Any, past_key_values: Any = None, use_cache: bool = True,
                 position_ids: Any = None, ancestors: Any = None) -> LeanOutput:
        """As `lean.LeanQwen2.forward`, on numpy arrays."""
        ids = np.asarray(input_ids)
        B, T = ids.shape
        past_len = 0 if past_key_values is None else int(past_key_values[0][0].shape[2])
        pos = (np.arange(past_len, past_len + T, dtype=np.float32) if position_ids is None
               else np.asarray(position_ids, dtype=np.float32))
        freqs = np.outer(pos, self.inv_freq)
        emb = np.concatenate((freqs, freqs), axis=-1)
        cos, sin = np.cos(emb)[None, None], np.sin(emb)[None, None]
        x = self.w["model.embed_tokens.weight"][ids]
        H, Hk, d = self.n_heads, self.n_kv, self.head_dim
        rep = H // Hk
        shared = past_key_values is not None and past_key_values[0][0].shape[0] != B
        if ancestors is not None and (past_key_values is None or B != 1 or use_cache):
            raise ValueError("tree attention needs a cached prefix, B = 1, no cache")
        if shared and use_cache:
            raise ValueError("a shared-prefix batch returns no cache (use_cache=False)")
        new_past: list[tuple[Any, Any]] = []
        scale = np.float32(d ** -0.5)
        for i in range(self.n_layers):
            pre = f"model.layers.{i}."
            h = _rms_norm(x, self.w[pre + "input_layernorm.weight"], self.eps)
            q = self._lin(h, pre + "self_attn.q_proj", True).reshape(B, T, H, d)
            k = self._lin(h, pre + "self_attn.k_proj", True).reshape(B, T, Hk, d)
            v = self._lin(h, pre + "self_attn.v_proj", True).reshape(B, T, Hk, d)
            q, k, v = q.transpose(0, 2, 1, 3), k.transpose(0, 2, 1, 3), v.transpose(0, 2, 1, 3)
            q = q * cos + _rotate_half(q) * sin
            k = k * cos + _rotate_half(k) * sin
            qg = q.reshape(B, Hk, rep, T, d)
            if ancestors is not None or shared:
                pk, pv = past_key_values[i]
                if ancestors is not None:  # batched matmuls (BLAS), not einsum's loops
                    idx, valid = ancestors
                    ka, va = k[0][:, idx], v[0][:, idx]                  # (Hk, T, D, d)
                    qt = qg[0].transpose(0, 2, 1, 3)                     # (Hk, T, rep, d)
                    s_p = (np.matmul(qg[0], pk[0].transpose(0, 2, 1)[:, None])
                           * scale)[None]                                # (1, Hk, rep, T, P)
                    s_a = np.matmul(qt, ka.transpose(0, 1, 3, 2)).transpose(0, 2, 1, 3) * scale
                    s_a = np.where(valid, s_a, -np.inf)[None]
                    w_p, w_a = _softmax_parts(s_p, s_a)
                    o = (np.matmul(w_p[0], pv[0][:, None])
                         + np.matmul(w_a[0].transpose(0, 2, 1, 3), va).transpose(0, 2, 1, 3)
                         )[None]
                else:
                    s_p = np.einsum("bhrtd,hpd->bhrtp", qg, pk[0]) * scale
                    s_t = np.einsum("bhrtd,bhsd->bhrts", qg, k) * scale
                    s_t = np.where(np.tril(np.ones((T, T), bool)), s_t, -np.inf)
                    w_p, w_t = _softmax_parts(s_p, s_t)
                    o = (np.einsum("bhrtp,hpd->bhrtd", w_p, pv[0])
                         + np.einsum("bhrts,bhsd->bhrtd", w_t, v))
            else:
                k, v = extend_cache(past_key_values, i, k, v, _cat_tokens,
                                    new_past if use_cache else None)
                s = np.einsum("bhrtd,bhsd->bhrts", qg, k) * scale
                mask = np.tril(np.ones((T, past_len + T), bool), k=past_len)
                (w,) = _softmax_parts(np.where(mask, s, -np.inf))
                o = np.einsum("bhrts,bhsd->bhrtd", w, v)
            a = o.reshape(B, H, T, d).transpose(0, 2, 1, 3).reshape(B, T, H * d)
            x = x + self._lin(a, pre + "self_attn.o_proj")
            h = _rms_norm(x, self.w[pre + "post_attention_layernorm.weight"], self.eps)
            g = self._lin(h, pre + "mlp.gate_proj")
            u = self._lin(h, pre + "mlp.up_proj")
            x = x + self._lin(_silu(g) * u, pre + "mlp.down_proj")
        x = _rms_norm(x, self.w["model.norm.weight"], self.eps)
        logits = x @ self.wt[self.head]
        return LeanOutput(logits.astype(np.float32, copy=False),
                          tuple(new_past) if use_cache and not shared else None)


def log_softmax(x: np.ndarray) -> np.ndarray:
    m = x.max(axis=-1, keepdims=True)
    return x - m - np.log(np.exp(x - m).sum(axis=-1, keepdims=True))
