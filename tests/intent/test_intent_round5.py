"""The parser of words on the phrasing classes of its fifth round: a side said again with
"that is"; "part of the plan" requires a behaviour; "never comes closer than" / "must not
get within" bound the range; "with domain e forbidden"; a rank said of a limit; "whatever
it costs"; relative ranks right after a metric ("observation just above time", "ranks just
below fuel"); "top concern"; scarcity beside a limit; "clear of the target"; "passively
safe" as context; a leading "Look,"; "look after"; "end in d"; "we never fly them" after a
refusal. Each class keeps its refusals (the Moon, entering the keep-out region, coming
within a distance of the target, an unknown domain)."""

from __future__ import annotations

import pytest
from intent_words import F, O, S, T
from intent_words import parse as _parse

from intentguide.intent import Abstain


def test_side_said_again_with_that_is():
    got = _parse("end on the -V-bar, that is behind the chief, cheapest")
    assert got.terminal.side == "-v" and got.priority == [F]


def test_part_of_the_plan_requires():
    got = _parse("a station_keeping phase is part of the plan, fuel first")
    assert got.required_behaviors == ["station_keeping"] and got.priority == [F]


@pytest.mark.parametrize(("text", "metres"), [
    ("the chaser never comes closer than 60 m to the target", 60.0),
    ("never come within 50 m of the target", 50.0),
    ("the chaser must not get within 45 m of the chief, fastest", 45.0),
])
def test_never_closer_bounds_the_range(text, metres):
    got = _parse(text).limits
    assert got.min_range_m == pytest.approx(metres) and got.min_margin_m is None


def test_coming_within_a_distance_abstains():
    with pytest.raises(Abstain):
        _parse("the chaser comes within 5 m of the target, cheapest")


def test_with_a_domain_forbidden():
    got = _parse("margin first, with domain e forbidden")
    assert got.forbidden_domains == ["e"] and got.priority == [S]


@pytest.mark.parametrize("text", [
    "a margin of at least 5 m is our top priority, then time",
    "safety first; a margin of 10 m, and rank that limit first, then time",
])
def test_rank_said_of_a_limit_ranks_its_metric(text):
    got = _parse(text)
    assert got.priority == [S, T] and got.limits.min_margin_m is not None


@pytest.mark.parametrize(("text", "order"), [
    ("get there fast whatever it costs in fuel", [T]),
    ("fuel first, whatever it takes in time", [F]),
])
def test_whatever_it_costs_is_emphasis(text, order):
    assert _parse(text).priority == order


@pytest.mark.parametrize(("text", "order"), [
    ("fuel first, observation just above time", [F, O, T]),
    ("observation ranks just below fuel", [F, O]),
    ("observation is our top concern, then the margin", [O, S]),
    ("time is the top concern", [T]),
    ("look after the margin first, then the time", [S, T]),
    ("Look, we just want the cheapest plan", [F]),
    ("keep well clear of the target, then fuel", [S, F]),
    ("the plan must be passively safe, then fuel", [F]),
])
def test_ranks_said_in_other_words(text, order):
    assert _parse(text).priority == order


def test_scarcity_beside_a_limit_ranks_it_and_keeps_the_limit():
    got = _parse("fuel is scarce, keep the delta-v below 4 cm/s")
    assert got.limits.max_dv_mps == pytest.approx(0.04) and got.priority[0] == F


def test_end_in_a_domain():
    got = _parse("end in d, quickest")
    assert got.terminal.domain == "d" and got.priority == [T]


def test_never_fly_them_after_a_refusal_forbids():
    got = _parse("we won't fly drift_plus_v, we never fly them")
    assert got.forbidden_behaviors == ["drift_plus_v"] and not got.required_behaviors


@pytest.mark.parametrize(("text", "match"), [
    ("plan a trajectory to the Moon", "out of scope"),
    ("the chaser may enter the keep-out region briefly to save fuel", "keep-out zone"),
    ("finish in f", "unknown domain"),
])
def test_refusals_kept(text, match):
    with pytest.raises(Abstain, match=match):
        _parse(text)
