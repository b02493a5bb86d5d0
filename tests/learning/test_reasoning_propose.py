"""Proposals of the neural reasoner: the admissible answer set is the constrained
decoder's, every answer is admissible, scores are log-likelihoods (tree attention = padded
batch = transformers on the whole text, token by token), rank 0 is the greedy answer and
the rest come by decreasing score."""

from __future__ import annotations

import pytest

from intentguide.learning.reasoning.propose import (
    Answer,
    admissible_answers,
    diverse_order,
    propose,
)
from intentguide.scenario.admissibility import check_plan
from intentguide.scenario.sampling import sample_scenario
from intentguide.schemas import Plan, default_scenario
from intentguide.vocab import METRICS

torch = pytest.importorskip("torch")

SCORE_TOL = 1e-3  # nats, float32 over about 20 tokens


@pytest.fixture(scope="module")
def reasoner():
    from intentguide.learning.reasoning.reasoner import NeuralReasoner

    return NeuralReasoner()


def _leaves(node):
    if node.leaf is not None:
        yield node.leaf
    for c in node.children.values():
        yield from _leaves(c)


@pytest.mark.parametrize("i", range(6))
def test_answers_are_the_decoders_set_and_admissible(i):
    from intentguide.learning.reasoning.decode import decision_trie
    from intentguide.learning.reasoning.propose import admissible_answers
    from intentguide.scenario.admissibility import x0_domain

    sc = sample_scenario(11, i)
    answers = admissible_answers(sc)
    trie = {(spec.b_seq, n) for _, spec, n in _leaves(decision_trie(sc, x0_domain(sc)))}
    assert {(a.spec.b_seq, a.n_steps) for a in answers} == trie
    assert len(answers) == len(trie)
    for a in answers[::7]:
        check_plan(sc, Plan(tf_s=a.n_steps * sc.dt_s, b_seq=list(a.spec.b_seq)))


def test_scores_are_log_likelihoods(reasoner):
    from intentguide.learning.reasoning.model import load_reasoner
    from intentguide.learning.reasoning.prompt import END, tail_string
    from intentguide.learning.reasoning.propose import (
        admissible_answers,
        score_tails_tree,
    )
    from intentguide.learning.reasoning.reasoner import NeuralReasoner

    dec = reasoner.decoder  # numpy backend
    dec_t = NeuralReasoner(runtime="lean").decoder  # torch backend
    sc, intent = default_scenario(), list(METRICS)
    pre, pre_t = dec.reason_prefix(sc, intent), dec_t.reason_prefix(sc, intent)
    assert pre.reason == pre_t.reason
    answers = admissible_answers(sc)
    tails = [dec.encode(tail_string(a.n_steps * sc.dt_s, a.spec.b_seq) + END)
             for a in answers]
    tree = score_tails_tree(dec, pre.logits, pre.past, tails)
    tree_t = score_tails_tree(dec_t, pre_t.logits, pre_t.past, tails)
    assert max(abs(a - b) for a, b in zip(tree, tree_t, strict=True)) < SCORE_TOL
    # reference: transformers' model on the whole text, no cache, for a few answers
    ref = load_reasoner()
    prefix_ids = dec.encode(dec.prompt_text(sc, intent) + "<|think|>\n" + pre.reason)
    head_ids = dec.encode(pre.head)
    for j in (len(tails) - 1,):
        ids = prefix_ids + head_ids + tails[j]
        with torch.inference_mode():
            lp = torch.log_softmax(ref.model(input_ids=torch.tensor([ids])).logits[0], -1)
        start = len(prefix_ids) + len(head_ids)
        want = sum(float(lp[start + t - 1, tok]) for t, tok in enumerate(tails[j]))
        assert abs(tree[j] - want) < SCORE_TOL


@pytest.mark.parametrize("i", [0, 1, pytest.param(2, marks=pytest.mark.slow),
                               pytest.param(3, marks=pytest.mark.slow)])
def test_rank0_is_the_greedy_answer_and_likelihood_ranks_follow_scores(reasoner, i):
    """Both intent branches (i even / odd) in the default suite; two more cases slow."""
    sc = sample_scenario(3, i)
    intent = ["safety_margin", "fuel", "observation", "time"] if i % 2 else list(METRICS)
    plan = reasoner.plan(sc, intent)
    one = reasoner.propose(sc, intent, 1).proposals
    assert len(one) == 1 and one[0].plan == plan and one[0].rank == 0
    got = propose(reasoner.decoder, sc, intent, 10**6, order="likelihood")
    ps = got.proposals
    assert len(ps) == got.answers  # K larger than the set: every answer once
    assert ps[0].plan == plan
    assert len({(tuple(p.plan.b_seq), p.plan.tf_s) for p in ps}) == len(ps)
    assert [p.rank for p in ps] == list(range(len(ps)))
    scores = [p.score for p in ps[1:]]
    assert scores == sorted(scores, reverse=True)
    for p in ps[:5]:
        check_plan(sc, p.plan)
    # a caller's own greedy answer (the reasoner evaluation's) gives the same proposals
    d = reasoner.decoder.decode(sc, intent)
    assert propose(reasoner.decoder, sc, intent, 8, greedy=d).proposals == propose(
        reasoner.decoder, sc, intent, 8).proposals


@pytest.mark.slow
def test_padded_batch_scores_equal_tree_scores():
    from intentguide.learning.reasoning.prompt import END, tail_string
    from intentguide.learning.reasoning.propose import (
        admissible_answers,
        score_tails,
        score_tails_tree,
    )
    from intentguide.learning.reasoning.reasoner import NeuralReasoner

    dec = NeuralReasoner(runtime="lean").decoder
    sc, intent = sample_scenario(8, 2), ["time", "fuel", "safety_margin", "observation"]
    pre = dec.reason_prefix(sc, intent)
    tails = [dec.encode(tail_string(a.n_steps * sc.dt_s, a.spec.b_seq) + END)
             for a in admissible_answers(sc)]
    tree = score_tails_tree(dec, pre.logits, pre.past, tails)
    batch = score_tails(dec, pre.logits, pre.past, tails)
    assert max(abs(a - b) for a, b in zip(tree, batch, strict=True)) < SCORE_TOL


def _check_diverse(answers, scores, first, k, picked):
    """Independent statement of the diverse order (propose.py, "Ranking")."""
    import math

    from intentguide.learning.reasoning.propose import SPREAD

    assert picked[0] == first and len(picked) == min(k, len(answers))
    assert len(set(picked)) == len(picked)
    seqs = list(dict.fromkeys(a.spec.b_seq for a in answers))
    covered = {answers[i].spec.b_seq for i in picked}
    assert len(covered) == min(len(seqs), k) or covered == set(seqs)
    ns = {s: [a.n_steps for a in answers if a.spec.b_seq == s] for s in seqs}
    gap = {s: max(1, math.ceil(SPREAD * (max(v) - min(v)))) for s, v in ns.items()}
    # no near-copy while an unsuppressed answer was left out
    near = [(i, j) for x, i in enumerate(picked) for j in picked[:x]
            if answers[i].spec.b_seq == answers[j].spec.b_seq
            and abs(answers[i].n_steps - answers[j].n_steps) < gap[answers[i].spec.b_seq]]
    if near:
        left = [i for i in range(len(answers)) if i not in picked]
        for i in left:
            assert any(answers[i].spec.b_seq == answers[j].spec.b_seq and
                       abs(answers[i].n_steps - answers[j].n_steps) < gap[answers[i].spec.b_seq]
                       for j in picked)


def test_diverse_order_covers_sequences_and_spreads_tf():
    import numpy as np

    rng = np.random.default_rng(4)
    for trial in range(200):
        sc = sample_scenario(5, trial % 40)
        answers = admissible_answers(sc)
        scores = list(rng.normal(size=len(answers)))
        if trial % 3 == 0:  # peaked: one sequence and t_f band far more likely
            j = int(rng.integers(len(answers)))
            scores = [-abs(a.n_steps - answers[j].n_steps) - 50.0 * (a.spec != answers[j].spec)
                      for a in answers]
        first = int(rng.integers(len(answers)))
        k = int(rng.integers(1, 12))
        picked = diverse_order(answers, scores, first, k)
        _check_diverse(answers, scores, first, k, picked)
    # a hand case: two sequences, the likelihood peaks on one t_f of the first
    specs = list(dict.fromkeys(x.spec for x in admissible_answers(sample_scenario(5, 0))))[:2]
    answers = [Answer(specs[0], n) for n in range(20, 41)] + [Answer(specs[1], 30)]
    scores = [-abs(x.n_steps - 30) if x.spec == specs[0] else -100.0 for x in answers]
    picked = diverse_order(answers, scores, 10, 4)  # first: N = 30 of specs[0]
    assert [answers[i].n_steps for i in picked[:2]] == [30, 30]   # then the other sequence
    assert {answers[i].n_steps for i in picked[2:]} == {28, 32}   # gap ceil(0.1 * 20) = 2


def test_diverse_proposals_of_the_model(reasoner):
    sc = sample_scenario(3, 1)
    intent = list(METRICS)
    got = reasoner.propose(sc, intent, 8)
    answers = admissible_answers(sc)
    index = {(a.spec.b_seq, a.n_steps): i for i, a in enumerate(answers)}
    picked = [index[(tuple(p.plan.b_seq), round(p.plan.tf_s / sc.dt_s))] for p in got.proposals]
    full = propose(reasoner.decoder, sc, intent, 10**6, order="likelihood").proposals
    score = {(tuple(p.plan.b_seq), p.plan.tf_s): p.score for p in full}
    scores = [score.get((a.spec.b_seq, a.n_steps * sc.dt_s)) or 0.0 for a in answers]
    assert picked == diverse_order(answers, scores, picked[0], 8)
    _check_diverse(answers, scores, picked[0], 8, picked)


def _masked():
    from intentguide.intent import Intent
    from intentguide.intent.limits import allowed_answers, broken_rules

    sc = default_scenario()
    wanted = Intent.from_json({"schema": "intentguide.intent/1", "priority": ["fuel"],
                               "limits": {"max_tf_s": 43200}, "terminal": {"side": "-v"}})
    admit, _ = allowed_answers(sc, wanted)
    allowed = {(a.spec.b_seq, a.n_steps) for a in admissible_answers(sc)
               if not broken_rules(wanted, a.spec, a.n_steps, sc.dt_s)}
    return sc, wanted, admit, allowed


def test_an_intents_rules_mask_the_decision_trie():
    """The constrained decoding under an intent's answer filter: the trie holds exactly
    the allowed answers."""
    from intentguide.learning.reasoning.decode import decision_trie
    from intentguide.scenario.admissibility import x0_domain

    sc, _, admit, allowed = _masked()
    trie = {(spec.b_seq, n) for _, spec, n in _leaves(decision_trie(sc, x0_domain(sc),
                                                                    admit))}
    assert trie == allowed and 0 < len(allowed) < len(admissible_answers(sc))


@pytest.mark.slow
def test_an_intents_rules_mask_the_proposals(reasoner):
    """The greedy answer and every proposal of the model keep the intent's rules."""
    sc, wanted, admit, allowed = _masked()
    got = reasoner.propose(sc, wanted.order, 4, admit=admit)
    assert got.answers == len(allowed)
    for p in got.proposals:
        assert (tuple(p.plan.b_seq), round(p.plan.tf_s / sc.dt_s)) in allowed
