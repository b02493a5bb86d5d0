"""Scoring of the parser against a gold set (docs/RESULTS.md, "Intent parser"): exact-file
match, slot precision / recall / F1 and abstention precision / recall.

A gold line is `{"text": ..., "intent": {partial intent object}}` (omitted keys: unset;
`limits.max_tf_orbits`: orbits of the chief period, converted here to `max_tf_s`) or
`{"text": ..., "abstain": "<why>"}`. Two intents match exactly when their files agree on
every key but `text`, with the priority compared as the full order it means (`Intent.order`)
and numbers to a relative 1e-9. A slot is one set key: the order (when not the default),
each limit, each tie band, the mission, the terminal domain and side, each required or
forbidden behaviour, each forbidden domain, max_phases.

The parts (`GOLD_PARTS`, files `tests/fixtures/intent_gold/<part>.jsonl`): `heldout9`,
the clean held-out part, written by another author from the intent file's rules alone
(never seeing the parser, its tests or the other parts; its texts that repeat or nearly
repeat a text of another part removed) and scored once after the parser's seventh round of
tuning ended; `heldout8`,
written by another author from the intent file's rules alone (never seeing the parser, its
tests or the other parts; its texts that repeat or nearly repeat a text of another part
removed), scored once clean after the parser's sixth round of tuning ended, then read and
tuned on: its misses were grouped into phrasing classes and each class fixed in general,
so it is a development part now; `heldout7`,
written by another author from the intent file's rules alone (never seeing the parser, its
tests or the other parts; its texts that repeat or nearly repeat a text of another part
removed), scored once clean after the parser's fifth round of tuning ended, then read and
tuned on: its misses were grouped into phrasing classes and each class fixed in general,
so it is a development part now; `heldout6`,
written by another author from the intent file's rules alone (never seeing the parser, its
tests or the other parts), scored once clean after the parser's fourth round of tuning
ended, then read and tuned on: its misses were grouped into phrasing classes and each class
fixed in general, so it is a development part now; `heldout5`,
written by another author from the intent file's rules alone (never seeing the parser, its
tests or the other parts), scored once clean after the parser's third round of tuning
ended, then read and tuned on: its misses were grouped into phrasing classes and each class
fixed in general, so it is a development part now; `heldout4`,
written by another author from the intent file's rules alone (never seeing the parser, its
tests or the other parts), scored once clean after the parser's second round of tuning
ended, then read and tuned on: its misses were grouped into phrasing classes and each class
fixed in general, so it is a development part now; `heldout3`,
written by another author from the intent file's rules alone (never seeing the parser, its
tests or the other parts), scored once clean after the parser's tuning ended, then read
and tuned on: its misses were grouped into phrasing classes and each class fixed in
general, so it is a development part now; `heldout2`, written the same way by another
author, scored once clean and then read and tuned on the same way; `heldout`, written
before the parser and never tuned on, but its misses were read and fixed in general, so it
is no longer a clean held-out measure either; `dev`, the first
development part the parser is tuned on; `dev2`, a second development part written to vary
paraphrase, word order, spelling, jargon, long and terse sentences, numbers as words and
units; `dev3`, a third development part written to cover the classes fixed on heldout3 in
new words (reasons, hedges and context that refuse nothing, tie bands, chained reversals,
domains and sides said without a verb, behaviour answers, phase counts, requests for
actions); `dev4`, a fourth development part written to cover the classes fixed on heldout4
in new words (a rank said in a clause of its own, "start with", "otherwise" as filler,
behaviour names said with joining words, the other way round or as an order, labelled
domain lists, a comparator said after the number, sums and halves of one unit, context
about the pass, money and plume impingement, telemetry and orbit changes, clipping the
keep-out zone); `dev5`, a fifth development part written to cover the classes fixed on
heldout5 in new words (a speed beside "within" or "in total", a negation of letting or
spending before a comparator, a side said twice, "part of the sequence", "how long it
takes" beside a deadline, a count of priorities, "before everything except", "never enters
domain c", "keep-out distance", a clause of feelings about what was just named) with the
refusals each class keeps; `dev6`, a sixth development part written to cover the classes
fixed on heldout6 in new words (sides said with a half of the V-bar or again with "that
is", "part of the plan", "never comes closer than", "with X forbidden", a rank said of a
limit, "whatever it costs", relative ranks after a metric, "top concern", scarcity beside a
limit, "clear of the target", "passively safe", "look after", "end in d") with the
refusals each class keeps; `dev7`, a seventh development part written to cover the classes
fixed on heldout7 in new words (greetings and sign-offs with a name, the clock time of a
note, "prio" and "term side", a comparator after a comma or after the cue words, "can't go
past", "the closest we may get", domains by their letter alone, "never go behind", names
listed in the order flown or after "via", ranks said both ways, the deadline ranked, ranks
after a label's colon, "neither X nor Y", "even less", two tie bands, denied words out of
scope, status reports, "if not possible", the tank's level) with the refusals each class
keeps (thruster commands, the keep-out zone said to be crossable); `dev8`, an eighth
development part written to cover the classes fixed on heldout8 in new words (words out of
scope said only as the purpose, context, past or later of a request, a part of the target
looked at, an event before the ground station; enumerations and ticket numbers; a side and
a domain with the V-bar axis between, "come out", "end state:", "centred on", "to -V-bar
and stops there"; no waypoint in a domain; the target in a sensor's reach, "N of them";
"from chief", "to spare"; "anything except", "second only to", the deadline and the
keep-out zone ranked, a condition, "do not need to", a tie band's comparator; "in there
somewhere", "no others", a fly-around, "both ducking variants") with the refusals each
class keeps (the requests out of scope themselves, light aimed at and the time of
something else as unknown metrics). A clean held-out part is one no one tuning the parser
has read; there is none now: the next one is written by another author."""

from __future__ import annotations

import json
import math
import statistics
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from ..errors import InputError
from .model import DEFAULT_ORDER, INTENT_SCHEMA, Intent

GOLD_PARTS: tuple[str, ...] = ("heldout9", "heldout8", "heldout7", "heldout6", "heldout5",
                               "heldout4", "heldout3", "heldout2", "heldout", "dev", "dev2",
                               "dev3", "dev4", "dev5", "dev6", "dev7", "dev8")
"""The parts of the gold set, the last one written by another author first (module
docstring); every part here has been read and tuned on."""


@dataclass(frozen=True)
class GoldItem:
    text: str
    intent: Intent | None      # None: must abstain
    why: str = ""


def load_gold(path: str | Path, period_s: float) -> list[GoldItem]:
    """The gold items of a JSON-lines file (module docstring)."""
    out = []
    for k, line in enumerate(Path(path).read_text().splitlines()):
        if not line.strip():
            continue
        row = json.loads(line)
        if "abstain" in row:
            out.append(GoldItem(row["text"], None, str(row["abstain"])))
            continue
        d = json.loads(json.dumps(row["intent"]))
        lim = d.setdefault("limits", {})
        if isinstance(lim, dict) and "max_tf_orbits" in lim:
            where = f"gold line {k + 1}.limits.max_tf_orbits"
            orbits = lim.pop("max_tf_orbits")
            if isinstance(orbits, bool) or not isinstance(orbits, (int, float)) \
                    or not 0 < orbits < math.inf:
                raise InputError(where, "expected a positive number of chief orbits")
            if "max_tf_s" in lim:
                raise InputError(where, "expected max_tf_orbits or max_tf_s, not both")
            lim["max_tf_s"] = orbits * period_s
        d.setdefault("priority", list(DEFAULT_ORDER))
        d["schema"] = INTENT_SCHEMA
        out.append(GoldItem(row["text"], Intent.from_json(d, f"gold line {k + 1}")))
    return out


def slots(intent: Intent) -> set[tuple[str, Any]]:
    """The set slots of an intent (module docstring), numbers rounded to 9 significant
    digits."""
    out: set[tuple[str, Any]] = set()
    if intent.order != list(DEFAULT_ORDER):
        out.add(("order", tuple(intent.order)))
    for k, v in intent.limits.given().items():
        out.add((f"limits.{k}", float(f"{v:.9g}")))
    for k, v in intent.ties.model_dump().items():
        if v:
            out.add((f"ties.{k}", float(f"{v:.9g}")))
    if intent.mission is not None:
        out.add(("mission", intent.mission))
    for k in ("domain", "side"):
        v = getattr(intent.terminal, k)
        if v is not None:
            out.add((f"terminal.{k}", v))
    out |= {("required_behaviors", b) for b in intent.required_behaviors}
    out |= {("forbidden_behaviors", b) for b in intent.forbidden_behaviors}
    out |= {("forbidden_domains", d) for d in intent.forbidden_domains}
    if intent.max_phases is not None:
        out.add(("max_phases", intent.max_phases))
    return out


@dataclass
class Score:
    items: int
    answerable: int
    must_abstain: int
    exact: float
    slot_precision: float
    slot_recall: float
    slot_f1: float
    abstain_precision: float
    abstain_recall: float
    median_ms: float
    p95_ms: float
    failures: list[str]

    def row(self) -> dict[str, Any]:
        return {k: v for k, v in self.__dict__.items() if k != "failures"}


def _ratio(a: int, b: int) -> float:
    return a / b if b else math.nan


def score(items: Sequence[GoldItem], parse: Callable[[str], Intent]) -> Score:
    """Run `parse` (text -> Intent, raising InputError to abstain) over the items."""
    exact = tp = n_pred = n_gold = 0
    abst_right = abst_total = 0
    times: list[float] = []
    failures: list[str] = []
    for it in items:
        t0 = time.perf_counter()
        try:
            got: Intent | None = parse(it.text)
            why = ""
        except InputError as exc:
            got, why = None, str(exc)
        times.append(time.perf_counter() - t0)
        if got is None:
            abst_total += 1
            abst_right += it.intent is None
        if it.intent is None:
            if got is not None:
                failures.append(f"should abstain ({it.why}): {it.text!r}")
            continue
        gs = slots(it.intent)
        ps = slots(got) if got is not None else set()
        tp += len(gs & ps)
        n_gold += len(gs)
        n_pred += len(ps)
        if got is not None and gs == ps:
            exact += 1
        else:
            failures.append(f"{it.text!r}: " + (f"abstained: {why}" if got is None else
                            f"missing {sorted(gs - ps)}, extra {sorted(ps - gs)}"))
    answerable = sum(it.intent is not None for it in items)
    must = len(items) - answerable
    p, r = _ratio(tp, n_pred), _ratio(tp, n_gold)
    ms = sorted(1e3 * t for t in times)
    return Score(len(items), answerable, must, _ratio(exact, answerable), p, r,
                 2 * p * r / (p + r) if p + r else 0.0, _ratio(abst_right, abst_total),
                 _ratio(abst_right, must), statistics.median(ms),
                 ms[min(len(ms) - 1, int(0.95 * len(ms)))], failures)
