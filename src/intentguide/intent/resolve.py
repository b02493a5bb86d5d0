"""One reader of an intent for every front end (`resolve_intent`): a metric order (the
command line's `--intent a,b,c,d`, a list, the scenario's), an intent object
(`intentguide.intent/1`) or `{"text": "..."}` (the parser, `parse.parse_text`)."""

from __future__ import annotations

from collections.abc import Mapping
from typing import TYPE_CHECKING, Any

from ..errors import InputError
from ..scenario.context import ScenarioContext
from ..schemas import Scenario, read_json
from ..vocab import METRICS
from .limits import allowed_answers, with_mission
from .model import Intent, plain_intent

if TYPE_CHECKING:  # the parser (its lexicon's regular expressions, 0.1 s) is imported
    from .parse import Parsed  # where words are parsed, not by every plan


def metric_order(value: str | list[str] | None, scenario: Scenario) -> list[str]:
    """A permutation of the four metrics from `a,b,c,d` or a list, else the scenario's
    intent; InputError `intent` if neither, or if it is not a permutation."""
    if value is None:
        if scenario.intent is None:
            raise InputError("intent", f"is required: the scenario has no intent (give a "
                             f"permutation of {','.join(METRICS)})")
        return list(scenario.intent)
    text = ",".join(value) if isinstance(value, list) else value
    names = [m.strip() for m in text.split(",")]
    if sorted(names) != sorted(METRICS):
        raise InputError("intent", f"expected a permutation of {','.join(METRICS)}, "
                         f"got {text!r}")
    return names


def scenario_units(scenario: Scenario) -> tuple[float, float]:
    """(chief period [s], dt [s]) of a scenario: the units of orbits and of observation
    times in words."""
    return ScenarioContext.of(scenario).period_s, float(scenario.dt_s)


def parse_for(text: str, scenario: Scenario) -> Parsed:
    """`parse.parse_text` with the scenario's chief period and dt."""
    from .parse import parse_text

    return parse_text(text, *scenario_units(scenario))


def resolve_intent(value: Any, scenario: Scenario) -> Intent:
    """The intent of what a front end was given (module docstring); None: the scenario's
    metric order. InputError naming the field (`intent`, `intent.limits.max_dv_mps`,
    `intent.text` when the parser abstains)."""
    if value is None or isinstance(value, str):
        return plain_intent(metric_order(value, scenario))
    if isinstance(value, list):
        if not all(isinstance(m, str) for m in value):
            raise InputError("intent", "expected a list of metric names")
        return plain_intent(metric_order(value, scenario))
    if isinstance(value, Mapping):
        if set(value) == {"text"}:
            if not isinstance(value["text"], str):
                raise InputError("intent.text", "expected a string")
            return parse_for(value["text"], scenario).intent
        return Intent.from_json(value)
    raise InputError("intent", "expected a list of metric names, an intent object or "
                     "{\"text\": \"...\"}")


def front_end_intent(order: str | None, file: str | None, text: str | None,
                     scenario: Scenario) -> tuple[list[str], Intent | None, list[str]]:
    """(metric order, intent file or None, understood-as lines) of the command line's
    three forms, at most one given: a metric order (None: the scenario's; the intent is
    then None and the decision exactly the lexicographic one), an intent file, words."""
    if file is not None:
        wanted = Intent.from_json(read_json(file, "intent_file"))
        check_rules(wanted, scenario)
        return wanted.order, wanted, []
    if text is not None:
        parsed = parse_for(text, scenario)
        check_rules(parsed.intent, scenario)
        return parsed.intent.order, parsed.intent, parsed.understood
    return metric_order(order, scenario), None, []


def check_rules(wanted: Intent, scenario: Scenario) -> None:
    """InputError now when the intent's rules leave no admissible answer for the scenario
    (`limits.allowed_answers`, what the decision would refuse), before anything is
    printed or solved."""
    if wanted.restricts_plans():
        allowed_answers(with_mission(scenario, wanted), wanted)


def request_intent(value: Mapping[str, Any], scenario: Scenario
                   ) -> tuple[list[str], Intent, list[str]]:
    """(metric order, intent, understood-as lines) of an API body's `intent` object: an
    intent file's object, or `{"text": "..."}` (the parser; its lines)."""
    if isinstance(value, Mapping) and set(value) == {"text"} \
            and isinstance(value["text"], str):
        parsed = parse_for(value["text"], scenario)
        return parsed.intent.order, parsed.intent, parsed.understood
    wanted = resolve_intent(value, scenario)
    return wanted.order, wanted, []


def parse_answer(body: Any, scenario: Scenario) -> dict[str, Any]:
    """The answer of the API's `/api/intent`: `{"intent": <the intent object>, "understood":
    [lines]}` of a body `{"text": "...", "scenario": ... (optional)}`; InputError
    `intent.text` when the parser abstains."""
    if not isinstance(body, Mapping):
        raise InputError("body", "expected a JSON object {\"text\": \"...\"}")
    for k in body:
        if k not in ("text", "scenario"):
            raise InputError(str(k), "unknown field (expected text, scenario)")
    if not isinstance(body.get("text"), str):
        raise InputError("text", "is required: the intent in words (a string)")
    parsed = parse_for(body["text"], scenario)
    return {"intent": parsed.intent.to_json(), "understood": parsed.understood}
