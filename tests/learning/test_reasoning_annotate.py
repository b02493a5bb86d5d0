"""Rule annotator on hand-made candidate tables (ties within tolerance, failed candidates,
all 24 intent orders) and the style rules / metric extraction of its reasons."""

from __future__ import annotations

import itertools
import re

import numpy as np
import pytest

from intentguide.learning.reasoning.annotate import (
    BASE_FRAMES,
    ENDINGS,
    GERUND_FRAMES,
    PHRASES,
    SUBJECTS,
    TWO_METRIC_FORMS,
    RuleAnnotator,
    compose,
    rule_reason,
)
from intentguide.learning.reasoning.style import (
    FORBIDDEN_WORDS,
    METRIC_KEYWORDS,
    extract_metrics,
    style_problems,
)
from intentguide.metrics.ranking import TOLERANCES
from intentguide.vocab import METRICS

ORDERS = list(itertools.permutations(METRICS))
N_FRAMES = len(BASE_FRAMES) + len(GERUND_FRAMES)


def cand(fuel, time, obs, safety, status="converged"):
    return {"b_seq": ["drift_minus_v"], "tf_s": time, "status": status,
            "metrics": {"fuel_mps": fuel, "time_s": time, "observation": obs,
                        "observation_steps": 3, "safety_margin_m": safety}}


# Each candidate is clearly best on exactly one metric (gaps far beyond the tolerances).
CHAMPIONS = [cand(0.01, 54000, -80.0, 5.0),    # fuel
             cand(0.20, 18000, -70.0, 8.0),    # time
             cand(0.15, 45000, -10.0, 2.0),    # observation
             cand(0.18, 63000, -60.0, 40.0)]   # safety margin
CHAMPION_OF = dict(zip(METRICS, range(4), strict=True))


@pytest.mark.parametrize("intent", ORDERS, ids=lambda o: ">".join(o))
def test_choice_follows_top_priority_for_every_order(intent):
    ann = RuleAnnotator().annotate(CHAMPIONS, list(intent), np.random.default_rng(0))
    assert ann.choice == CHAMPION_OF[intent[0]]
    assert ann.source == "rule"


def test_ties_within_tolerance_fall_through_to_the_next_priority():
    tol = TOLERANCES["fuel"]
    table = [cand(0.050, 36000, -50.0, 10.0),
             cand(0.050 + 0.6 * tol, 27000, -50.0, 10.0),   # fuel tie, shorter
             cand(0.050 + 3.0 * tol, 9000, -50.0, 10.0)]    # fuel clearly worse
    assert RuleAnnotator().annotate(table, ["fuel", "time", "observation", "safety_margin"],
                                    np.random.default_rng(0)).choice == 1
    # a time difference below its tolerance is a tie: observation decides
    t = TOLERANCES["time"]
    table = [cand(0.05, 36000, -50.0, 10.0), cand(0.05, 36000 + 0.9 * t, -20.0, 10.0)]
    assert RuleAnnotator().annotate(table, ["time", "observation", "fuel", "safety_margin"],
                                    np.random.default_rng(0)).choice == 1
    # a full tie on every metric goes to the lowest index
    table = [cand(0.05, 36000, -50.0, 10.0), cand(0.05, 36000, -50.0, 10.0)]
    assert RuleAnnotator().annotate(table, list(METRICS),
                                    np.random.default_rng(0)).choice == 0


def test_failed_candidates_do_not_count():
    table = [dict(CHAMPIONS[0], status="max_iterations"), CHAMPIONS[1],
             dict(CHAMPIONS[2], status="infeasible"), {**CHAMPIONS[3], "status": "solver_error",
                                                        "metrics": None}]
    for intent in ORDERS:
        assert RuleAnnotator().annotate(table, list(intent), np.random.default_rng(1)).choice == 1
    none = [dict(c, status="infeasible") for c in CHAMPIONS]
    assert RuleAnnotator().annotate(none, list(METRICS), np.random.default_rng(1)).choice is None


@pytest.mark.parametrize("intent", ORDERS, ids=lambda o: ">".join(o))
def test_reason_names_top_priorities_in_order(intent):
    seen = set()
    for s in range(40):
        reason, named = rule_reason(intent, np.random.default_rng(s))
        assert named in ([intent[0]], list(intent[:2]))
        assert extract_metrics(reason) == named, reason
        assert extract_metrics(reason, limit=4) == named, reason
        assert style_problems(reason) == [], (reason, style_problems(reason))
        seen.add(reason)
    assert len(seen) >= 30  # phrasing variety: not one string


def test_every_template_combination_extracts_the_intended_metrics():
    """Every metric (pair) with every phrasing, frame and form; subjects, second frames
    and endings cycle through all their values along the way."""
    n = 0
    for m1 in METRICS:
        for subject, frame, ending, p1 in itertools.product(
                range(len(SUBJECTS)), range(N_FRAMES), range(len(ENDINGS)),
                range(len(PHRASES[m1]))):
            one = compose([m1], subject, frame, [p1], ending=ending)
            assert extract_metrics(one, limit=4) == [m1], one
            assert style_problems(one) == [], one
            n += 1
    for m1, m2 in itertools.permutations(METRICS, 2):
        for form, frame, p1, p2 in itertools.product(
                range(TWO_METRIC_FORMS), range(N_FRAMES), range(len(PHRASES[m1])),
                range(len(PHRASES[m2]))):
            two = compose([m1, m2], subject=n % len(SUBJECTS), frame=frame, phrases=[p1, p2],
                          form=form, frame2=(n // 7) % N_FRAMES, ending=n % len(ENDINGS))
            assert extract_metrics(two, limit=4) == [m1, m2], two
            assert style_problems(two) == [], two
            n += 1
    assert n > 10_000


def test_no_forbidden_word_even_as_a_substring():
    words = set()
    for phrases in PHRASES.values():
        for base, ger in phrases:
            words |= set(re.findall(r"[a-z-]+", (base + " " + ger).lower()))
    for text in SUBJECTS + BASE_FRAMES + GERUND_FRAMES + ENDINGS:
        words |= set(re.findall(r"[a-z-]+", text.lower()))
    for w in words:
        for bad in FORBIDDEN_WORDS:
            assert bad not in w, (w, bad)
        others = [k for kws in METRIC_KEYWORDS.values() for k in kws]
        hits = [k for k in others if k in w]
        assert not hits or w in ("fuel", "time", "tof", "observation", "safety", "clearance",
                                 "delta-v"), (w, hits)


def test_extraction_is_the_papers_keyword_search():
    assert extract_metrics("It seems to save fuel and keep the tof short.") == ["fuel", "time"]
    assert extract_metrics("Clearance looks generous, with low control cost.") == [
        "safety_margin", "fuel"]
    assert extract_metrics("Good observation, ample safety margin and short transfer time."
                           ) == ["observation", "safety_margin"]
    assert extract_metrics("Nothing relevant here.") == []
    # substring search, as in the paper's prompt: "sometimes" mentions time
    assert extract_metrics("It sometimes works.") == ["time"]


def test_style_problems_catch_each_rule():
    assert style_problems("This plan seems to save fuel.") == []
    assert style_problems("This plan is better for fuel.")
    assert style_problems("Fuel use is lower than the others.")
    assert style_problems("Candidate 2 seems to save fuel.")
    assert style_problems("It saves fuel. It is safe.")
    assert style_problems('It "saves" fuel.')
    assert style_problems("fuel > time here.")
    assert style_problems("It seems to save fuel")
