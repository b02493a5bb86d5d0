"""Greedy decoding whose answers are admissible by construction, and the unconstrained
greedy answer for comparison.

Constrained decoding, in three phases over one KV cache:
1. forced: the chat prompt and `<|think|>\\n`;
2. the reason: at most `max_reason_tokens` tokens whose text is printable ASCII without
   '"', '\\\\', '<', '>' (`style.REASON_CHARS`), so the reason is a JSON string as it
   stands; it ends when the model picks a token ending in a newline (allowed after the
   first token) or at the bound;
3. forced `<|answer|>\\n{"reasoning":"<the same reason>","tf":`, then the decision: the
   rest of the JSON line is one of the finite set of strings
   `{tf},"b_seq":[...]}\\n` over every admissible sequence for x0's domain and the
   scenario's mission and every t_f = N dt in that sequence's range. A token is allowed
   when the text so far plus its text is a prefix of one of them (a character trie of the
   set walked together with a trie of the token texts, so the check costs what matches,
   for a vocabulary of 2 k or 150 k); once one string is left the decision is complete.
   `<|end|>` closes the answer.
So every answer parses and its (b_seq, t_f) passes `heuristics.check_plan`: 100 % by
construction, whatever the weights. The model's own preference among the allowed tokens
decides everything else (greedy, deterministic).

The unconstrained answer is plain greedy decoding from the prompt until `<|end|>` (or
the end-of-sequence token, or a length bound); `unconstrained_report` parses and checks it.
"""

from __future__ import annotations

import time
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

from ...errors import InputError
from ...scenario.admissibility import check_plan
from ...scenario.context import ScenarioContext
from ...scenario.missions import SequenceSpec, admissible_sequences, tf_range_s
from ...schemas import Plan, Scenario
from .prompt import (
    END,
    PROMPT_VERSION,
    THINK,
    json_head,
    messages,
    parse_answer,
    scenario_user_message,
    tail_string,
)
from .style import REASON_CHARS

MAX_NEW_TOKENS_FREE = 200
"""Bound on an unconstrained answer's length [tokens]."""


class _Node:
    """Node of a character trie of the allowed decision strings."""

    __slots__ = ("children", "count", "leaf")

    def __init__(self) -> None:
        self.children: dict[str, _Node] = {}
        self.count = 0
        self.leaf: tuple[str, SequenceSpec, int] | None = None


def decision_trie(scenario: Scenario, domain: str, admit: Any = None) -> _Node:
    """Character trie of `{tf},"b_seq":[...]}\\n` for every admissible (sequence, N);
    `admit(spec, N)`: an intent's answer filter (`intent.limits.AnswerFilter`), the
    answers it excludes are masked."""
    ctx = ScenarioContext.of(scenario)
    period, dt = ctx.period_s, ctx.dt_s
    specs = admissible_sequences(scenario.mission, domain, period_s=period, dt_s=dt)
    if not specs:
        raise InputError("scenario.x0_roe_m", f"lies in domain {domain!r}, where no "
                         f"admissible sequence starts for mission {scenario.mission!r}")
    root = _Node()
    for spec in specs:
        lo, hi = (round(v / dt) for v in tf_range_s(spec, period, dt))
        for n in range(lo, hi + 1):
            if admit is not None and not admit(spec, n):
                continue
            s = tail_string(n * dt, spec.b_seq)
            node = root
            node.count += 1
            for ch in s:
                node = node.children.setdefault(ch, _Node())
                node.count += 1
            node.leaf = (s, spec, n)
    return root


def _unique_leaf(node: _Node) -> tuple[str, SequenceSpec, int]:
    """The one string below a node with count 1 (its remaining characters and leaf)."""
    while node.leaf is None:
        node = next(iter(node.children.values()))
    return node.leaf


class TokenTable:
    """Texts of a tokenizer's tokens, the reason-safe sets and a character trie."""

    def __init__(self, tokenizer: Any) -> None:
        self.special = set(tokenizer.all_special_ids)
        n = len(tokenizer)
        self.texts: list[str] = [
            "" if i in self.special else
            tokenizer.decode([i], clean_up_tokenization_spaces=False) for i in range(n)]
        self.reason_ok: list[int] = []
        self.reason_end: list[int] = []
        self.trie: dict[str, Any] = {"ids": [], "ch": {}}
        for i, t in enumerate(self.texts):
            if not t or "\ufffd" in t:
                continue
            body = t[:-1] if t.endswith("\n") else t
            if all(c in REASON_CHARS for c in body):
                (self.reason_end if t.endswith("\n") else self.reason_ok).append(i)
            node = self.trie
            for c in t:
                node = node["ch"].setdefault(c, {"ids": [], "ch": {}})
            node["ids"].append(i)
        self.reason_end_set = frozenset(self.reason_end)

    def allowed(self, snode: _Node) -> list[int]:
        """Tokens whose text continues a prefix at snode inside the decision trie."""
        out: list[int] = []
        stack = [(self.trie, snode)]
        while stack:
            tn, sn = stack.pop()
            for c, schild in sn.children.items():
                tchild = tn["ch"].get(c)
                if tchild is not None:
                    out.extend(tchild["ids"])
                    stack.append((tchild, schild))
        return out


@dataclass
class Decoded:
    """One answer: reason, decision, the answer text, and costs."""

    reason: str
    tf_s: float | None
    b_seq: tuple[str, ...] | None
    text: str
    new_tokens: int
    forwards: int
    latency_s: float
    constrained: bool
    problem: str | None = None
    extra: dict[str, Any] = field(default_factory=dict)

    def plan(self) -> Plan:
        if self.tf_s is None or self.b_seq is None:
            raise InputError("answer", self.problem or "has no decision")
        return Plan.model_validate({"schema": "intentguide.plan/1", "reasoning":
                                    self.reason.strip(), "tf_s": self.tf_s,
                                    "b_seq": list(self.b_seq), "source": "neural"})


@dataclass
class ReasonPrefix:
    """The state of decoding right before the decision: the decision trie, the greedy
    reason, the forced JSON head, the next-token logits and the KV cache after it."""

    root: _Node
    reason: str
    head: str
    logits: Any
    past: Any
    forwards: int
    new_tokens: int
    t0: float


class Decoder:
    """Greedy decoding of a causal LM with the reasoning prompt (module docstring)."""

    def __init__(self, model: Any, tokenizer: Any, max_reason_tokens: int = 48,
                 bf16: bool = False, prompt_version: int = PROMPT_VERSION) -> None:
        self.model = model
        self.backend: str | None = getattr(model, "backend", None)
        """The lean runtime's backend of the model ("numpy": `lean_numpy.NumpyQwen2`,
        "torch": `lean_torch.LeanQwen2`), None for a transformers model."""
        self.prompt_version = prompt_version
        self.tok = tokenizer
        self.max_reason_tokens = max_reason_tokens
        self.bf16 = bf16
        self.table = TokenTable(tokenizer)
        self._tries: dict[tuple[Any, ...], _Node] = {}
        self._allowed: dict[int, list[int]] = {}
        self.end_id = self._single_id(END)
        self._index: dict[int, Any] = {}
        self._reason_first = self.table.reason_ok
        self._reason_next = self.table.reason_ok + self.table.reason_end

    @classmethod
    def of(cls, loaded: Any) -> Decoder:
        """The decoder of a loaded model directory (`model.LoadedReasoner`): its reason
        length and the prompt layout its card records."""
        from .model import card_prompt_version

        return cls(loaded.model, loaded.tokenizer, loaded.config.max_reason_tokens,
                   prompt_version=card_prompt_version(loaded.card))

    def _single_id(self, text: str) -> int | None:
        ids = self.tok.encode(text, add_special_tokens=False)
        return ids[0] if len(ids) == 1 else None

    def _encode(self, text: str) -> list[int]:
        return list(self.tok.encode(text, add_special_tokens=False))

    def encode(self, text: str) -> list[int]:
        """Token ids of `text` without special-token additions."""
        return self._encode(text)

    def prompt_text(self, scenario: Scenario, intent: Sequence[str]) -> str:
        user = scenario_user_message(scenario, intent, self.prompt_version)
        return str(self.tok.apply_chat_template(messages(user), tokenize=False,
                                                add_generation_prompt=True))

    @property
    def numpy(self) -> bool:
        """True for a numpy model (`lean_numpy.NumpyQwen2`): no torch anywhere."""
        return self.backend == "numpy"

    @property
    def tree_attention(self) -> bool:
        """Whether the model scores a trie of token lists in one forward pass over the
        cached prefix (`ancestors`: the lean runtime's models); else a padded batch."""
        return self.backend is not None

    def _forward(self, ids: list[int], past: Any) -> tuple[Any, Any]:
        if self.numpy:
            import numpy as np

            out = self.model(input_ids=np.asarray([ids], dtype=np.int64),
                             past_key_values=past, use_cache=True)
            return out.logits[0, -1], out.past_key_values
        import torch

        dev = next(self.model.parameters()).device
        x = torch.tensor([ids], dtype=torch.long, device=dev)
        with torch.inference_mode(), torch.autocast(dev.type, dtype=torch.bfloat16,
                                                    enabled=self.bf16):
            out = self.model(input_ids=x, past_key_values=past, use_cache=True)
        return out.logits[0, -1].float(), out.past_key_values

    def _argmax(self, logits: Any, allowed: list[int] | None) -> int:
        """Greedy choice among `allowed` token ids (all when None); the index tensor of
        each allowed list is built once (the lists are cached and never change)."""
        if allowed is None:
            return int(logits.argmax())
        idx = self._index.get(id(allowed))
        if self.numpy:
            import numpy as np

            if idx is None:
                idx = self._index[id(allowed)] = np.asarray(allowed, dtype=np.int64)
            return allowed[int(logits[idx].argmax())]
        import torch

        if idx is None:
            idx = self._index[id(allowed)] = torch.tensor(allowed, dtype=torch.long,
                                                          device=logits.device)
        return allowed[int(logits.index_select(0, idx).argmax())]

    def _trie(self, scenario: Scenario, domain: str, admit: Any = None) -> _Node:
        key = (scenario.mission, domain, ScenarioContext.of(scenario).period_s, scenario.dt_s,
               None if admit is None else admit.key)
        if key not in self._tries:
            self._tries[key] = decision_trie(scenario, domain, admit)
        return self._tries[key]

    def _allowed_at(self, node: _Node) -> list[int]:
        got = self._allowed.get(id(node))
        if got is None:
            got = self._allowed[id(node)] = self.table.allowed(node)
        return got

    def reason_prefix(self, scenario: Scenario, intent: Sequence[str], admit: Any = None
                      ) -> ReasonPrefix:
        """Phases 1-2 and the forced head of phase 3 (module docstring): the greedy reason
        and the model state right before the decision's first token; `admit`: an intent's
        answer filter (`decision_trie`)."""
        from ...scenario.admissibility import x0_domain

        t0 = time.perf_counter()
        root = self._trie(scenario, x0_domain(scenario), admit)
        logits, past = self._forward(self._encode(self.prompt_text(scenario, intent)
                                                  + f"{THINK}\n"), None)
        forwards, new = 1, 0
        reason, ended = "", None
        while new < self.max_reason_tokens:
            tok = self._argmax(logits, self._reason_next if new else self._reason_first)
            new += 1
            if tok in self.table.reason_end_set:
                reason += self.table.texts[tok][:-1]
                ended = tok
                break
            reason += self.table.texts[tok]
            logits, past = self._forward([tok], past)
            forwards += 1
        head = json_head(reason)
        forced = ([ended] + self._encode(head[1:])) if ended is not None else self._encode(head)
        logits, past = self._forward(forced, past)
        return ReasonPrefix(root, reason, head, logits, past, forwards + 1, new, t0)

    def decode(self, scenario: Scenario, intent: Sequence[str],
               prefix: ReasonPrefix | None = None) -> Decoded:
        """The constrained greedy answer (module docstring); `prefix`: this scenario and
        intent's `reason_prefix`, when the caller has it already."""
        p = self.reason_prefix(scenario, intent) if prefix is None else prefix
        root, reason, head, logits, past = p.root, p.reason, p.head, p.logits, p.past
        forwards, new, t0 = p.forwards, p.new_tokens, p.t0
        node, tail = root, ""
        while node.count > 1:
            allowed = self._allowed_at(node)
            if not allowed:
                raise RuntimeError(f"no token continues the decision after {tail!r}")
            tok = self._argmax(logits, allowed)
            new += 1
            for c in self.table.texts[tok]:
                node = node.children[c]
            tail += self.table.texts[tok]
            if node.count > 1:
                logits, past = self._forward([tok], past)
                forwards += 1
        s, spec, n = _unique_leaf(node)
        text = f"{THINK}\n{reason}{head}{s}{END}"
        return Decoded(reason, n * scenario.dt_s, spec.b_seq, text, new, forwards,
                       time.perf_counter() - t0, True)

    def decode_free(self, scenario: Scenario, intent: Sequence[str],
                    max_new_tokens: int = MAX_NEW_TOKENS_FREE) -> Decoded:
        """The unconstrained greedy answer, parsed and checked. `problem` says what is
        wrong with it (None when it is well-formed, consistent and admissible);
        extra["decision_admissible"] whether its JSON parses and its (b_seq, t_f) is
        admissible even if its reasoning field differs from the think text."""
        t0 = time.perf_counter()
        logits, past = self._forward(self._encode(self.prompt_text(scenario, intent)), None)
        ids: list[int] = []
        stop = {i for i in (self.end_id, self.tok.eos_token_id) if i is not None}
        forwards = 1
        while len(ids) < max_new_tokens:
            tok = self._argmax(logits, None)
            ids.append(tok)
            if tok in stop:
                break
            if self.end_id is None and self.tok.decode(
                    ids, skip_special_tokens=False).endswith(END):
                break
            logits, past = self._forward([tok], past)
            forwards += 1
        text = self.tok.decode(ids, skip_special_tokens=False)
        out = Decoded("", None, None, text, len(ids), forwards, time.perf_counter() - t0,
                      False)
        out.extra["decision_admissible"] = False
        try:
            parsed = parse_answer(text)
        except InputError as exc:
            out.problem = f"malformed: {exc}"
            if exc.field != "answer.json.reasoning":
                return out
            parsed = parse_answer(text, same_reason=False)
        out.reason = parsed.reason
        plan = Plan.model_validate({"schema": "intentguide.plan/1", "tf_s": parsed.tf_s,
                                    "b_seq": list(parsed.b_seq), "source": "neural"})
        out.extra.update({"tf_s": parsed.tf_s, "b_seq": list(parsed.b_seq)})
        try:
            check_plan(scenario, plan)
        except InputError as exc:
            out.problem = out.problem or f"inadmissible: {exc}"
            return out
        out.extra["decision_admissible"] = True
        out.tf_s, out.b_seq = parsed.tf_s, parsed.b_seq
        return out


def check_answer(scenario: Scenario, decoded: Decoded) -> None:
    """InputError unless the decoded answer parses to an admissible plan."""
    parsed = parse_answer(decoded.text)
    check_plan(scenario, Plan.model_validate({
        "schema": "intentguide.plan/1", "tf_s": parsed.tf_s, "b_seq": list(parsed.b_seq),
        "source": "neural"}))

