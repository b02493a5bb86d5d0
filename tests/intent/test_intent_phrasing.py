"""The parser of words on the phrasing classes it reads in general: priority phrases
(superlatives, reversals, labels, hedges), negations and negated comparators, numbers
written as words and in other number forms, units, ends, domains, missions and behaviour
cues, words it tolerates, and what still abstains (unknown metrics, unplaced negations,
nothing placed, entering the keep-out zone)."""

from __future__ import annotations

import pytest
from intent_words import PERIOD_S, F, O, S, T
from intent_words import parse as _parse

from intentguide.intent import Abstain
from intentguide.intent.lexicon import normalise


@pytest.mark.parametrize(("text", "order"), [
    ("propellant is what I care about most", [F, T, O, S]),
    ("top priority is observation, after that clearance", [O, S, F, T]),
    ("make safety the top priority and observation the second", [S, O, F, T]),
    ("time is less important than fuel", [F, T, O, S]),
    ("clearance comes after inspection", [O, S, F, T]),
    ("observation beats fuel", [O, F, T, S]),
    ("safety > fuel > time", [S, F, T, O]),
    ("priorities: 1. safety 2. time 3. observation", [S, T, O, F]),
    ("Top priority: observation. Second: fuel.", [O, F, T, S]),
    ("Time: don't care. Fuel: minimise.", [F, O, S, T]),
    ("no rush, keep it cheap", [F, O, S, T]),
    ("forget about fuel, look at the target", [O, T, S, F]),
    ("fuel is no object; safest possible", [S, T, O, F]),
    ("we are not in a hurry", [F, O, S, T]),
    ("I don't want to waste propellant", [F, T, O, S]),   # a negation that keeps fuel
    ("maximise the time spent observing the chief", [O, F, T, S]),
    ("ideally quick, if possible cheap", [T, F, O, S]),
    ("no matter what, keep the delta-v low", [F, T, O, S]),
    ("fuel first - time second", [F, T, O, S]),
    ("first and foremost safety, then time", [S, T, F, O]),
    ("fuel matters, but not as much as time", [T, F, O, S]),
    ("fuel is not as important as safety", [S, F, T, O]),
    ("keep your distance from the keep-out zone", [S, F, T, O]),
    ("prefer a safer trajectory even if it costs more fuel", [S, T, O, F]),
    ("fast, at the expense of fuel", [T, O, S, F]),
    ("quick, but never at the cost of safety", [T, S, F, O]),
])
def test_priority_phrases(text, order):
    assert _parse(text).order == order


@pytest.mark.parametrize(("text", "key", "value"), [
    ("no more than twenty-five millimetres per second", "max_dv_mps", 0.025),
    ("within one hundred and twenty minutes", "max_tf_s", 7200.0),
    ("within a day and a half", "max_tf_s", 129600.0),
    ("done in under half an orbit", "max_tf_s", 0.5 * PERIOD_S),
    ("no longer than one orbital period", "max_tf_s", PERIOD_S),
    ("at most half a metre per second", "max_dv_mps", 0.5),
    ("a 12-hour deadline", "max_tf_s", 43200.0),
    ("no more than a week", "max_tf_s", 604800.0),
    ("at most 3,5 cm/s", "max_dv_mps", 0.035),
    ("within 10,000 s", "max_tf_s", 10000.0),
    ("at most 1e-2 m/s", "max_dv_mps", 0.01),
    ("\u0394v \u2264 3 cm/s", "max_dv_mps", 0.03),
    ("clearance >= 8 m", "min_margin_m", 8.0),
    ("TOF < 8 h", "max_tf_s", 28800.0),
    ("observe it for an hour and a half at least", "min_observation_steps", 6),
    ("at least 10 steps with the target in view", "min_observation_steps", 10),
    ("inspection time at least 30 min", "min_observation_steps", 2),
    ("finish within 10 h 30 min", "max_tf_s", 37800.0),
    ("at most 3 days and 4 hours", "max_tf_s", 273600.0),
    ("no more than 1/2 orbit", "max_tf_s", 0.5 * PERIOD_S),
    ("within 2 orbital revolutions", "max_tf_s", 2 * PERIOD_S),
    ("at most 3 cm s^-1", "max_dv_mps", 0.03),
    ("no more than ~3 cm/s", "max_dv_mps", 0.03),
    ("at least roughly 10 m of margin", "min_margin_m", 10.0),
])
def test_number_and_unit_forms(text, key, value):
    assert _parse(text).limits.given() == {key: pytest.approx(value, rel=1e-12)}


@pytest.mark.parametrize(("text", "key", "value"), [
    ("don't spend more than 0.05 m/s", "max_dv_mps", 0.05),
    ("delta-v must not exceed 0.025 m/s", "max_dv_mps", 0.025),
    ("time of flight shouldn't be more than 9 hours", "max_tf_s", 32400.0),
    ("the margin should never drop below 6 m", "min_margin_m", 6.0),
    ("don't let the margin fall under 8 m", "min_margin_m", 8.0),
    ("never get closer than 65 m", "min_range_m", 65.0),
    ("do not come within 30 m of the chief", "min_range_m", 30.0),
    ("keep a safe distance of 60 m from the chief", "min_range_m", 60.0),
    ("a minimum separation from the target of 40 m", "min_range_m", 40.0),
    ("keep at least 0.015 km outside the keep-out sphere", "min_margin_m", 15.0),
    ("delta-v limit: 4 cm/s", "max_dv_mps", 0.04),
    ("time budget 10 h", "max_tf_s", 36000.0),   # not the fuel budget
])
def test_negated_comparators_and_limit_cues(text, key, value):
    got = _parse(text)
    assert got.limits.given() == {key: pytest.approx(value, rel=1e-12)}
    assert got.order == [F, T, O, S]


@pytest.mark.parametrize(("text", "band"), [
    ("durations within 8 % are a tie", {"time_rel": 0.08}),
    ("consider propellant within 4 % equal", {"fuel_rel": 0.04}),
    ("a tie band of 4 % on delta-v", {"fuel_rel": 0.04}),
    ("observation within 20 % is good enough", {"observation_rel": 0.2}),
])
def test_tie_bands_take_the_metric_nearby(text, band):
    got = _parse(text)
    assert {k: v for k, v in got.ties.model_dump().items() if v} == pytest.approx(band)
    assert got.order == [F, T, O, S]


@pytest.mark.parametrize(("text", "want"), [
    ("the final waypoint should be in domain c", {"terminal": {"domain": "c", "side": None}}),
    ("terminal domain: e", {"terminal": {"domain": "e", "side": None}}),
    ("end the transfer behind the chief", {"terminal": {"domain": None, "side": "-v"}}),
    ("we want to end up trailing the target", {"terminal": {"domain": None, "side": "-v"}}),
    ("no waypoints in domain a or domain e", {"forbidden_domains": ["a", "e"]}),
    ("domain b is off limits", {"forbidden_domains": ["b"]}),
    ("do not go to domain e", {"forbidden_domains": ["e"]}),
    ("the plan must contain retreat_to_plus_vbar",
     {"required_behaviors": ["retreat_to_plus_vbar"]}),
    ("avoid using station keeping", {"forbidden_behaviors": ["station_keeping"]}),
    ("station keeping is off the table", {"forbidden_behaviors": ["station_keeping"]}),
    ("do a ducking pass under the chief", {"mission": "ducking"}),
    ("do a lap around the chief", {"mission": "circumnavigation"}),
    ("just fly past the target", {"mission": "flyby"}),
    ("limit it to two phases", {"max_phases": 2}),
    ("arrive ahead of the chief in domain b", {"terminal": {"domain": "b", "side": "+v"}}),
    ("respect the keep-out zone and end behind", {"terminal": {"domain": None, "side": "-v"}}),
])
def test_ends_domains_behaviours_missions(text, want):
    got = _parse(text).to_json()
    assert {k: got[k] for k in want} == want


@pytest.mark.parametrize("text", [
    "Formal request: minimise delta-v subject to a time of flight of at most 14 h",
    "Hi team, as discussed, please keep it cheap. Thanks!",
    "without entering the keep-out zone, minimise fuel",
    "the cheapest one",   # a lone "one" counts nothing
    "fuel first. Thanks in advance! Regards, Ops",
    "respect the keep-out zone, minimise fuel",
    "no deadline, minimise fuel",   # no limit to place
])
def test_words_it_tolerates(text):
    assert _parse(text).priority[0] == F


@pytest.mark.parametrize(("text", "why"), [
    ("maximise communication time", "unknown metric"),
    ("maximise the thermal margin", "unknown metric"),
    ("fuel first, then maximise science return", "unknown metric"),
    ("fuel, radiation, time", "could not place"),
    ("good morning", "could not place"),
    ("fuel first, not time", "could not place"),   # an unplaced negation
    ("fuel at 5 %", "tie band"),
    ("cross the keep-out zone if it saves fuel", "keep-out"),
    ("ignore the keep-out zone", "keep-out"),
    ("come as close as 2 m to the chief", "keep-out"),
    ("clearance of minus 5 m", "keep-out"),
    ("detumble the chief", "out of scope"),
    ("at most 4 phases", "max_phases"),
    ("end in domain b behind the chief", "contradiction"),   # b is ahead
    ("fuel first, behind", "where should the plan end"),   # an unplaced side word
])
def test_still_abstains(text, why):
    with pytest.raises(Abstain, match=why) as err:
        _parse(text)
    assert "\n" not in str(err.value)


def test_normalise_numbers_and_symbols():
    assert normalise("Twenty-Five cm/s \u2264 x") == "25 cm/s at most x"
    assert normalise("one hundred and twenty minutes") == "120 minutes"
    assert normalise("the cheapest one") == "the cheapest one"
    assert normalise("quick & cheap") == "quick and cheap"
