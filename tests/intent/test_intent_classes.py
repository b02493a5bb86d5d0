"""The parser of words on the phrasing classes of its second round: reasons, hedges and
context that refuse nothing, tie bands said beside their metric or in the clause before,
chained and elliptic reversals, "secondary to", "matters least", domains and sides said
without a verb, behaviours answered yes / no / fine, phase counts, number forms, and the
refusals that remain (a request for an action, passing close, opposite ranks, a bare list
item, an unplaced number, negation or side word)."""

from __future__ import annotations

import pytest
from intent_words import F, O, S, T
from intent_words import parse as _parse

from intentguide.intent import Abstain
from intentguide.intent.lexicon import normalise


@pytest.mark.parametrize(("text", "order"), [
    ("margin first, because the client's radiators are brittle", [S, F, T, O]),
    ("cheapest, so that the extended mission can still happen", [F, T, O, S]),
    ("observe first since the lighting is poor after noon", [O, F, T, S]),
    ("As the client requested, time first.", [T, F, O, S]),
    ("quickest, so that the ground can still see us at the end", [T, F, O, S]),
    ("I suppose safety first, if that works for everyone", [S, F, T, O]),
    ("maybe fuel first, I'm not entirely sure, then time", [F, T, O, S]),
    ("The client is an old navigation satellite. Time first.", [T, F, O, S]),
    ("fuel first; the operators are nervous this week", [F, T, O, S]),
    ("keep propellant low, within reason", [F, T, O, S]),
    ("fuel first, and keep it neat", [F, T, O, S]),
])
def test_reasons_hedges_and_context_refuse_nothing(text, order):
    assert _parse(text).order == order


@pytest.mark.parametrize(("text", "order", "band"), [
    ("time within 6 % counts as equal, then observation", [T, O, F, S], {"time_rel": 0.06}),
    ("Safety, with 4 percent treated as equal, then fuel.", [S, F, T, O],
     {"safety_margin_rel": 0.04}),
    ("observation first with a 12% band, then time", [O, T, F, S], {"observation_rel": 0.12}),
    ("fuel first; if two plans' clearances differ by under 9 %, take the safer one",
     [F, S, T, O], {"safety_margin_rel": 0.09}),
    ("time first but ignore time differences under 7%, then fuel", [T, F, O, S],
     {"time_rel": 0.07}),
    ("rank by time, call it even within 0.2 relative, then fuel", [T, F, O, S],
     {"time_rel": 0.2}),
    ("observation first; observation values within a tenth of the best are tied",
     [O, F, T, S], {"observation_rel": 0.1}),
    ("do not split hairs on fuel: within 3 percent is the same. Then time.", [F, T, O, S],
     {"fuel_rel": 0.03}),
    ("a 5 % tolerance on time", [F, T, O, S], {"time_rel": 0.05}),   # a band ranks nothing
    ("a relative tolerance of 0.2 on observation", [F, T, O, S], {"observation_rel": 0.2}),
])
def test_tie_bands_keep_their_metric_rank(text, order, band):
    got = _parse(text)
    assert got.order == order
    assert {k: v for k, v in got.ties.model_dump().items() if v} == pytest.approx(band)


@pytest.mark.parametrize(("text", "order"), [
    ("time is secondary to observation", [O, T, F, S]),
    ("fuel is second to time", [T, F, O, S]),
    ("rank fuel below safety, and safety below time", [T, S, F, O]),
    ("Put time ahead of fuel but behind observation.", [O, T, F, S]),
    ("safety matters least", [F, T, O, S]),
    ("time counts the least", [F, O, S, T]),
    ("observation is the least of my worries; be quick", [T, F, S, O]),
    ("the most important is time, the second most important is safety", [T, S, F, O]),
    ("use fuel freely, but keep the clearance big", [S, T, O, F]),
    ("time: whatever. safety: as high as possible.", [S, F, O, T]),
    ("whatever is cheapest", [F, T, O, S]),
    ("obs > time", [O, T, F, S]),
    ("maximise the separation from the chief", [S, F, T, O]),
    ("observation is our lowest concern", [F, T, S, O]),
    ("nothing matters but safety", [S, F, T, O]),
    ("time and observation, but observation is the top priority", [O, T, F, S]),
    ("fuel first, the review board is watching", [F, T, O, S]),
])
def test_priority_forms(text, order):
    assert _parse(text).order == order


@pytest.mark.parametrize(("text", "want"), [
    ("end behind, in domain e", {"terminal": {"domain": "e", "side": "-v"}}),
    ("domain a banned", {"forbidden_domains": ["a"]}),
    ("DOMAINS B AND C OFF LIMITS", {"forbidden_domains": ["b", "c"]}),
    ("stay off the +V-bar axis", {"forbidden_domains": ["c"]}),
    ("keep off the minus V-bar axis", {"forbidden_domains": ["e"]}),
    ("never go ahead of the target", {"forbidden_domains": ["b", "c"]}),
    ("do not wander behind the chief at all", {"forbidden_domains": ["d", "e"]}),
    ("+V-bar end", {"terminal": {"domain": None, "side": "+v"}}),
    ("on the -V-bar side at the end", {"terminal": {"domain": None, "side": "-v"}}),
    ("ahead of the chief at the end", {"terminal": {"domain": None, "side": "+v"}}),
    ("go all the way around the target", {"mission": "circumnavigation"}),
    ("shrink rn must not be used; expand rn is fine",
     {"forbidden_behaviors": ["shrink_rn"], "required_behaviors": []}),
    ("drift minus v: yes. ducking plus v: no.",
     {"required_behaviors": ["drift_minus_v"], "forbidden_behaviors": ["ducking_plus_v"]}),
    ("a single phase only", {"max_phases": 1}),
    ("one phase, and it must be station keeping",
     {"max_phases": 1, "required_behaviors": ["station_keeping"]}),
    ("do not use more than two phases", {"max_phases": 2}),
    ("phases: at most 3", {"max_phases": 3}),
    ("keep 50 m between us and the chief", {"limits": {"min_range_m": 50.0}}),
    ("no waypoints anywhere near domain c", {"forbidden_domains": ["c"]}),
    ("finish in the centre, domain a", {"terminal": {"domain": "a", "side": "center"}}),
    ("the terminal point must lie in domain e", {"terminal": {"domain": "e", "side": None}}),
    ("drift plus v: allowed. shrink rn: forbidden.",
     {"forbidden_behaviors": ["shrink_rn"], "required_behaviors": []}),
])
def test_domains_sides_behaviours_phases(text, want):
    got = _parse(text).to_json()
    got["limits"] = {k: v for k, v in got["limits"].items() if v is not None}
    assert {k: got[k] for k in want} == want


@pytest.mark.parametrize(("text", "key", "value"), [
    ("fuel no more than .04 m/s", "max_dv_mps", 0.04),
    ("clearance of at least 25 m as the target tumbles", "min_margin_m", 25.0),
])
def test_number_forms(text, key, value):
    assert _parse(text).limits.given() == {key: pytest.approx(value, rel=1e-12)}


def test_normalise_second_round():
    assert normalise("within .5 orbits") == "within 0.5 orbits"
    assert normalise("even within 0.05 relative") == "even within 5 percent"
    assert normalise("a tenth of the best") == "10 percent of the best"


@pytest.mark.parametrize(("text", "why"), [
    ("fuel first, then point the antenna at the sun", "out of scope"),
    ("safety first and please release the cubesat", "out of scope"),
    ("could you switch the transponder off", "out of scope"),
    ("fly past 4 m from the chief", "keep-out"),
    ("fuel over time, time over fuel", "contradiction"),
    ("fuel, humidity, time", "could not place"),
    ("minimise fuel, then maximise the data rate", "unknown metric"),
    ("fuel first, and 12 please", "which limit"),
    ("time first, not", "what it denies"),
    ("safety first, ahead", "where should the plan end"),
    ("the chief is an old satellite", "could not place"),
    ("How much time do we have left?", "question"),
    ("move us to a graveyard orbit, fuel first", "out of scope"),
    ("let the clearance drop below zero to save time", "keep-out"),
    ("lowest peak acceleration, then time", "unknown metric"),
])
def test_what_still_abstains(text, why):
    with pytest.raises(Abstain, match=why) as err:
        _parse(text)
    assert "\n" not in str(err.value)


def test_deterministic_and_fast():
    import time

    text = ("Safety first, because the arrays are delicate; fuel within 5 % counts as equal, "
            "at most 3 cm/s, done within 12 hours, end behind, in domain d.")
    t0 = time.perf_counter()
    got = [_parse(text).to_json() for _ in range(20)]
    assert (time.perf_counter() - t0) / 20 < 0.05
    assert all(g == got[0] for g in got)
