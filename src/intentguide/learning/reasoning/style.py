"""Style rules of the one-sentence reason and the paper's metric extraction.

Sources (paper supplement, "LLM prompts"):
- annotation prompt, "Reasoning style constraints": exactly one short sentence, no
  candidate ids or names, none of the comparative/superlative words and ranking symbols
  in `FORBIDDEN_WORDS`, probabilistic phrasing;
- metric-extraction prompt: up to two metrics in order of appearance, found by the
  keywords of `METRIC_KEYWORDS`. The paper does this with GPT-4o-mini; here it is the
  literal substring search the prompt describes (case-insensitive), so a keyword inside
  another word counts ("sometimes" mentions time): writers of reasons must avoid that.

Also a project rule (`REASON_CHARS`): a reason is printable ASCII without '"', '\\', '<'
and '>', so that it is a JSON string as it stands and the constrained decoder can keep it
identical in the think block and in the JSON answer.
"""

from __future__ import annotations

import re
from collections.abc import Sequence

FORBIDDEN_WORDS: tuple[str, ...] = (
    "lower", "higher", "lowest", "highest", "better", "best", "worse", "worst", "more",
    "less", "versus", "than")
FORBIDDEN_SYMBOLS: tuple[str, ...] = (">=", "<=", ">", "<")
METRIC_KEYWORDS: dict[str, tuple[str, ...]] = {
    "fuel": ("fuel", "delta-v", "control cost"),
    "time": ("time", "transfer time", "tof"),
    "observation": ("observation",),
    "safety_margin": ("safety", "safety margin", "clearance"),
}
"""metric -> keywords of the paper's extraction prompt (fuel_dv, transfer_time_sec,
observation_score, safety_margin_m)."""
EXTRACTION_NAMES: dict[str, str] = {
    "fuel": "fuel_dv", "time": "transfer_time_sec", "observation": "observation_score",
    "safety_margin": "safety_margin_m"}
"""Our metric names -> the names of the paper's extraction prompt."""
MAX_REASON_WORDS = 30
REASON_CHARS = frozenset(chr(c) for c in range(0x20, 0x7F)) - set('"\\<>')

_FORBIDDEN_RE = re.compile(r"\b(" + "|".join(FORBIDDEN_WORDS) + r")\b", re.IGNORECASE)
_ID_RE = re.compile(r"\b(candidate|option|policy|id)\s*#?\s*\d+|#\s*\d+|\bids?\b",
                    re.IGNORECASE)


def extract_metrics(sentence: str, limit: int = 2) -> list[str]:
    """Up to `limit` metrics named in `sentence`, in order of first appearance.

    A metric appears where any of its keywords occurs as a substring (case-insensitive);
    ties at one position (e.g. "safety" and "safety margin") are the same metric.
    """
    text = sentence.lower()
    first: dict[str, int] = {}
    for metric, words in METRIC_KEYWORDS.items():
        pos = [i for i in (text.find(w) for w in words) if i >= 0]
        if pos:
            first[metric] = min(pos)
    return sorted(first, key=lambda m: first[m])[:limit]


def style_problems(sentence: str) -> list[str]:
    """What a reason breaks of the style rules (module docstring); [] when it is fine."""
    out: list[str] = []
    s = sentence.strip()
    if not s:
        return ["is empty"]
    bad_chars = sorted(set(s) - REASON_CHARS)
    if bad_chars:
        out.append(f"has characters outside printable ASCII or in '\"\\<>': {bad_chars!r}")
    words = _FORBIDDEN_RE.findall(s)
    if words:
        out.append(f"uses comparative words {sorted({w.lower() for w in words})}")
    syms = [x for x in FORBIDDEN_SYMBOLS if x in s]
    if syms:
        out.append(f"uses ranking symbols {syms}")
    if _ID_RE.search(s):
        out.append("mentions a candidate id")
    if not s.endswith("."):
        out.append("does not end with a full stop")
    if re.search(r"[.!?]\s+\S", s):
        out.append("is more than one sentence")
    if len(s.split()) > MAX_REASON_WORDS:
        out.append(f"has over {MAX_REASON_WORDS} words")
    return out


def mentions_exactly(sentence: str, metrics: Sequence[str]) -> bool:
    """The sentence names exactly `metrics`, in that order, and no other metric."""
    return extract_metrics(sentence, limit=len(METRIC_KEYWORDS)) == list(metrics)
