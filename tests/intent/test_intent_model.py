"""The intent file (`intentguide.intent/1`): strict validation naming the field, the
round trip, the full order, and `resolve_intent` for every front end's form."""

from __future__ import annotations

import pytest

from intentguide.errors import InputError
from intentguide.intent import INTENT_SCHEMA, Intent, resolve_intent
from intentguide.schemas import default_scenario

EXAMPLE = {"schema": INTENT_SCHEMA, "priority": ["safety_margin", "fuel"],
           "limits": {"max_tf_s": 43200, "max_tf_steps": None, "max_dv_mps": 0.03,
                      "min_margin_m": 10, "min_range_m": None, "min_observation_steps": None},
           "ties": {"fuel_rel": 0.05}, "mission": "circumnavigation",
           "terminal": {"domain": None, "side": "+v"}, "required_behaviors": [],
           "forbidden_behaviors": ["station_keeping"], "forbidden_domains": ["e"],
           "max_phases": 2, "text": "safety first, then fuel; at most 3 cm/s"}


def test_the_interfaces_example_round_trips():
    it = Intent.from_json(EXAMPLE)
    assert it.order == ["safety_margin", "fuel", "time", "observation"]
    back = it.to_json()
    assert back["limits"]["max_tf_s"] == 43200 and back["ties"] == {"fuel_rel": 0.05}
    assert Intent.from_json(back) == it
    assert list(back) == list(EXAMPLE)


@pytest.mark.parametrize(("patch", "field"), [
    ({"priority": []}, "intent.priority"),
    ({"priority": ["fuel", "fuel"]}, "intent.priority"),
    ({"priority": ["comfort"]}, "intent.priority[0]"),
    ({"limits": {"max_dv_mps": "0.03"}}, "intent.limits.max_dv_mps"),
    ({"limits": {"max_dv_mps": -1}}, "intent.limits.max_dv_mps"),
    ({"limits": {"max_tf_steps": 2.5}}, "intent.limits.max_tf_steps"),
    ({"limits": {"max_speed": 1}}, "intent.limits.max_speed"),
    ({"terminal": {"side": "up"}}, "intent.terminal.side"),
    ({"terminal": {"domain": "e", "side": "+v"}}, "intent.terminal"),
    ({"forbidden_behaviors": ["station_keeping"], "required_behaviors": ["station_keeping"]},
     "intent.forbidden_behaviors"),
    ({"forbidden_domains": ["f"]}, "intent.forbidden_domains[0]"),
    ({"max_phases": 0}, "intent.max_phases"),
    ({"mission": "docking"}, "intent.mission"),
    ({"schema": "intentguide.intent/2"}, "intent.schema"),
    ({"extra": 1}, "intent.extra"),
])
def test_bad_fields_are_named(patch, field):
    with pytest.raises(InputError) as err:
        Intent.from_json({**EXAMPLE, **patch})
    assert err.value.field == field
    assert "\n" not in str(err.value)


def test_schema_is_required():
    d = dict(EXAMPLE)
    del d["schema"]
    with pytest.raises(InputError, match="intent.schema"):
        Intent.from_json(d)


def test_resolve_every_form():
    sc = default_scenario()
    assert resolve_intent(None, sc).order == sc.intent
    order = ["fuel", "time", "observation", "safety_margin"]
    assert resolve_intent("fuel,time,observation,safety_margin", sc).order == order
    assert resolve_intent(order, sc).order == order
    assert resolve_intent(order, sc).is_plain()
    assert resolve_intent(EXAMPLE, sc).limits.max_dv_mps == 0.03
    got = resolve_intent({"text": "at most 3 cm/s, fuel first"}, sc)
    assert got.limits.max_dv_mps == pytest.approx(0.03) and got.priority == ["fuel"]
    with pytest.raises(InputError, match="permutation"):
        resolve_intent("fuel,time", sc)
    with pytest.raises(InputError) as err:
        resolve_intent({"text": "dock with the target"}, sc)
    assert err.value.field == "intent.text"
    with pytest.raises(InputError, match="intent"):
        resolve_intent(3, sc)


def test_formats_example_is_a_valid_intent_file():
    import json
    import re
    from pathlib import Path

    text = (Path(__file__).resolve().parents[2] / "docs" / "FORMATS.md").read_text()
    block = re.search(r"```json\n(\{\"schema\": \"intentguide.intent/1\".*?)```", text, re.S)
    assert block is not None
    it = Intent.from_json(json.loads(block.group(1)))
    assert it == Intent.from_json(EXAMPLE | {"text": it.text})
