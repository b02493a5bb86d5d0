"""The rule annotator: which candidate serves the intent, and a one-sentence reason.

Choice (paper, "Reasoning model": the candidate that best serves the ordered intent), by
one of two selections over the converged candidates (None when none converged: the
example is dropped and counted):
- "strict" (with the grid candidate set): `decision.select.strict_best`, the
  decision stage's own rule (no tolerance, observation in the operator reading), so the
  label is what `plan` would choose had it solved the whole grid;
- "tolerance" (the paper's M = 4 labelling): `metrics.ranking.lexicographic_best` with
  the tolerances of docs/CONCEPTS.md.

Reason: a sentence built from templates that names the top-1 intent metric and, with
probability `P_SECOND` (seeded), the top-2 one, in intent order, each through a keyword
of the paper's extraction prompt, in the probabilistic wording the annotation prompt asks
for and without its forbidden words (`style`). No phrase holds the keyword of a metric it
is not about, so `style.extract_metrics(reason)` returns exactly the metrics named.
With 6 subjects, 8 frames, 4-6 phrasings per metric, 4 two-metric forms and 5 endings the
model sees thousands of distinct sentences and cannot learn one string.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from ...decision.select import scored, strict_best
from ...metrics.ranking import lexicographic_best

P_SECOND = 0.75
"""Probability that the reason also names the second intent metric."""

SUBJECTS: tuple[str, ...] = (
    "This plan", "This behaviour sequence", "The chosen sequence", "The selected decision",
    "This decision", "The chosen plan")
BASE_FRAMES: tuple[str, ...] = (
    "seems to {}", "is expected to {}", "appears likely to {}", "is likely to {}",
    "should probably {}")
GERUND_FRAMES: tuple[str, ...] = (
    "has a good chance of {}", "offers a fair chance of {}", "looks capable of {}")
ENDINGS: tuple[str, ...] = (
    "", " given the priorities", " for this intent", " for this mission",
    " under this intent")
PHRASES: dict[str, tuple[tuple[str, str], ...]] = {
    "fuel": (
        ("keep fuel use low", "keeping fuel use low"),
        ("need only a small delta-v", "needing only a small delta-v"),
        ("hold the control cost down", "holding the control cost down"),
        ("save fuel", "saving fuel"),
        ("keep the delta-v budget small", "keeping the delta-v budget small"),
        ("limit the control cost", "limiting the control cost")),
    "time": (
        ("keep the transfer time short", "keeping the transfer time short"),
        ("finish in a short time", "finishing in a short time"),
        ("keep the tof short", "keeping the tof short"),
        ("reach the goal in little time", "reaching the goal in little time"),
        ("save time", "saving time")),
    "observation": (
        ("support good observation", "supporting good observation"),
        ("give useful observation coverage", "giving useful observation coverage"),
        ("favour close observation", "favouring close observation"),
        ("allow steady observation", "allowing steady observation")),
    "safety_margin": (
        ("preserve a comfortable safety margin", "preserving a comfortable safety margin"),
        ("keep generous clearance", "keeping generous clearance"),
        ("maintain a wide safety margin", "maintaining a wide safety margin"),
        ("keep ample clearance around the target", "keeping ample clearance around the target"),
        ("favour safety", "favouring safety")),
}
SELECTIONS = ("strict", "tolerance")
TWO_METRIC_FORMS = 4
"""Forms of a two-metric sentence (see `compose`)."""


@dataclass(frozen=True)
class Annotation:
    """An annotator's answer for one (scenario, intent): the chosen candidate index (None
    if no candidate converged), the reason, who wrote it ("rule", "openai" or
    "rule-fallback") and how many endpoint requests it took (0 for the rule)."""

    choice: int | None
    reason: str
    source: str = "rule"
    requests: int = 0


def _frame(kind: int, metric: str, phrase: int) -> str:
    """Frame `kind` (an index into BASE_FRAMES + GERUND_FRAMES) filled with a phrase."""
    base, ger = PHRASES[metric][phrase]
    if kind < len(BASE_FRAMES):
        return BASE_FRAMES[kind].format(base)
    return GERUND_FRAMES[kind - len(BASE_FRAMES)].format(ger)


def compose(metrics: Sequence[str], subject: int, frame: int, phrases: Sequence[int],
            form: int = 0, frame2: int = 0, ending: int = 0) -> str:
    """The sentence of one template choice (indices into the tables above).

    One metric: "{subject} {frame(p1)}{ending}." Two metrics, by `form`:
    0 "{S} {frame(p1)} and {p2}{ending}." (p2 in the frame's verb form),
    1 "{S} {frame(p1)} while {p2 gerund}{ending}.",
    2 "{S} {frame(p1)}, and it {frame2(p2)}{ending}.",
    3 "With a view to {p1 gerund}, {s} {frame2(p2)}{ending}." (s: lower-case subject).
    """
    s = SUBJECTS[subject]
    end = ENDINGS[ending]
    first = _frame(frame, metrics[0], phrases[0])
    if len(metrics) == 1:
        return f"{s} {first}{end}."
    m2, p2 = metrics[1], phrases[1]
    base2, ger2 = PHRASES[m2][p2]
    if form == 0:
        second = base2 if frame < len(BASE_FRAMES) else ger2
        return f"{s} {first} and {second}{end}."
    if form == 1:
        return f"{s} {first} while {ger2}{end}."
    if form == 2:
        return f"{s} {first}, and it {_frame(frame2, m2, p2)}{end}."
    ger1 = PHRASES[metrics[0]][phrases[0]][1]
    return f"With a view to {ger1}, {s[0].lower() + s[1:]} {_frame(frame2, m2, p2)}{end}."


def rule_reason(intent: Sequence[str], rng: np.random.Generator,
                p_second: float = P_SECOND) -> tuple[str, list[str]]:
    """(reason sentence, the metrics it names): top-1 always, top-2 with p_second."""
    n = 2 if rng.random() < p_second else 1
    metrics = list(intent[:n])
    n_frames = len(BASE_FRAMES) + len(GERUND_FRAMES)
    sentence = compose(
        metrics, subject=int(rng.integers(len(SUBJECTS))), frame=int(rng.integers(n_frames)),
        phrases=[int(rng.integers(len(PHRASES[m]))) for m in metrics],
        form=int(rng.integers(TWO_METRIC_FORMS)), frame2=int(rng.integers(n_frames)),
        ending=int(rng.integers(len(ENDINGS))))
    return sentence, metrics


def rule_choice(candidates: Sequence[dict[str, Any]], intent: Sequence[str],
                selection: str = "tolerance") -> int | None:
    """Index of the lexicographically best converged candidate by `selection` (module
    docstring), None if none converged."""
    if selection == "strict":
        return strict_best(scored(candidates), intent, "operator")
    return lexicographic_best(candidates, intent)


class RuleAnnotator:
    """Deterministic annotator: lexicographic choice (by `selection`) and a templated
    reason."""

    name = "rule"

    def __init__(self, p_second: float = P_SECOND, selection: str = "tolerance") -> None:
        self.p_second = p_second
        self.selection = selection

    def annotate(self, candidates: Sequence[dict[str, Any]], intent: Sequence[str],
                 rng: np.random.Generator) -> Annotation:
        choice = rule_choice(candidates, intent, self.selection)
        reason, _ = rule_reason(intent, rng, self.p_second)
        return Annotation(choice, reason, "rule", 0)
