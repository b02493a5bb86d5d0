"""What the parser-of-words tests share: the default scenario's units (the chief period
and dt that orbits and observation steps are read in), the metric names and a parse."""

from __future__ import annotations

import pytest

from intentguide.intent import Abstain, parse_text
from intentguide.intent.model import Intent
from intentguide.intent.resolve import scenario_units
from intentguide.schemas import default_scenario

PERIOD_S, DT_S = scenario_units(default_scenario())
F, T, O, S = "fuel", "time", "observation", "safety_margin"


def parse(text: str) -> Intent:
    """The intent the parser reads from `text` in the default scenario's units."""
    return parse_text(text, PERIOD_S, DT_S).intent


def abstains(text: str, why: str) -> None:
    """The parser refuses `text` with a message matching `why`."""
    with pytest.raises(Abstain, match=why):
        parse(text)
