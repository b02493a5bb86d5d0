"""The operator's intent: the `intentguide.intent/1` file (`model`), its reader for every
front end (`resolve`), the parser of words (`parse`), the gold-set scoring (`score`) and
what it means for the admissible answers and the evaluated plans (`limits`)."""

from .model import INTENT_SCHEMA, Intent, Limits, Terminal, Ties, plain_intent
from .parse import Abstain, Parsed, parse_text
from .resolve import metric_order, parse_for, resolve_intent

__all__ = ["INTENT_SCHEMA", "Abstain", "Intent", "Limits", "Parsed", "Terminal", "Ties",
           "metric_order", "parse_for", "parse_text", "plain_intent", "resolve_intent"]
