"""The parser of words against the development gold set (its held-out parts are scored by
benchmarks/bench_intent_parse.py and recorded in docs/RESULTS.md), the units, and the
`intent` verb's output."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
from intent_words import PERIOD_S
from intent_words import parse as _parse

from intentguide.intent import Abstain
from intentguide.intent.score import load_gold, score, slots

GOLD = Path(__file__).resolve().parents[1] / "fixtures" / "intent_gold"


def test_gold_set_size_and_split():
    dev = load_gold(GOLD / "dev.jsonl", PERIOD_S)
    held = load_gold(GOLD / "heldout.jsonl", PERIOD_S)
    held2 = load_gold(GOLD / "heldout2.jsonl", PERIOD_S)
    dev2 = load_gold(GOLD / "dev2.jsonl", PERIOD_S)
    held3 = load_gold(GOLD / "heldout3.jsonl", PERIOD_S)
    assert len(held3) == 280 and sum(i.intent is None for i in held3) == 55
    held4 = load_gold(GOLD / "heldout4.jsonl", PERIOD_S)
    dev3 = load_gold(GOLD / "dev3.jsonl", PERIOD_S)
    assert len(held4) == 289 and sum(i.intent is None for i in held4) == 71
    held5 = load_gold(GOLD / "heldout5.jsonl", PERIOD_S)
    assert len(held5) == 262 and sum(i.intent is None for i in held5) == 64
    held6 = load_gold(GOLD / "heldout6.jsonl", PERIOD_S)
    dev5 = load_gold(GOLD / "dev5.jsonl", PERIOD_S)
    assert len(held6) == 226 and sum(i.intent is None for i in held6) == 56
    held7 = load_gold(GOLD / "heldout7.jsonl", PERIOD_S)
    dev6 = load_gold(GOLD / "dev6.jsonl", PERIOD_S)
    assert len(held7) == 228 and sum(i.intent is None for i in held7) == 54
    assert len(dev) + len(held) >= 300 and len(held2) == 160
    assert sum(i.intent is None for i in dev + held) >= 30
    assert sum(i.intent is None for i in held2) == 45
    assert len(dev2) >= 120 and sum(i.intent is None for i in dev2) >= 25
    dev4 = load_gold(GOLD / "dev4.jsonl", PERIOD_S)
    assert len(dev4) >= 100 and sum(i.intent is None for i in dev4) >= 20
    dev7 = load_gold(GOLD / "dev7.jsonl", PERIOD_S)
    held8 = load_gold(GOLD / "heldout8.jsonl", PERIOD_S)
    assert len(held8) == 220 and sum(i.intent is None for i in held8) == 53
    assert 60 <= len(dev7) <= 80 and sum(i.intent is None for i in dev7) >= 20
    dev8 = load_gold(GOLD / "dev8.jsonl", PERIOD_S)
    held9 = load_gold(GOLD / "heldout9.jsonl", PERIOD_S)
    assert len(held9) == 240 and sum(i.intent is None for i in held9) == 61
    assert 60 <= len(dev8) <= 80 and sum(i.intent is None for i in dev8) >= 20
    texts = [{i.text for i in part}
             for part in (dev, held, held2, dev2, held3, held4, dev3, dev4, held5, held6,
                          dev5, held7, dev6, dev7, held8, dev8, held9)]
    for k, a in enumerate(texts):
        for b in texts[k + 1:]:
            assert not a & b


@pytest.mark.parametrize("part", ["dev", "dev2", "dev4"])
def test_development_set_is_parsed(part):
    s = score(load_gold(GOLD / f"{part}.jsonl", PERIOD_S), _parse)
    assert s.exact >= 0.95, s.failures
    assert s.slot_f1 >= 0.97 and s.abstain_recall >= 0.95 and s.abstain_precision >= 0.95
    assert s.median_ms < 50.0


@pytest.mark.parametrize(("text", "key", "value"), [
    ("at most 3 cm/s", "max_dv_mps", 0.03),
    ("at most 30 mm/s", "max_dv_mps", 0.03),
    ("fuel at most 0.03", "max_dv_mps", 0.03),
    ("within 12 h", "max_tf_s", 43200.0),
    ("within 720 minutes", "max_tf_s", 43200.0),
    ("within 2 days", "max_tf_s", 172800.0),
    ("within 3 orbits", "max_tf_s", 3 * PERIOD_S),
    ("in at most 40 steps", "max_tf_steps", 40),
    ("margin at least 0.01 km", "min_margin_m", 10.0),
    ("never closer than 60 m", "min_range_m", 60.0),
    ("observe for at least 2 hours", "min_observation_steps", 8),
])
def test_units(text, key, value):
    assert getattr(_parse(text).limits, key) == pytest.approx(value, rel=1e-12)


@pytest.mark.parametrize("text", [
    "done within 12", "margin at least 3 cm/s", "fuel at most 10 m", "dock",
    "enter the keep-out zone", "fuel first and time first", "comfort first", "",
    "at least 5 cm/s of fuel",
])
def test_abstains_in_one_line(text):
    with pytest.raises(Abstain) as err:
        _parse(text)
    assert err.value.field == "intent.text" and "\n" not in str(err.value)


def test_negation_and_ordinals():
    assert _parse("fuel does not matter").order == ["time", "observation", "safety_margin",
                                                    "fuel"]
    assert _parse("time second, safety first").priority == ["safety_margin", "time"]
    assert _parse("first safety, second observation, last fuel").order == [
        "safety_margin", "observation", "time", "fuel"]


def test_deterministic():
    t = "flyby, no station keeping, end behind, within 10 hours, fuel within 5 % is a tie"
    a, b = _parse(t), _parse(t)
    assert a == b and slots(a) == slots(b) and a.text == t


def test_cli_intent_json_and_slots(cli):
    text = "safety first, then fuel; at most 3 cm/s; done within 12 hours"
    r = cli("intent", text, "--json")
    assert r.exit_code == 0, r.stderr
    got = json.loads(r.stdout)
    assert got["schema"] == "intentguide.intent/1" and got["text"] == text
    assert got["priority"] == ["safety_margin", "fuel"]
    assert got["limits"]["max_dv_mps"] == pytest.approx(0.03)
    assert got["limits"]["max_tf_s"] == 43200
    r = cli("intent", text)
    assert r.exit_code == 0 and r.stdout.startswith("understood as:")
    assert "limits.max_dv_mps: 0.03 m/s" in r.stdout


def test_cli_intent_abstains(cli):
    r = cli("intent", "dock with the target", "--json")
    assert r.exit_code == 2 and r.stdout == ""
    assert len(r.stderr.strip().splitlines()) == 1 and "dock" in r.stderr


def test_readme_intent_command(cli):
    import re
    import shlex

    readme = (Path(__file__).resolve().parents[2] / "README.md").read_text()
    line = re.search(r'^intentguide intent ".*"$', readme, re.M)
    assert line is not None
    args = shlex.split(line.group(0))[1:]
    r = cli(*args)
    assert r.exit_code == 0, r.stderr
    assert r.stdout.startswith("understood as:")
    for want in ("priority: safety_margin > fuel", "limits.max_tf_s: 43200 s",
                 "limits.max_dv_mps: 0.03 m/s"):
        assert want in r.stdout, r.stdout
