"""The parser of words on the phrasing classes of its third round: a rank said in a clause
of its own, "start with", "otherwise" as filler, context about the pass, behaviour names
said with joining words, the other way round or as an order, labelled domain lists and
lists ended by any word, a comparator said after the number, sums and halves of one unit,
"look at" before a metric, and the refusals it adds (money and plume impingement, telemetry
and orbit changes, clipping the keep-out zone) and keeps (a bare identifier, a choice)."""

from __future__ import annotations

import pytest
from intent_words import PERIOD_S, F, O, S, T
from intent_words import parse as _parse

from intentguide.intent import Abstain


@pytest.mark.parametrize(("text", "order"), [
    ("fuel tops the list, then margin, and last, observation", [F, S, T, O]),
    ("speed above all; the margin is good to have but lowest priority", [T, F, O, S]),
    ("first, observation; then the propellant", [O, F, T, S]),
    ("begin with clearance and follow with time", [S, T, F, O]),
    ("observation is the least of our concerns, start off with fuel", [F, T, S, O]),
    ("safety above all, observation right below it, then fuel", [S, O, F, T]),
    ("time goes last; otherwise observation, then fuel", [O, F, S, T]),
    ("fuel first, otherwise the mission is in trouble", [F, T, O, S]),
    ("keep it simple; otherwise the quickest plan", [T, F, O, S]),
    ("margin first, otherwise we want the cheapest", [S, F, T, O]),
    ("we are running behind schedule, so the fastest plan", [T, F, O, S]),
    ("a plain checkout, nothing fancy: safety first", [S, F, T, O]),
    ("for our third survey pass, the fastest plan please", [T, F, O, S]),
    ("time first, and then look at the margin", [T, S, F, O]),
    ("time is the priority, fuel second, and last, hmm, safety", [T, F, O, S]),
    ("observation goes last; otherwise whatever", [F, T, S, O]),
    ("fuel counts, but observation counts even more", [O, F, T, S]),
])
def test_ranks_said_apart_and_context(text, order):
    assert _parse(text).order == order


@pytest.mark.parametrize(("text", "required", "forbidden"), [
    ("drift toward plus V is needed", ["drift_plus_v"], []),
    ("drift toward the minus V-bar is a must", ["drift_minus_v"], []),
    ("the plan has to contain an approach from the plus V-bar", ["approach_from_plus_vbar"],
     []),
    ("fly the plus V-bar approach", ["approach_from_plus_vbar"], []),
    ("no minus V-bar retreat", [], ["retreat_to_minus_vbar"]),
    ("shrink the RN spacing, then keep station", ["shrink_rn", "station_keeping"], []),
    ("we would rather not see station keeping", [], ["station_keeping"]),
    ("three phases at most, including shrink_rn", ["shrink_rn"], []),
    ("no expanding the RN gap", [], ["expand_rn"]),
    ("sequence: drift toward minus V then keep station", ["drift_minus_v", "station_keeping"],
     []),
])
def test_behaviour_names_in_words(text, required, forbidden):
    got = _parse(text)
    assert got.required_behaviors == required and got.forbidden_behaviors == forbidden


@pytest.mark.parametrize("text", [
    "expand_rn, time first",          # a bare identifier is no order
    "drift toward minus V or drift toward plus V",   # a choice, not an order
    "expand the RN gap or not, whatever",           # an order taken back
])
def test_behaviour_without_cue_still_abstains(text):
    with pytest.raises(Abstain):
        _parse(text)


@pytest.mark.parametrize(("text", "domains"), [
    ("forbidden: domain a, domain d", ["a", "d"]),
    ("excluded domains: b and e", ["b", "e"]),
    ("stay out of regions c and d while observing", ["c", "d"]),
    ("banned region: c", ["c"]),
    ("leave regions a and e alone", ["a", "e"]),
])
def test_domain_lists(text, domains):
    assert _parse(text).forbidden_domains == domains


@pytest.mark.parametrize(("text", "key", "value"), [
    ("we can spend 4 cm/s, not more", "max_dv_mps", 0.04),
    ("spend 2 cm/s, not more than that", "max_dv_mps", 0.02),
    ("a margin of 6 m, no less", "min_margin_m", 6.0),
    ("finish in 2 orbits, no later", "max_tf_s", 2 * PERIOD_S),
    ("three and a half cm/s at most", "max_dv_mps", 0.035),
    ("at least one and a half km from the target", "min_range_m", 1500.0),
    ("finish within 4 hours and another 2 hours", "max_tf_s", 6 * 3600.0),
    ("within 2 orbits plus an extra half an orbit", "max_tf_s", 2.5 * PERIOD_S),
    ("keep 8 m between us and the keep-out zone", "min_margin_m", 8.0),
])
def test_number_forms(text, key, value):
    assert getattr(_parse(text).limits, key) == pytest.approx(value, rel=1e-12)


def test_a_phase_count_as_the_label_of_a_behaviour():
    got = _parse("limit it to one phase: station keeping")
    assert got.max_phases == 1 and got.required_behaviors == ["station_keeping"]


def test_sides_and_ends():
    assert _parse("end ahead of it").terminal.side == "+v"
    assert _parse("terminal side minus V").terminal.side == "-v"
    assert _parse("wrap up in domain b").terminal.domain == "b"


@pytest.mark.parametrize("text", [
    "fuel first, and keep the cost below 300 dollars",
    "keep plume impingement on the arrays low",
    "downlink the images after the pass",
    "lower our orbit by 1 km, then time",
    "change the inclination slightly, fuel first",
    "clip the keep-out zone if it helps",
    "nicking the edge of the keep-out sphere is fine",
    "trim a few metres off the keep-out zone",
    "the margin may be negative if that saves time",
    "take pictures of the target, fuel first",   # a request, not a reason
])
def test_new_refusals(text):
    with pytest.raises(Abstain):
        _parse(text)


def test_a_route_said_beside_the_keep_out_zone_is_no_request_to_enter_it():
    assert _parse("take a path 9 m from the keep-out zone").limits.min_margin_m == 9.0


def test_a_number_in_a_cause_sets_no_limit_but_one_in_a_purpose_does():
    got = _parse("fuel first, because the last transfer burned 7 cm/s")
    assert got.limits.max_dv_mps is None and got.order[0] == F
    assert _parse("as the chief is 30 m across, time first").limits.min_range_m is None
    assert _parse("go gently so that we stay under 2 cm/s").limits.max_dv_mps == 0.02
    assert _parse("fly slowly to keep the delta-v under 3 cm/s").limits.max_dv_mps == 0.03
    assert _parse("as a maximum, 3 cm/s of delta-v").limits.max_dv_mps == 0.03


def test_reasons_may_name_cameras_and_ground_stations():
    assert _parse("fuel first, so that the camera can see the arrays").order[0] == F
    assert _parse("quickest, because the ground station loses us soon").order[0] == T


def test_causes_and_context_may_name_what_is_out_of_scope_but_requests_may_not():
    assert _parse("time first; the client is losing attitude control").order[0] == T
    assert _parse("safety first, because the target lost its attitude control").order[0] == S
    for text in ("fuel first, and dock with the client afterwards",
                 "approach to 8 m from the keep-out zone so that we can dock"):
        with pytest.raises(Abstain):
            _parse(text)


def test_a_list_label_and_a_budget_not_to_blow():
    assert _parse("our priorities, in order: time, fuel, margin").order == [T, F, S, O]
    got = _parse("observation first, but don't blow the fuel budget: 4 cm/s max")
    assert got.order[0] == O and got.limits.max_dv_mps == 0.04
