"""The parser of words on the phrasing classes of its sixth round: greetings and sign-offs
with a name; the clock time of a note; "prio" and "term side"; contractions without the
apostrophe; a comparator after a comma or after the cue words; a negated reach past a
number; "the closest we may get"; domains by their letter alone, with where they lie;
"never go behind"; both sides of the V-bar axis; "back at the centre"; names listed in the
order flown or after "via"; "more than" between two metrics; the deadline ranked; ranks
after a label's colon; "neither X nor Y"; "even less"; a tie band for each of two metrics;
denied words out of scope, status reports, "if not possible" and the tank's level as
context. Each class keeps its refusals (actions out of scope, a thruster command,
contradictions, unknown metrics and domains, bare times, wrong unit kinds, entering the
keep-out zone)."""

from __future__ import annotations

import pytest
from intent_words import PERIOD_S, F, O, S, T
from intent_words import parse as _parse

from intentguide.intent import Abstain


@pytest.mark.parametrize(("text", "order"), [
    ("Hello Jonas, the margin first please. Cheers, Ines", [S]),
    ("Observation first.\n\nKind regards,\nP. Varga", [O]),
    ("Time above all. -- Ruth", [T]),
    ("quickest plan please, thx, Ole", [T]),
    ("Morning all, the margin first. BR, Anneke", [S]),
])
def test_greetings_and_sign_offs_with_a_name(text, order):
    assert _parse(text).priority == order


def test_clock_time_of_a_note_sets_nothing():
    got = _parse("Flight log 22:40 UTC: observation first, dv at most 2 cm/s")
    assert got.priority == [O] and got.limits.max_dv_mps == pytest.approx(0.02)
    assert got.limits.max_tf_s is None


@pytest.mark.parametrize("text", [
    "At 06:10 the window opens; observation first",
    "T+01:30 - observation first",
])
def test_clock_time_of_an_event_sets_nothing(text):
    assert _parse(text).priority == [O]


def test_console_abbreviations():
    got = _parse("prio: obs, then dv; term side -V-bar")
    assert got.priority == [O, F] and got.terminal.side == "-v"


def test_contractions_without_apostrophe():
    got = _parse("time isnt important, dont use shrink_rn")
    assert got.priority[-1] == T and got.forbidden_behaviors == ["shrink_rn"]


@pytest.mark.parametrize(("text", "key", "value"), [
    ("Three hours, max.", "max_tf_s", 10800.0),
    ("30 m of clearance, minimum", "min_margin_m", 30.0),
    ("2.5 cm/s of delta-v at most", "max_dv_mps", 0.025),
    ("18 m of keep-out margin minimum", "min_margin_m", 18.0),
    ("the chaser must not run past 4 orbits", "max_tf_s", 4 * PERIOD_S),
    ("the nearest the chaser may come to the chief is 70 m", "min_range_m", 70.0),
    ("9 mm/s, not one bit more", "max_dv_mps", 0.009),
    ("at most 50 steps, tops", "max_tf_steps", 50),
])
def test_comparators_said_late_and_reaches(text, key, value):
    got = _parse(text)
    assert getattr(got.limits, key) == pytest.approx(value) and got.priority == [F, T, O, S]


@pytest.mark.parametrize(("text", "forbidden"), [
    ("steer clear of b and c", ["b", "c"]),
    ("never enter d, cheapest", ["d"]),
    ("keep out of c (it sits ahead of the chief on the V-bar)", ["c"]),
    ("avoid b and c, they are too close to the chief", ["b", "c"]),
    ("never fly behind, fastest", ["d", "e"]),
    ("keep away from the V-bar axis on both halves", ["c", "e"]),
])
def test_domains_by_their_letter_and_halves(text, forbidden):
    assert _parse(text).forbidden_domains == forbidden


@pytest.mark.parametrize(("text", "domain", "side"), [
    ("end point: b", "b", None),
    ("end behind, in e", "e", "-v"),
    ("wrap up trailing the target, on the -V-bar, in domain d", "d", "-v"),
    ("stop back at the centre", None, "center"),
    ("terminate anywhere in front of the chief; no strong preference", None, "+v"),
])
def test_terminal_domains_and_sides(text, domain, side):
    got = _parse(text).terminal
    assert (got.domain, got.side) == (domain, side)


@pytest.mark.parametrize(("text", "required"), [
    ("first shrink_rn, next station_keeping", ["shrink_rn", "station_keeping"]),
    ("drift_plus_v followed by approach_from_minus_vbar",
     ["drift_plus_v", "approach_from_minus_vbar"]),
    ("expand_rn first, then station_keeping", ["expand_rn", "station_keeping"]),
    ("finish in b by way of approach_from_plus_vbar", ["approach_from_plus_vbar"]),
])
def test_names_in_order_or_via_are_required(text, required):
    assert _parse(text).required_behaviors == required


@pytest.mark.parametrize(("text", "order"), [
    ("we value the margin more than time but less than fuel", [F, S, T]),
    ("observation ranks below the deadline", [T, O]),
    ("the deadline outranks the margin", [T, S]),
    ("fast and safe: margin first, time second", [S, T]),
    ("neither observation nor the margin matters much; fastest plan", [T, F, O, S]),
    ("observation and time don't matter, the margin first", [S, F, T, O]),
    ("time is unimportant, observation even less; keep the margin big", [S, F, T, O]),
])
def test_ranks_said_both_ways_and_denied(text, order):
    assert _parse(text).priority == order


def test_a_tie_band_for_each_of_two_metrics():
    got = _parse("time: ties within 8 %; observation: ties within 4 %")
    assert got.ties.band(O) == pytest.approx(0.04) and got.ties.band(T) == pytest.approx(0.08)


def test_a_tie_band_of_a_two_word_metric_ranks_nothing():
    got = _parse("safety margin values within 6 % are equal")
    assert got.ties.band(S) == pytest.approx(0.06) and got.priority == [F, T, O, S]


@pytest.mark.parametrize(("text", "check"), [
    ("No capture on this pass, just fly around the target.",
     lambda g: g.mission == "circumnavigation"),
    ("Thermal and power look healthy; nothing to report. Delta-v under 4 cm/s.",
     lambda g: g.limits.max_dv_mps == pytest.approx(0.04)),
    ("At most one phase; if that's not feasible, tell us. Safety first.",
     lambda g: g.max_phases == 1 and g.priority == [S]),
    ("Margin first; beyond that I don't much care.", lambda g: g.priority == [S]),
    ("We are not attempting any refuelling; circle the client.",
     lambda g: g.mission == "circumnavigation"),
    ("If this is infeasible, let us know. Observation first.", lambda g: g.priority == [O]),
    ("the tank is just 25 % full, so frugal please", lambda g: g.priority == [F]),
    ("cheap please, the tank is down to 20 %",
     lambda g: g.priority == [F] and not any(g.ties.band(m) for m in (F, T, O, S))),
    ("The keep-out zone must never be entered; quickest.", lambda g: g.priority == [T]),
])
def test_context_refuses_nothing(text, check):
    assert check(_parse(text))


@pytest.mark.parametrize(("text", "match"), [
    ("Please grapple the client. Best, Ravi", "out of scope"),
    ("Don't dock yet, first capture it", "out of scope"),
    ("Pulse the RCS jets twice.", "out of scope"),
    ("Fire the main engine for 10 s.", "out of scope"),
    ("The keep-out sphere may be entered briefly.", "keep-out zone"),
    ("The KOZ can be crossed if needed, fuel first.", "keep-out zone"),
    ("prio thermal>fuel", "unknown metric"),
    ("Power is nominal; minimise the thermal load.", "unknown metric"),
    ("stay away from g", "unknown domain"),
    ("final: m", "unknown domain"),
    ("finish by 16:30", "time needs its unit"),
    ("we end at 10:45, fastest", "could not place '10'"),
    ("don't forget to dock with it", "out of scope"),
    ("Three hours, minimum.", "out of scope"),
    ("20 m of clearance max", "out of scope"),
    ("Two hours of delta-v, tops", "where a delta-v is meant"),
    ("first shrink_rn or station_keeping", "choice"),
    ("neither time nor fuel matters, fuel first", "contradiction"),
    ("the margin and fuel are irrelevant; margin first", "contradiction"),
    ("we care about time more than fuel, and fuel more than time", "contradiction"),
])
def test_refusals_kept(text, match):
    with pytest.raises(Abstain, match=match):
        _parse(text)


@pytest.mark.parametrize("text", [
    "arrive before the deadline, 5 h at most, cheapest",
    "get there ahead of the deadline: at most 5 hours, cheapest",
])
def test_a_deadline_said_in_time_ranks_nothing(text):
    got = _parse(text)
    assert got.priority == [F] and got.limits.max_tf_s == pytest.approx(18000.0)
