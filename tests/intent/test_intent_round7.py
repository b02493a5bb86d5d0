"""The parser of words on the phrasing classes of its seventh round: a word out of scope
said only as the purpose, context, past, what is left for later, a part of the target
looked at or the time of an event; enumerations and ticket numbers as labels; a side and a
domain with the V-bar axis between, "come out", "end state:", "centred on", a motion "to
-V-bar" that "ends there"; no waypoint in a domain; the target in a sensor's reach and "N of
them"; "from target", "to spare", "clear of the chief by"; "anything except", "second only
to", the deadline or the keep-out zone ranked alone, a condition as a clause of its own,
"do not need to", a tie band's comparator; "put X in there", "nothing else", a fly-around,
"the ducking behaviours"; light aimed at and the time of something else as unknown
metrics. Each class keeps its refusals (the out-of-scope requests themselves,
contradictions, unknown metrics and domains, bare times, wrong unit kinds, entering the
keep-out zone)."""

from __future__ import annotations

import pytest
from intent_words import PERIOD_S, F, O, S, T
from intent_words import abstains as _abstains
from intent_words import parse as _parse


# --- words out of scope only as purpose, context, past, later, a part, an event -------
@pytest.mark.parametrize(("text", "order"), [
    ("Hold the client in view for at least 11 steps, for the survey photographs.", None),
    ("We topped up the tanks last week, so fuel is not a concern; observation first.",
     [O, T, S, F]),
    ("Their robots already serviced the probe; the margin first.", [S]),
    ("Capture is a job for the next mission; cheapest first.", [F]),
    ("Deorbiting it will be someone else's problem; time first.", [T]),
    ("Detumbling can wait. Safety first.", [S]),
    ("Watch the grapple fixture closely, observation first.", [O]),
])
def test_words_out_of_scope_as_context_refuse_nothing(text, order):
    got = _parse(text)
    if order is not None:
        assert got.priority == order
    else:
        assert got.limits.min_observation_steps == 11


def test_a_sensor_needs_and_an_event_before_the_station():
    got = _parse("The camera needs the chief in the frame for at least 14 steps; fuel second.")
    assert got.limits.min_observation_steps == 14 and got.priority == [O, F]
    got = _parse("We have a link with the ground station in 4 hours, so the plan must be "
                 "done before then; fuel first.")
    assert got.priority == [F] and got.limits.max_tf_s == pytest.approx(14400)


@pytest.mark.parametrize("text", [
    "We would like the client serviced, fuel first.",
    "Get the chief captured on this pass.",
    "Docking should happen next orbit.",
    "Berthing comes later in the plan.",
    "Our camera must point at the chief.",
])
def test_asked_for_or_in_this_plan_is_no_context(text):
    _abstains(text, "out of scope")


@pytest.mark.parametrize("text", [
    "They repaired it last spring.",
    "Capture can wait.",
    "For the mosaic photographs.",
])
def test_context_alone_places_nothing(text):
    _abstains(text, "could not place")


@pytest.mark.parametrize("text", [
    "Capture the chief after the flyby.",
    "Grapple it, fuel first.",
    "Take photographs of the client.",
    "Berthing is next.",
    "We docked last time; dock again today.",
    "Point the camera at the chief, for the survey.",
    "Contact the ground station after the pass.",
])
def test_requests_out_of_scope_still_abstain(text):
    _abstains(text, "out of scope")


# --- labels ---------------------------------------------------------------------------
@pytest.mark.parametrize(("text", "order"), [
    ("Ticket #5512: the margin first", [S]),
    ("Change request 42: time first", [T]),
    ("Plan for Monday (1) fuel first (2) end ahead of the target", [F]),
    ("Item 2) observation above all", [O]),
])
def test_enumerations_and_ticket_numbers_are_labels(text, order):
    assert _parse(text).priority == order


def test_a_label_keeps_the_limits_and_refusals_after_it():
    got = _parse("Ops note #7: at most 6 orbits, fuel first")
    assert got.limits.max_tf_s == pytest.approx(6 * PERIOD_S)
    _abstains("Ticket #61: be done by 13:20", "time")
    _abstains("Req 9: margin at most 4 hours", "time where a margin")


# --- terminal: side and domain, come out, end state, centred, "ends there" ----------
@pytest.mark.parametrize(("text", "side", "domain"), [
    ("Park ahead of the target, on the V-bar axis, in domain c.", "+v", "c"),
    ("Wrap up the circumnavigation on the -V-bar side, in region e.", "-v", "e"),
    ("Emerge behind the chief on the -V-bar axis in domain d.", "-v", "d"),
    ("Final position: -V-bar side.", "-v", None),
    ("Terminal point = ahead of the client", "+v", None),
    ("finish centred on the target", "center", None),
    ("It travels from behind the chief to in front of it and stops there.", "+v", None),
    ("Swing round to the +V-bar side, then settle there.", "+v", None),
])
def test_the_end_in_more_words(text, side, domain):
    got = _parse(text)
    assert got.terminal.side == side and got.terminal.domain == domain


def test_the_end_keeps_its_mission():
    got = _parse("Conclude the flyby ahead of the chief, in domain b.")
    assert got.mission == "flyby" and got.terminal.domain == "b"


@pytest.mark.parametrize(("text", "why"), [
    ("End ahead of the target, on the V-bar axis, in domain e.", "contradiction"),
    ("Finish behind it, in domain z.", "unknown domain"),
])
def test_the_end_keeps_its_refusals(text, why):
    _abstains(text, why)


# --- forbidden domains: no waypoint in -------------------------------------------------
@pytest.mark.parametrize(("text", "domains"), [
    ("no waypoints in c or d", ["c", "d"]),
    ("Never place a node inside domain b.", ["b"]),
    ("We want no stops in region a, please.", ["a"]),
    ("Without any waypoint in e, at most 3 cm/s.", ["e"]),
    ("Steer clear of the V-bar axis (domains c and e).", ["c", "e"]),
    ("No waypoints on the V-bar; time first.", ["c", "e"]),
])
def test_no_waypoint_in_a_domain(text, domains):
    assert _parse(text).forbidden_domains == domains


def test_no_waypoint_keeps_its_refusals():
    _abstains("no waypoints in domain x", "unknown domain")
    _abstains("no waypoint in d, and end in domain d", "contradiction")


# --- observation, range and margin ----------------------------------------------------
@pytest.mark.parametrize(("text", "steps"), [
    ("Keep the target within range of our sensor for at least 13 steps.", 13),
    ("The client in the field of view for 21 steps or more.", 21),
    ("At most 70 steps, at least 15 of them with the chief in sight.", 15),
])
def test_the_target_in_view_in_more_words(text, steps):
    assert _parse(text).limits.min_observation_steps == steps


@pytest.mark.parametrize(("text", "key", "value"), [
    ("stay >= 75 m from client", "min_range_m", 75.0),
    ("keep clear of the target by 45 m at least", "min_range_m", 45.0),
    ("Respect the keep-out zone with 6 m to spare.", "min_margin_m", 6.0),
    ("Avoid the keep-out zone with 4 m of headroom.", "min_margin_m", 4.0),
])
def test_range_and_margin_in_more_words(text, key, value):
    assert getattr(_parse(text).limits, key) == pytest.approx(value)


@pytest.mark.parametrize(("text", "why"), [
    ("Keep the chief in frame for at least 30 m.", "where an observation"),
    ("Cross the keep-out zone with 2 m to spare.", "keep-out zone"),
    ("stay >= 3 hours from target", "where a range"),
])
def test_range_margin_and_view_keep_their_refusals(text, why):
    _abstains(text, why)


def test_a_speed_to_spare_is_fuel():
    assert _parse("delta-v: 4 cm/s to spare").limits.max_dv_mps == pytest.approx(0.04)


# --- ranks ----------------------------------------------------------------------------
@pytest.mark.parametrize(("text", "order"), [
    ("Inspecting the client outranks everything except safety.", [S, O]),
    ("Cheapness matters more than anything but the view.", [O, F]),
    ("Fuel is second only to the margin.", [S, F]),
    ("The deadline matters the most; after it, the margin.", [T, S]),
    ("Keep-out zone first, then the view.", [S, O]),
    ("Time first; after that, staying well clear of it.", [T, S]),
    ("We do not mind the delta-v as long as we see the client well.", [O, T, S, F]),
    ("We do not need to watch the target; quickly and safely, in that order.", [T, S, F, O]),
    ("Least time, where durations under 4 percent apart count as equal, then fuel.",
     [T, F]),
])
def test_ranks_in_more_words(text, order):
    assert _parse(text).priority == order


@pytest.mark.parametrize(("text", "why"), [
    ("Time matters more than anything except time.", "contradiction"),
    ("Fuel is more important than anything except the radiation dose.", "unknown metric"),
    ("Observation is second only to observation.", "contradiction"),
])
def test_ranks_keep_their_refusals(text, why):
    _abstains(text, why)


# --- behaviours and missions ----------------------------------------------------------
def test_behaviours_put_in_and_nothing_else():
    assert _parse("Throw a station_keeping in there somewhere.").required_behaviors == [
        "station_keeping"]
    got = _parse("Fly shrink_rn then expand_rn, nothing else.")
    assert got.required_behaviors == ["shrink_rn", "expand_rn"]
    _abstains("Put expand_rn in there somewhere; expand_rn is forbidden.", "contradiction")


def test_a_fly_around_and_the_ducking_behaviours():
    assert _parse("A fly-around of the client, please.").mission == "circumnavigation"
    got = _parse("Ban both ducking behaviours: ducking_plus_v and ducking_minus_v.")
    assert got.mission is None
    assert got.forbidden_behaviors == ["ducking_plus_v", "ducking_minus_v"]


# --- unknown metrics: light aimed at, the time of something else ---------------------
@pytest.mark.parametrize("text", [
    "Maximise the time the star tracker spends in shadow.",
    "Minimise the time the radiator faces the sun.",
    "Best illumination of the client, then fuel.",
    "Optimise the lighting on the chief.",
])
def test_light_and_other_times_are_unknown_metrics(text):
    _abstains(text, "unknown metric")


def test_the_sun_as_context_and_the_time_in_view_stay():
    got = _parse("Stay out of d, because the sun is in that direction; fuel first.")
    assert got.forbidden_domains == ["d"] and got.priority == [F]
    assert _parse("minimise the time the transfer takes").priority == [T]


# --- more of the same families: an instrument's state, an event of imaging, step labels,
# a cap after the number, "the region behind", "X and Y are out" ----------------------
@pytest.mark.parametrize(("text", "order"), [
    ("The client's camera has failed, so observation does not matter.", [F, T, S, O]),
    ("After the imaging campaign ends, the fastest plan please.", [T]),
    ("Our photographers want the chief in view; observation first.", [O]),
])
def test_an_instrument_or_an_imaging_event_as_context(text, order):
    assert _parse(text).priority == order


def test_an_instrument_given_an_order_stays_out_of_scope():
    _abstains("The camera is to be slewed toward the chief.", "out of scope")


def test_numbered_steps_and_points_are_labels():
    got = _parse("Step 1: circumnavigation. Step 2: finish behind the chief.")
    assert got.mission == "circumnavigation" and got.terminal.side == "-v"
    assert _parse("Point 2: time first").priority == [T]
    assert _parse("at least 12 steps in view").limits.min_observation_steps == 12


def test_a_cap_the_region_behind_and_names_that_are_out():
    assert _parse("fuel budget 2 cm/s, firm ceiling").limits.max_dv_mps == pytest.approx(0.02)
    assert _parse("Avoid the area ahead of the chief completely.").forbidden_domains == [
        "b", "c"]
    got = _parse("expand_rn and shrink_rn are out; fuel first")
    assert got.forbidden_behaviors == ["expand_rn", "shrink_rn"]
    assert _parse("shrink_rn is out of the question").forbidden_behaviors == ["shrink_rn"]


# --- a berth given, eyes on the target, what nothing beats, an exception in more words --
@pytest.mark.parametrize(("text", "key", "value"), [
    ("Give the keep-out zone a generous berth of at least 9 m.", "min_margin_m", 9.0),
    ("give the client an 80 m berth", "min_range_m", 80.0),
])
def test_a_berth_given_is_a_margin_or_a_range(text, key, value):
    assert getattr(_parse(text).limits, key) == pytest.approx(value)


def test_a_wide_berth_ranks_the_margin_and_berthing_stays_out_of_scope():
    assert _parse("Give the client a wide berth; then time.").priority == [S, T]
    _abstains("Berth the chaser with the client.", "out of scope")


def test_eyes_on_the_target_what_nothing_beats_and_a_long_exception():
    assert _parse("Keep eyes on the chief for 12 steps.").limits.min_observation_steps == 12
    assert _parse("Nothing beats a short flight; fuel second.").priority == [T, F]
    assert _parse("The view over everything except the keep-out margin.").priority == [S, O]
    _abstains("Nothing beats the radiation dose.", "unknown metric")


# --- the time the target is seen is observation, the time of something else unknown ---
@pytest.mark.parametrize("text", [
    "Maximise the time the client is in view.",
    "We want more time spent close to the chief.",
    "The time we spend watching the target matters most.",
])
def test_the_time_the_target_is_seen_is_observation(text):
    assert _parse(text).priority == [O]


def test_the_time_of_flight_and_of_something_else_stay_apart():
    assert _parse("Minimise the time the transfer takes, then fuel.").priority == [T, F]
    _abstains("Maximise the time the battery stays charged.", "unknown metric")


# --- the end and forbidden domains in more words; a denied mission -------------------
@pytest.mark.parametrize(("text", "side", "domain"), [
    ("The final waypoint lies in domain d.", None, "d"),
    ("Arrival position: region b, ahead of the client.", "+v", "b"),
    ("Loop around the client and return to domain a.", None, "a"),
    ("fuel first (finish in e)", None, "e"),
])
def test_the_end_said_with_a_place_noun_or_a_return(text, side, domain):
    got = _parse(text)
    assert got.terminal.side == side and got.terminal.domain == domain


@pytest.mark.parametrize(("text", "domains"), [
    ("Stay out of regions d and e (the ones behind the client).", ["d", "e"]),
    ("avoid domain b (ahead of the chief)", ["b"]),
    ("Never cut through domain a.", ["a"]),
    ("No waypoints behind the chief, please.", ["d", "e"]),
    ("End in domain a; exclude c.", ["c"]),
])
def test_forbidden_domains_in_more_words(text, domains):
    assert _parse(text).forbidden_domains == domains


def test_a_denied_mission_sets_none():
    got = _parse("Not a circumnavigation; a flyby ending ahead.")
    assert got.mission == "flyby" and got.terminal.side == "+v"
    assert _parse("Avoid ducking under the chief; time first.").mission is None
    _abstains("Forbid a circumnavigation.", "could not place")
    _abstains("exclude domain g", "unknown domain")


# --- mail and chat forms: a slow pace, "close behind", a summary label, "stay clear",
# someone kept out of a domain, a verb of asking before a metric ----------------------
@pytest.mark.parametrize(("text", "order"), [
    ("Fly nice and slow, and cheap.", [F, O, S, T]),
    ("Observation first, with fuel close behind.", [O, F]),
    ("TL;DR: safe, then fast.", [S, T]),
    ("The array is fragile, so keep well clear.", [S]),
    ("The science lead requests time first.", [T]),
    ("Cheapest plan; we have no firm deadline.", [F]),
])
def test_mail_and_chat_forms(text, order):
    assert _parse(text).priority == order


def test_someone_kept_out_of_a_domain():
    assert _parse("Ops want the chaser out of domain b.").forbidden_domains == ["b"]
    _abstains("Keep us out of domain k.", "unknown domain")
    _abstains("The science lead requests the radiation dose first.", "unknown metric")


def test_the_end_said_close_or_well_to_a_side():
    assert _parse("Finish close behind the client.").terminal.side == "-v"
    assert _parse("End well ahead of the chief, fuel first.").terminal.side == "+v"


# --- units: one of a unit as a word, a comparator before the unit, foreign units abstain
def test_one_of_a_unit_and_a_comparator_before_the_unit():
    got = _parse("Hold the delta-v below a centimetre per second.")
    assert got.limits.max_dv_mps == pytest.approx(0.01)
    got = _parse("We want 18 or more steps of observation.")
    assert got.limits.min_observation_steps == 18
    assert _parse("Stay 2 or more km from the client.").limits.min_range_m == pytest.approx(2000)


@pytest.mark.parametrize("text", [
    "Spend no more than 3 kg of propellant.",
    "Keep a margin of at least 10 feet.",
    "Stay 2 miles from the chief.",
    "Use at most 4 litres of fuel.",
    "Keep the closing speed under 1 knot.",
])
def test_a_number_in_a_foreign_unit_abstains(text):
    _abstains(text, "unit the intent file does not use")


# --- behaviours: where in the sequence, a wish, left out, "don't bother with" ---------
@pytest.mark.parametrize(("text", "required", "forbidden"), [
    ("Start with a shrink_rn, end with station_keeping.", ["shrink_rn", "station_keeping"],
     []),
    ("The plan should open with drift_minus_v.", ["drift_minus_v"], []),
    ("We want expand_rn as the final phase.", ["expand_rn"], []),
    ("ducking_minus_v in the middle would be nice.", ["ducking_minus_v"], []),
    ("Only drift_plus_v and station_keeping.", ["drift_plus_v", "station_keeping"], []),
    ("Everything but expand_rn is fine.", [], ["expand_rn"]),
    ("Leave shrink_rn out of the plan.", [], ["shrink_rn"]),
    ("drift_minus_v is not welcome.", [], ["drift_minus_v"]),
    ("Never bother with ducking_plus_v.", [], ["ducking_plus_v"]),
])
def test_behaviours_in_more_words(text, required, forbidden):
    got = _parse(text)
    assert got.required_behaviors == required and got.forbidden_behaviors == forbidden


def test_behaviours_keep_their_refusals():
    _abstains("Begin with expand_rn; expand_rn is not welcome.", "contradiction")
    _abstains("End with drift_plus_v or drift_minus_v.", "choice")


# --- a clause of reasons: a foreign unit or the V-bar said there sets nothing --------
def test_a_clause_of_reasons_with_a_foreign_unit_or_the_v_bar_sets_nothing():
    got = _parse("Time first, because the array is tilted 20 degrees off the V-bar.")
    assert got.priority == [T] and got.forbidden_domains == []
    assert _parse("Due to glare, keep off the V-bar.").forbidden_domains == ["c", "e"]
    _abstains("The tank holds 35 kg; at most 35 kg please.", "unit the intent file")
