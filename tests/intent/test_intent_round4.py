"""The parser of words on the phrasing classes of its fourth round: a speed beside a time
cue that is also a comparator ("within", "in total") bounds a delta-v; a negation of
letting or of spending turns the comparator round; a side said twice in other words; "part
of the sequence" requires a behaviour; "how long it takes" keeps its words beside a
deadline; a count of priorities is a label; "X before everything except Y"; "never enters
domain c"; a margin said as "keep-out distance" or "over the keep-out zone"; a clause that
only says how the operator feels about what was just named; "X matters, Y does not";
"should not touch domain e" as a domain; "imaging" as observation; "fuel priority" as a
label; and two ranks for one metric ("both first and last") as a contradiction. Each class
keeps its refusals (a speed where only a time can be meant, a contradiction, touching the
keep-out zone)."""

from __future__ import annotations

import pytest
from intent_words import PERIOD_S, F, O, S, T
from intent_words import parse as _parse

from intentguide.intent import Abstain


@pytest.mark.parametrize(("text", "dv"), [
    ("keep the propellant within 0.03 m/s", 0.03),
    ("at most 6 cm/s in total and a margin above 10 m", 0.06),
    ("a total spend within 20 mm/s", 0.02),
])
def test_speed_beside_a_weak_time_cue_is_a_delta_v(text, dv):
    assert _parse(text).limits.max_dv_mps == pytest.approx(dv)


@pytest.mark.parametrize("text", ["within 5 m/s", "done within 3 cm/s",
                                  "the duration should stay within 2 cm/s"])
def test_speed_where_only_a_time_is_meant_abstains(text):
    with pytest.raises(Abstain, match="speed where a time"):
        _parse(text)


@pytest.mark.parametrize(("text", "field", "value"), [
    ("do not let the distance to the target drop below 40 m", "min_range_m", 40.0),
    ("never allow the clearance beyond the keep-out zone to fall below 7 m", "min_margin_m",
     7.0),
    ("inspect it without spending more than 2 cm/s", "max_dv_mps", 0.02),
])
def test_negated_letting_or_spending_turns_the_comparator(text, field, value):
    assert getattr(_parse(text).limits, field) == pytest.approx(value)


def test_negated_letting_keeps_the_out_of_scope_upper_range():
    with pytest.raises(Abstain, match="upper limit on range"):
        _parse("never let the range to the chief exceed 300 m")


@pytest.mark.parametrize(("text", "side"), [
    ("wrap up on +V-bar, ahead of the target, quickly", "+v"),
    ("finish behind the chief, on the minus V-bar side", "-v"),
    ("end trailing the target, on the -V-bar half", "-v"),
])
def test_side_said_again(text, side):
    assert _parse(text).terminal.side == side


def test_side_said_again_differently_is_a_contradiction():
    with pytest.raises(Abstain, match="contradiction"):
        _parse("finish ahead of the chief, on the minus V-bar side")


def test_part_of_the_sequence_requires():
    got = _parse("a shrink_rn should be part of the plan, fastest first")
    assert got.required_behaviors == ["shrink_rn"] and got.priority[0] == T


def test_how_long_it_takes_beside_a_deadline():
    got = _parse("cheapest plan, and we don't mind how long it takes within 2 days")
    assert got.priority == [F, O, S, T] and got.limits.max_tf_s == pytest.approx(172800.0)


@pytest.mark.parametrize(("text", "order"), [
    ("two priorities only: first the clearance, second the delta-v", [S, F]),
    ("3 priorities: time, then fuel, then observation", [T, F, O]),
    ("observation comes before everything except safety", [S, O]),
    ("time ranks above all but fuel", [F, T]),
])
def test_counts_of_priorities_and_except(text, order):
    assert _parse(text).priority == order


def test_except_an_unknown_metric_abstains():
    with pytest.raises(Abstain, match="unknown metric"):
        _parse("fuel comes before everything except the paint budget")


def test_never_enters_a_domain():
    assert _parse("the plan never enters domain d, fuel first").forbidden_domains == ["d"]


@pytest.mark.parametrize("text", ["keep the keep-out distance at least 5 m",
                                  "the clearance over the keep-out zone at least 5 metres"])
def test_keepout_distance_is_a_margin(text):
    got = _parse(text).limits
    assert got.min_margin_m == pytest.approx(5.0) and got.min_range_m is None


@pytest.mark.parametrize("text", ["avoid shrink_rn and expand_rn, we do not trust them here",
                                  "leave out drift_plus_v, the crew does not trust it"])
def test_feeling_about_what_was_named_refuses_nothing(text):
    assert _parse(text).forbidden_behaviors


@pytest.mark.parametrize("text", ["use drift_plus_v, we do not want it",
                                  "fuel first, we do not care about it"])
def test_negation_that_may_deny_a_slot_still_abstains(text):
    with pytest.raises(Abstain, match="what it denies"):
        _parse(text)


def test_matters_and_does_not():
    assert _parse("fuel matters, time does not").priority == [F, O, S, T]


@pytest.mark.parametrize("text", ["observation should be both first and last",
                                  "make fuel both the top priority and the bottom"])
def test_both_ranks_for_one_metric_is_a_contradiction(text):
    with pytest.raises(Abstain, match="contradiction"):
        _parse(text)


def test_touching_a_domain_is_a_domain():
    assert _parse("should not touch domain e; margin first").forbidden_domains == ["e"]


def test_touching_the_keepout_zone_still_refuses():
    with pytest.raises(Abstain, match="keep-out zone"):
        _parse("touch the keep-out zone if it saves fuel")


def test_imaging_is_observation():
    assert _parse("imaging first, then the duration").priority == [O, T]
    assert _parse("fuel first, because the imaging team is waiting").priority == [F]


@pytest.mark.parametrize(("text", "order"), [
    ("deadline 10 hours. fuel priority, then observation", [F, O]),
    ("clearance priority; time second", [S, T]),
])
def test_metric_priority_as_a_label_is_first(text, order):
    assert _parse(text).priority == order


@pytest.mark.parametrize(("text", "order"), [
    ("given the thruster issues we'd like the cheapest plan", [F]),
    ("since the panels are old we want the safest plan", [S]),
])
def test_request_after_a_reason_is_a_clause_of_its_own(text, order):
    assert _parse(text).priority == order


@pytest.mark.parametrize(("text", "ties"), [
    ("fastest, but a plan up to 8 % slower counts the same if it saves fuel", "time_rel"),
    ("a plan 10 % costlier is as good, then time", "fuel_rel"),
])
def test_comparative_after_a_percentage_names_the_band(text, ties):
    got = _parse(text).ties
    assert getattr(got, ties) is not None
    assert sum(v is not None for v in (got.fuel_rel, got.time_rel, got.observation_rel,
                                       got.safety_margin_rel)) == 1


def test_last_as_a_verb_ranks_nothing():
    got = _parse("let the transfer last at most 4 orbits and keep the view as good as possible")
    assert got.priority == [O] and got.limits.max_tf_s == pytest.approx(4 * PERIOD_S)


def test_steps_near_the_target_are_observation():
    got = _parse("at least 9 steps close to the target for imaging, finish within 10 hours")
    assert got.limits.min_observation_steps == 9 and got.priority == [F, T, O, S]


def test_nothing_before_a_touch_word_is_a_negation():
    assert _parse("margin first, so that nothing bumps into the chief").priority == [S]


def test_the_inspection_as_context_ranks_nothing():
    assert _parse("for the next inspection of the target, fuel matters most").priority == [F]
