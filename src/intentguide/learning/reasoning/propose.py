"""Ranked proposals of the neural reasoner: every admissible answer scored by the model.

The admissible answers of a scenario are every admissible behaviour sequence from x0's
domain for its mission (`missions.admissible_sequences`) times every t_f = N dt with N in
that sequence's range [sum of the phase-window minima, min(sum of maxima, N_MAX)]: the
t_f grid is the scenario's own dt grid, the finest a plan can express (tf_s = N dt), and
exactly the set the constrained decoder chooses from (`decode.decision_trie`).

Scoring: the greedy reason is decoded once (`Decoder.reason_prefix`); under that prompt,
reason and forced JSON head, each answer's decision tokens (`tail_string` + `<|end|>`,
encoded on their own as the decoder forces them) get their log-likelihood
sum_j log p(token_j | prefix, tokens_<j), all answers in ONE forward pass over a
right-padded batch that shares the prefix's KV cache (a causal mask keeps the padding
invisible to real tokens).

Ranking: rank 0 is the constrained greedy answer (`Decoder.decode`), so K = 1 is exactly
the paper's single answer (and nothing is scored: its score is None). Ranks 1.. cover the
admissible set before they refine it (measured: the plain likelihood order proposed one
sequence and near-copies of the greedy t_f, docs/RESULTS.md), in `diverse_order`:
1. coverage: for each admissible sequence without a proposal yet, its most likely
   answer (sequences by decreasing best score);
2. spread: the rest by decreasing log-likelihood, skipping an answer within `gap` steps
   of a proposal of the same sequence, gap = ceil(SPREAD * (N range of the sequence)),
   SPREAD half the spacing of the label grid (`scenario.admissibility.TF_GRID`), so neighbouring
   grid points may both be proposed but near-copies may not;
3. fill: if fewer than K remain after that, the skipped ones by likelihood.
Ties by enumeration order. `order="likelihood"` keeps the plain likelihood order (for
comparison). Every proposal carries its score and the model's reason as its rationale.

Backends: the numpy model (`lean_numpy`) and the plain-torch one (`lean_torch`) score
with tree attention (`score_tails_tree`, `Decoder.tree_attention`); a transformers model
with the padded batch (`score_tails`). The proposals are the decision stage's
(`decision.propose.Proposal`, `Proposals`).
"""

from __future__ import annotations

import copy
import math
import time
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from ...decision.propose import OnFirst, Proposal, Proposals
from ...intent.limits import Admit
from ...scenario.admissibility import TF_GRID
from ...scenario.context import ScenarioContext
from ...scenario.missions import SequenceSpec, tf_range_s
from ...schemas import Plan, Scenario
from .decode import Decoder
from .prompt import END, tail_string


@dataclass(frozen=True)
class Answer:
    """One admissible (sequence, N) of a scenario."""

    spec: SequenceSpec
    n_steps: int


def admissible_answers(scenario: Scenario) -> list[Answer]:
    """Every admissible (b_seq, N) of the scenario (module docstring), in Table-3 order
    then increasing N; InputError when x0 lies in no domain or no sequence starts there."""
    from ...scenario.admissibility import start_sequences

    domain, _ = start_sequences(scenario)  # InputError naming the real cause if none
    ctx = ScenarioContext.of(scenario)
    period, dt = ctx.period_s, ctx.dt_s
    out: list[Answer] = []
    for spec in _specs(scenario, domain):
        lo, hi = (round(v / dt) for v in tf_range_s(spec, period, dt))
        out.extend(Answer(spec, n) for n in range(lo, hi + 1))
    return out


def _specs(scenario: Scenario, domain: str) -> list[SequenceSpec]:
    return ScenarioContext.of(scenario).sequences(domain)


def _expand_past(past: Any, batch: int) -> Any:
    """The prefix KV cache for a batch: the lean runtime's tuple of (k, v) broadcasts by
    itself; a transformers Cache is copied and repeated."""
    if isinstance(past, tuple):
        return past
    past = copy.deepcopy(past)
    past.batch_repeat_interleave(batch)
    return past


def score_tails(decoder: Decoder, logits: Any, past: Any, tails: Sequence[list[int]]
                ) -> list[float]:
    """log p(tail | prefix) of each token list, one batched forward pass (module
    docstring). `logits`: next-token logits after the prefix; `past`: its KV cache."""
    import torch

    if not tails:
        return []
    width = max(len(t) for t in tails)
    pad = decoder.tok.pad_token_id if decoder.tok.pad_token_id is not None else 0
    ids = torch.full((len(tails), width), int(pad), dtype=torch.long)
    real = torch.zeros((len(tails), width), dtype=torch.bool)
    for i, t in enumerate(tails):
        ids[i, :len(t)] = torch.tensor(t, dtype=torch.long)
        real[i, :len(t)] = True
    dev = next(decoder.model.parameters()).device
    with torch.inference_mode():
        out = decoder.model(input_ids=ids.to(dev), past_key_values=_expand_past(past, len(tails)),
                            use_cache=False)
        step = out.logits.float()                                # (B, W, V)
        first = logits.float().expand(len(tails), 1, -1)          # predicts token 0
        pred = torch.cat((first, step[:, :-1]), dim=1)            # predicts tokens 0..W-1
        lp = torch.log_softmax(pred, dim=-1).gather(2, ids.to(dev)[..., None])[..., 0]
        total = (lp * real.to(dev)).sum(dim=1)
    return [float(v) for v in total.cpu()]


def score_tails_tree(decoder: Decoder, logits: Any, past: Any, tails: Sequence[list[int]]
                     ) -> list[float]:
    """The same log-likelihoods as `score_tails` with tree attention (lean runtime): the
    token lists are merged into a trie, each trie node is one token of ONE forward pass
    that sees the cached prefix and its ancestors (position = prefix length + depth), so
    a token shared by many answers (the t_f digits and the JSON key after them, a common
    first behaviour) is computed once."""
    if not tails:
        return []
    node_of: dict[tuple[int, int], int] = {}   # (parent node or -1, token) -> node
    parent: list[int] = []
    token: list[int] = []
    depth: list[int] = []
    paths: list[list[int]] = []
    for t in tails:
        cur, path = -1, []
        for tok in t:
            nxt = node_of.get((cur, tok))
            if nxt is None:
                nxt = node_of[(cur, tok)] = len(token)
                parent.append(cur)
                token.append(tok)
                depth.append(0 if cur < 0 else depth[cur] + 1)
            path.append(nxt)
            cur = nxt
        paths.append(path)
    m = len(token)
    P = int(past[0][0].shape[2])
    width = max(depth) + 1
    idx_np = np.zeros((m, width), dtype=np.int64)
    valid_np = np.zeros((m, width), dtype=bool)
    for j in range(m):  # a node's row: its parent's row (nodes follow parents), then itself
        if parent[j] >= 0:
            idx_np[j], valid_np[j] = idx_np[parent[j]], valid_np[parent[j]]
        idx_np[j, depth[j]], valid_np[j, depth[j]] = j, True
    if decoder.numpy:
        from .lean_numpy import log_softmax

        out = decoder.model(input_ids=np.asarray([token], dtype=np.int64),
                            past_key_values=past, use_cache=False,
                            position_ids=P + np.asarray(depth), ancestors=(idx_np, valid_np))
        node_lp: Any = log_softmax(out.logits[0])
        first_lp: Any = log_softmax(np.asarray(logits, dtype=np.float32))
        par_np, tok_np = np.asarray(parent), np.asarray(token)
        roots: Any = par_np < 0
        lp_np = np.empty(m, dtype=np.float64)
        lp_np[roots] = first_lp[tok_np[roots]]
        lp_np[~roots] = node_lp[par_np[~roots], tok_np[~roots]]
        return [float(lp_np[p].sum()) for p in paths]
    import torch

    idx, valid = torch.from_numpy(idx_np), torch.from_numpy(valid_np)
    par = torch.tensor(parent)
    ids = torch.tensor([token], dtype=torch.long)
    pos = P + torch.tensor(depth)
    with torch.inference_mode():
        out = decoder.model(input_ids=ids, past_key_values=past, use_cache=False,
                            position_ids=pos, ancestors=(idx, valid))
        node_lp = torch.log_softmax(out.logits[0].float(), dim=-1)     # (m, V): next token
        first_lp = torch.log_softmax(logits.float(), dim=-1)           # after the prefix
        tok_t = torch.tensor(token)
        roots = par < 0
        lp = torch.empty(m)
        lp[roots] = first_lp[tok_t[roots]]
        lp[~roots] = node_lp[par[~roots], tok_t[~roots]]
    return [float(lp[p].sum()) for p in paths]


SPREAD = 0.5 / (TF_GRID - 1)
"""Suppression gap of the spread step as a fraction of a sequence's N range."""
ORDERS = ("diverse", "likelihood")


def diverse_order(answers: Sequence[Answer], scores: Sequence[float], first: int, k: int,
                  spread: float = SPREAD) -> list[int]:
    """Indices of the k proposals, `first` (the greedy answer) at rank 0 (module docstring,
    "Ranking")."""
    by_score = sorted(range(len(answers)), key=lambda i: (-scores[i], i))
    span: dict[tuple[str, ...], tuple[int, int]] = {}
    for a in answers:
        lo, hi = span.get(a.spec.b_seq, (a.n_steps, a.n_steps))
        span[a.spec.b_seq] = (min(lo, a.n_steps), max(hi, a.n_steps))
    gap = {s: max(1, math.ceil(spread * (hi - lo))) for s, (lo, hi) in span.items()}
    out = [first]
    covered = {answers[first].spec.b_seq}
    for i in by_score:  # 1. coverage: each sequence's most likely answer
        if len(out) >= k:
            return out
        if answers[i].spec.b_seq not in covered:
            covered.add(answers[i].spec.b_seq)
            out.append(i)
    skipped: list[int] = []
    for i in by_score:  # 2. spread
        if len(out) >= k:
            return out
        if i in out:
            continue
        a = answers[i]
        if any(answers[j].spec.b_seq == a.spec.b_seq
               and abs(answers[j].n_steps - a.n_steps) < gap[a.spec.b_seq] for j in out):
            skipped.append(i)
        else:
            out.append(i)
    return (out + skipped)[:k]  # 3. fill


def likelihood_order(scores: Sequence[float], first: int, k: int) -> list[int]:
    """Indices of the k proposals in the plain likelihood order: `first` (the greedy
    answer) at rank 0, then by decreasing score, ties by enumeration order."""
    rest = sorted((i for i in range(len(scores)) if i != first), key=lambda i: (-scores[i], i))
    return [first, *rest][:k]


def propose(decoder: Decoder, scenario: Scenario, intent: Sequence[str], k: int,
            order: str = "diverse", greedy: Any = None,
            on_first: OnFirst | None = None, admit: Admit | None = None) -> Proposals:
    """The top k answers (module docstring); k >= 1. `greedy`: the decoder's constrained
    greedy answer for this scenario and intent when the caller already has it (it is not
    decoded again; the evaluation of the reasoner passes its own). `on_first(plan)` is
    called with the rank-0 plan (the greedy answer, always proposal 0) as soon as it is
    decoded, before the other answers are scored, so that a caller can start evaluating
    it meanwhile (`decision.stage.decide`); the result does not depend on it.
    `admit(spec, N)`: an intent's answer filter (`intent.limits.AnswerFilter`): only the
    answers it allows are decoded (the constrained decoder's trie masks the others) and
    scored."""
    if k < 1:
        raise ValueError("k must be >= 1")
    if order not in ORDERS:
        raise ValueError(f"order must be one of {ORDERS}")
    answers = admissible_answers(scenario)
    if admit is not None:
        answers = [a for a in answers if admit(a.spec, a.n_steps)]
    dt = scenario.dt_s
    t0 = time.perf_counter()
    pre = (decoder.reason_prefix(scenario, list(intent)) if admit is None
           else decoder.reason_prefix(scenario, list(intent), admit=admit))
    if greedy is None:  # the greedy answer first: it is proposal 0 whatever the scores
        greedy = decoder.decode(scenario, list(intent), prefix=pre)
    key0 = (tuple(greedy.b_seq or ()), round((greedy.tf_s or 0.0) / dt))
    i0 = next(i for i, a in enumerate(answers) if (a.spec.b_seq, a.n_steps) == key0)
    reason = greedy.reason.strip()
    if on_first is not None:
        on_first(_plan(answers[i0], dt, reason))
    t1 = time.perf_counter()
    scores: list[float | None] = [None] * len(answers)
    if k > 1:  # K = 1 is the greedy answer alone: nothing to rank
        tails = [decoder.encode(tail_string(a.n_steps * dt, a.spec.b_seq) + END)
                 for a in answers]
        score = score_tails_tree if decoder.tree_attention else score_tails
        scores = list(score(decoder, pre.logits, pre.past, tails))
    t2 = time.perf_counter()
    t_dec, t_score = t1 - t0, t2 - t1
    sc = [s or 0.0 for s in scores]
    if order == "diverse":
        picked = diverse_order(answers, sc, i0, k)
    else:
        picked = likelihood_order(sc, i0, k)
    out = [Proposal(_plan(answers[i], dt, reason), r, scores[i]) for r, i in enumerate(picked)]
    return Proposals(out, len(answers), t_dec, t_score)


def _plan(a: Answer, dt_s: float, reason: str) -> Plan:
    return Plan.model_validate({"schema": "intentguide.plan/1", "reasoning": reason,
                                "tf_s": a.n_steps * dt_s, "b_seq": list(a.spec.b_seq),
                                "source": "neural"})
