"""The grammar of the parser of words: behaviour lists under one cue, units said before
their number, limits said with two cues of one kind, labels before a colon, and the gold
loader's orbit key."""

from __future__ import annotations

import json

import pytest
from intent_words import PERIOD_S
from intent_words import parse as _parse

from intentguide.errors import InputError
from intentguide.intent import Abstain
from intentguide.intent.score import GOLD_PARTS, load_gold, slots

PLUS, MINUS = "ducking_plus_v", "ducking_minus_v"


@pytest.mark.parametrize(("text", "forbidden", "required"), [
    ("avoid drift_plus_v and shrink_rn", ["drift_plus_v", "shrink_rn"], []),
    ("without expand rn, shrink rn or station keeping",
     ["expand_rn", "shrink_rn", "station_keeping"], []),
    ("neither ducking-plus-v nor ducking-minus-v", [PLUS, MINUS], []),
    ("never use expand_rn as well as drift_minus_v", ["expand_rn", "drift_minus_v"], []),
    ("must use drift_plus_v and expand_rn", [], ["drift_plus_v", "expand_rn"]),
    ("drift_minus_v, shrink_rn and expand_rn are required", [],
     ["drift_minus_v", "shrink_rn", "expand_rn"]),
    ("ducking plus v and ducking minus v are prohibited", [PLUS, MINUS], []),
    ("station keeping is not allowed", ["station_keeping"], []),
    ("use shrink_rn, station keeping is forbidden", ["station_keeping"], ["shrink_rn"]),
    ("include expand_rn but not shrink_rn", ["shrink_rn"], ["expand_rn"]),
    ("avoid drift_plus_v and use expand_rn", ["drift_plus_v"], ["expand_rn"]),
])
def test_a_behaviour_list_takes_one_cue(text, forbidden, required):
    got = _parse(text)
    assert got.forbidden_behaviors == forbidden and got.required_behaviors == required


@pytest.mark.parametrize("text", [
    "expand_rn or shrink_rn is required",      # a choice: the file requires each name
    "use expand_rn and shrink_rn is forbidden",  # both at once
    "expand_rn and shrink_rn",                  # no cue at all
])
def test_a_behaviour_list_abstains_when_it_cannot_be_placed(text):
    with pytest.raises(Abstain):
        _parse(text)


@pytest.mark.parametrize(("text", "key", "value"), [
    ("observation steps at least 4", "min_observation_steps", 4),
    ("observation steps: no fewer than 5", "min_observation_steps", 5),
    ("time of flight in hours at most 12", "max_tf_s", 43200.0),
    ("duration (minutes) under 600", "max_tf_s", 36000.0),
    ("the deadline in hours is 9", "max_tf_s", 32400.0),
    ("delta-v in cm/s at most 3", "max_dv_mps", 0.03),
    ("number of steps no more than 45", "max_tf_steps", 45),
    ("margin in metres: at least 15", "min_margin_m", 15.0),
    ("orbits at most 3", "max_tf_s", 3 * PERIOD_S),
    ("margin min 10", "min_margin_m", 10.0),   # "min" the comparator, not minutes
])
def test_a_unit_before_its_number(text, key, value):
    got = _parse(text)
    assert got.limits.given() == {key: pytest.approx(value, rel=1e-12)}
    assert got.order == ["fuel", "time", "observation", "safety_margin"]


@pytest.mark.parametrize("text", [
    "observation steps at least 2.5",   # steps are whole
    "steps at least 30",                # a lower limit on the time of flight
    "fuel in m at most 3",              # a distance where a delta-v is meant
])
def test_a_unit_before_its_number_is_checked(text):
    with pytest.raises(Abstain):
        _parse(text)


@pytest.mark.parametrize(("text", "key", "value"), [
    ("keep a margin of at least 15 m beyond the keep-out zone", "min_margin_m", 15.0),
    ("a safety margin of at least 12 m outside the keep-out sphere", "min_margin_m", 12.0),
    ("a margin of 20 m from the keep-out zone", "min_margin_m", 20.0),
    ("margin no less than 9 m from the edge of the keep-out zone", "min_margin_m", 9.0),
    ("stay at least 6 m clear of the keep-out zone", "min_margin_m", 6.0),
    ("a range of at least 50 m from the target", "min_range_m", 50.0),
    ("fuel: no more than 3 cm/s of delta-v", "max_dv_mps", 0.03),
    ("deadline: finish within 10 hours", "max_tf_s", 36000.0),
    ("margin: 11 m", "min_margin_m", 11.0),
])
def test_a_limit_with_two_cues_sets_no_priority(text, key, value):
    got = _parse(text)
    assert got.limits.given() == {key: pytest.approx(value, rel=1e-12)}
    assert got.order == ["fuel", "time", "observation", "safety_margin"], got.priority


def test_the_cues_of_a_limit_leave_the_priority_words_alone():
    got = _parse("keep a margin of at least 15 m beyond the keep-out zone, then fuel")
    assert got.priority[0] == "fuel" and got.limits.min_margin_m == 15.0
    got = _parse("fuel first: at most 3 cm/s")
    assert got.priority[0] == "fuel" and got.limits.max_dv_mps == pytest.approx(0.03)
    got = _parse("at most 3 cm/s of delta-v, time first")
    assert got.priority[0] == "time" and got.limits.max_dv_mps == pytest.approx(0.03)
    with pytest.raises(Abstain):   # still an upper limit on the margin
        _parse("a margin of at most 10 m beyond the keep-out zone")
    with pytest.raises(Abstain):   # still a request to enter the zone
        _parse("get within 5 m of the keep-out zone")


@pytest.mark.parametrize(("text", "key", "value"), [
    ("within 4 revolutions", "max_tf_s", 4 * PERIOD_S),
    ("at most 2 cm/sec", "max_dv_mps", 0.02),
    ("spend under 3 cm per s", "max_dv_mps", 0.03),
    ("at most 25 millimetres per second of fuel", "max_dv_mps", 0.025),
    ("margin at least 800 centimetres", "min_margin_m", 8.0),
    ("no fewer than 7 observation steps", "min_observation_steps", 7),
])
def test_more_unit_spellings(text, key, value):
    assert _parse(text).limits.given() == {key: pytest.approx(value, rel=1e-12)}


def test_keep_out_of_a_domain():
    assert _parse("keep out of domain b").forbidden_domains == ["b"]
    assert _parse("keep out of the V-bar axis").forbidden_domains == ["c", "e"]


def _gold(tmp_path, rows):
    p = tmp_path / "gold.jsonl"
    p.write_text("\n".join(json.dumps(r) for r in rows) + "\n")
    return p


def test_gold_orbits_are_chief_periods_like_the_parser(tmp_path):
    p = _gold(tmp_path, [
        {"text": "within 3 orbits", "intent": {"limits": {"max_tf_orbits": 3}}},
        {"text": "at most 2.5 orbits", "intent": {"limits": {"max_tf_orbits": 2.5}}}])
    items = load_gold(p, PERIOD_S)
    assert items[0].intent.limits.max_tf_s == 3 * PERIOD_S
    assert items[1].intent.limits.max_tf_s == 2.5 * PERIOD_S
    for it in items:
        assert slots(_parse(it.text)) == slots(it.intent)


@pytest.mark.parametrize("orbits", ["3", True, 0, -1, None])
def test_gold_orbits_must_be_a_positive_number(tmp_path, orbits):
    p = _gold(tmp_path, [{"text": "x", "intent": {"limits": {"max_tf_orbits": orbits}}}])
    with pytest.raises(InputError) as err:
        load_gold(p, PERIOD_S)
    assert err.value.field == "gold line 1.limits.max_tf_orbits"


def test_gold_orbits_and_seconds_not_both(tmp_path):
    p = _gold(tmp_path, [{"text": "x", "intent": {"limits": {"max_tf_orbits": 3,
                                                              "max_tf_s": 100}}}])
    with pytest.raises(InputError):
        load_gold(p, PERIOD_S)


def test_gold_parts():
    assert GOLD_PARTS == ("heldout9", "heldout8", "heldout7", "heldout6", "heldout5",
                          "heldout4", "heldout3", "heldout2", "heldout", "dev", "dev2",
                          "dev3", "dev4", "dev5", "dev6", "dev7", "dev8")


@pytest.mark.parametrize(("text", "forbidden", "required"), [
    ("forbidden behaviours: drift_plus_v, expand_rn", ["drift_plus_v", "expand_rn"], []),
    ("required behaviours: station keeping and shrink rn", [],
     ["station_keeping", "shrink_rn"]),
    ("never use retreat to minus vbar", ["retreat_to_minus_vbar"], []),
    ("include retreat to -V-bar", [], ["retreat_to_minus_vbar"]),
    ("no approach from +V bar", ["approach_from_plus_vbar"], []),
    ("use expand r-n", [], ["expand_rn"]),
])
def test_behaviour_labels_and_spellings(text, forbidden, required):
    got = _parse(text)
    assert got.forbidden_behaviors == forbidden and got.required_behaviors == required


@pytest.mark.parametrize(("text", "key", "value"), [
    ("flight time under 11 hours", "max_tf_s", 39600.0),
    ("time under 12 h", "max_tf_s", 43200.0),
    ("within 12 hours total", "max_tf_s", 43200.0),
    ("observation time of at least 90 minutes", "min_observation_steps", 6),
    ("at least 5 steps observing the chief", "min_observation_steps", 5),
    ("total delta-v no more than 5 cm/s", "max_dv_mps", 0.05),
    ("fuel consumption below 0.045 m/s", "max_dv_mps", 0.045),
    ("keep the clearance to the keep-out zone above 14 m", "min_margin_m", 14.0),
])
def test_limit_phrases_whose_metric_word_is_a_cue(text, key, value):
    got = _parse(text)
    assert got.limits.given() == {key: pytest.approx(value, rel=1e-12)}
    assert got.order == ["fuel", "time", "observation", "safety_margin"], got.priority
    assert _parse("time first, " + text).priority[0] == "time"
