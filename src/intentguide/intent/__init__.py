"""The operator's intent: the `intentguide.intent/1` file (`model`), its reader for every
front end (`resolve`), the parser of words (`parse`), the gold-set scoring (`score`) and
what it means for the admissible answers and the evaluated plans (`limits`).

The names are loaded when first asked for: importing a submodule (`intent.limits`, as
every plan does) does not import the parser, whose lexicon compiles some hundred regular
expressions (about 0.1 s of a `plan` run that parses no words)."""

from __future__ import annotations

from importlib import import_module
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from .model import INTENT_SCHEMA, Intent, Limits, Terminal, Ties, plain_intent
    from .parse import Abstain, Parsed, parse_text
    from .resolve import metric_order, parse_for, resolve_intent

_WHERE = {"INTENT_SCHEMA": "model", "Intent": "model", "Limits": "model",
          "Terminal": "model", "Ties": "model", "plain_intent": "model",
          "Abstain": "parse", "Parsed": "parse", "parse_text": "parse",
          "metric_order": "resolve", "parse_for": "resolve", "resolve_intent": "resolve"}

__all__ = ["INTENT_SCHEMA", "Abstain", "Intent", "Limits", "Parsed", "Terminal", "Ties",
           "metric_order", "parse_for", "parse_text", "plain_intent", "resolve_intent"]


def __getattr__(name: str) -> Any:
    if name not in _WHERE:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    value = getattr(import_module(f".{_WHERE[name]}", __name__), name)
    globals()[name] = value
    return value
