"""The torch half of the lean runtime (`lean`): Qwen2ForCausalLM's inference forward in
plain torch (RMSNorm, rotary embeddings, grouped-query attention with q/k/v biases,
SwiGLU MLP, tied embeddings), with a shared-prefix batch and tree attention. Importing
this module imports torch; `lean` and `lean_numpy` do not."""

from __future__ import annotations

from typing import Any

from .lean_output import LeanOutput, Qwen2Dims, extend_cache


def _rms_norm(x: Any, w: Any, eps: float) -> Any:
    """Qwen2RMSNorm: x / sqrt(mean(x^2) + eps) * w, in float32 (modeling_qwen2)."""
    import torch

    xf = x.float()
    return w * (xf * torch.rsqrt(xf.pow(2).mean(-1, keepdim=True) + eps)).to(x.dtype)


def _rotate_half(x: Any) -> Any:
    import torch

    h = x.shape[-1] // 2
    return torch.cat((-x[..., h:], x[..., :h]), dim=-1)


def _module_base() -> Any:
    import torch

    return torch.nn.Module


class LeanQwen2(_module_base()):  # type: ignore[misc]
    """Qwen2ForCausalLM's inference forward in plain torch (module docstring)."""

    backend = "torch"

    def __init__(self, config: dict[str, Any], state: dict[str, Any]) -> None:
        import torch

        super().__init__()
        dims = Qwen2Dims.from_config(config)
        self.hidden, self.n_layers, self.n_heads = dims.hidden, dims.n_layers, dims.n_heads
        self.n_kv, self.head_dim, self.eps = dims.n_kv, dims.head_dim, dims.eps
        theta = dims.rope_theta
        # inv_freq = theta^(-2i/d) (RoFormer, Su et al. 2021; modeling_rope_utils default)
        inv = 1.0 / theta ** (torch.arange(0, self.head_dim, 2, dtype=torch.float32)
                              / self.head_dim)
        self.register_buffer("inv_freq", inv, persistent=False)
        self.params = torch.nn.ParameterDict({
            k.replace(".", "__"): torch.nn.Parameter(v.float(), requires_grad=False)
            for k, v in state.items()})
        if "lm_head.weight" not in state and not config.get("tie_word_embeddings", False):
            raise ValueError("lm_head.weight missing and embeddings not tied")

    def _p(self, name: str) -> Any:
        return self.params[name.replace(".", "__")]

    def get_input_embeddings(self) -> Any:
        import torch

        emb = torch.nn.Embedding.from_pretrained(self._p("model.embed_tokens.weight"))
        return emb

    def forward(self, input_ids: Any, past_key_values: Any = None, use_cache: bool = True,
                position_ids: Any = None, ancestors: Any = None) -> LeanOutput:
        """Logits (B, T, V) and the new cache. Tree attention (B = 1, no cache returned):
        `position_ids` (T,) and `ancestors` = (idx (T, D) long, valid (T, D) bool), the
        indices among the T new tokens of each token's ancestors and itself, replace the
        default positions and causal mask: each token sees the cached prefix and its
        own path."""
        import torch
        import torch.nn.functional as F

        B, T = input_ids.shape
        past_len = 0 if past_key_values is None else int(past_key_values[0][0].shape[2])
        pos = (torch.arange(past_len, past_len + T, dtype=torch.float32,
                            device=input_ids.device) if position_ids is None
               else position_ids.to(torch.float32))
        freqs = torch.outer(pos, self.inv_freq)
        emb = torch.cat((freqs, freqs), dim=-1)
        cos, sin = emb.cos()[None, None], emb.sin()[None, None]
        x = F.embedding(input_ids, self._p("model.embed_tokens.weight"))
        new_past: list[tuple[Any, Any]] = []
        rep = self.n_heads // self.n_kv
        for i in range(self.n_layers):
            pre = f"model.layers.{i}."
            h = _rms_norm(x, self._p(pre + "input_layernorm.weight"), self.eps)
            q = F.linear(h, self._p(pre + "self_attn.q_proj.weight"),
                         self._p(pre + "self_attn.q_proj.bias"))
            k = F.linear(h, self._p(pre + "self_attn.k_proj.weight"),
                         self._p(pre + "self_attn.k_proj.bias"))
            v = F.linear(h, self._p(pre + "self_attn.v_proj.weight"),
                         self._p(pre + "self_attn.v_proj.bias"))
            q = q.view(B, T, self.n_heads, self.head_dim).transpose(1, 2)
            k = k.view(B, T, self.n_kv, self.head_dim).transpose(1, 2)
            v = v.view(B, T, self.n_kv, self.head_dim).transpose(1, 2)
            q = q * cos + _rotate_half(q) * sin
            k = k * cos + _rotate_half(k) * sin
            shared = past_key_values is not None and past_key_values[0][0].shape[0] != B
            if ancestors is not None:
                if past_key_values is None or B != 1 or use_cache:
                    raise ValueError("tree attention needs a cached prefix, B = 1, no cache")
                a = self._tree_attention(q, k, v, *past_key_values[i], *ancestors)
            elif shared:  # one cached prefix for the whole batch: never copied B times
                a = self._shared_prefix_attention(q, k, v, *past_key_values[i])
            else:
                k, v = extend_cache(past_key_values, i, k, v,
                                    lambda a, b: torch.cat((a, b), dim=2),
                                    new_past if use_cache else None)
                kk = k.repeat_interleave(rep, dim=1)
                vv = v.repeat_interleave(rep, dim=1)
                # causal over the new tokens, full over the cached prefix
                mask = torch.ones(T, past_len + T, dtype=torch.bool, device=x.device).tril(
                    diagonal=past_len)
                a = F.scaled_dot_product_attention(q, kk, vv, attn_mask=mask)
            a = a.transpose(1, 2).reshape(B, T, self.n_heads * self.head_dim)
            x = x + F.linear(a, self._p(pre + "self_attn.o_proj.weight"))
            h = _rms_norm(x, self._p(pre + "post_attention_layernorm.weight"), self.eps)
            g = F.linear(h, self._p(pre + "mlp.gate_proj.weight"))
            u = F.linear(h, self._p(pre + "mlp.up_proj.weight"))
            x = x + F.linear(F.silu(g) * u, self._p(pre + "mlp.down_proj.weight"))
        x = _rms_norm(x, self._p("model.norm.weight"), self.eps)
        head = ("lm_head.weight" if "lm_head__weight" in self.params
                else "model.embed_tokens.weight")
        logits = F.linear(x, self._p(head))
        if shared and use_cache:
            raise ValueError("a shared-prefix batch returns no cache (use_cache=False)")
        return LeanOutput(logits, tuple(new_past) if use_cache else None)

    def _tree_attention(self, q: Any, k: Any, v: Any, pk: Any, pv: Any, idx: Any,
                        valid: Any) -> Any:
        """Attention of T tree nodes (q, k, v: (1, heads, T, d)) over the cached prefix
        (pk, pv: (1, kv heads, P, d)) and over their own ancestors (idx, valid: (T, D)):
        one softmax over both parts (max-shifted sums), the ancestors gathered."""
        import torch

        _, _, T, d = q.shape
        H, rep = self.n_kv, self.n_heads // self.n_kv
        scale = d ** -0.5
        qg = q[0].reshape(H, rep * T, d)
        s_p = torch.bmm(qg, pk[0].transpose(1, 2)).mul_(scale).view(H, rep, T, -1)
        ka, va = k[0][:, idx], v[0][:, idx]                         # (H, T, D, d)
        s_a = torch.einsum("hrtd,htkd->hrtk", qg.view(H, rep, T, d), ka).mul_(scale)
        s_a = s_a.masked_fill(~valid, float("-inf"))
        m = torch.maximum(s_p.amax(-1, keepdim=True), s_a.amax(-1, keepdim=True))
        e_p, e_a = (s_p - m).exp(), (s_a - m).exp()
        den = e_p.sum(-1, keepdim=True) + e_a.sum(-1, keepdim=True)
        o = torch.matmul(e_p, pv[0][:, None]) + torch.einsum("hrtk,htkd->hrtd", e_a, va)
        return (o / den).reshape(1, H * rep, T, d)

    def _shared_prefix_attention(self, q: Any, k: Any, v: Any, pk: Any, pv: Any) -> Any:
        """Softmax attention of a batch of continuations (q, k, v: (B, heads, T, d)) over
        one shared cached prefix (pk, pv: (1, kv heads, P, d)) and, causally, over
        themselves: the two parts' scores share one softmax (max-shifted sums), the
        prefix part as one matrix product per KV head without copying it per row."""
        import torch

        B, _, T, d = q.shape
        H, rep = self.n_kv, self.n_heads // self.n_kv
        scale = d ** -0.5
        qg = q.reshape(B, H, rep, T, d)
        qp = qg.permute(1, 0, 2, 3, 4).reshape(H, B * rep * T, d)
        s_p = torch.bmm(qp, pk[0].transpose(1, 2)).mul_(scale)           # (H, B rep T, P)
        s_p = s_p.view(H, B, rep, T, -1).permute(1, 0, 2, 3, 4)           # (B, H, rep, T, P)
        s_t = torch.matmul(qg, k[:, :, None].transpose(-1, -2)).mul_(scale)  # (B,H,rep,T,T)
        causal = torch.ones(T, T, dtype=torch.bool, device=q.device).tril()
        s_t = s_t.masked_fill(~causal, float("-inf"))
        m = torch.maximum(s_p.amax(-1, keepdim=True), s_t.amax(-1, keepdim=True))
        e_p, e_t = (s_p - m).exp(), (s_t - m).exp()
        den = e_p.sum(-1, keepdim=True) + e_t.sum(-1, keepdim=True)
        o_p = torch.bmm(e_p.permute(1, 0, 2, 3, 4).reshape(H, B * rep * T, -1), pv[0])
        o_p = o_p.view(H, B, rep, T, d).permute(1, 0, 2, 3, 4)
        o_t = torch.matmul(e_t, v[:, :, None])
        return ((o_p + o_t) / den).reshape(B, H * rep, T, d)
