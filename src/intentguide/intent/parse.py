"""Words -> intent: an offline, deterministic parser of what an operator says
(docs/CONCEPTS.md, "Intent in words").

The text is first put in one spelling (`lexicon.normalise`: case, symbols such as <= and
delta, numbers written as words, decimal commas, leading decimal points and exponents,
halves and sums of one unit ("one and a half cm/s", "8 orbits and another half an orbit"),
units, behaviour names as tokens, also with joining words or the other way round: "drift
toward minus V", "the minus V-bar approach", "keep station"), cut into clauses
(punctuation, joining words, "over" / "than" / "before" where no number follows), then read
by a small grammar over the project's vocabulary (`intent.lexicon`) in passes that each
consume the words they place:
1. refusals: quantities with no metric (money, plume impingement, light aimed at: "best
   lighting", the time of something that is not the transfer: "the time the panels spend
   in sunlight"), requests out of scope
   (docking, capture, deorbit, attitude, downlink, telemetry, orbit changes, ...; a camera
   or a ground station said in a clause of reasons, and any of them said in a clause of
   causes or of what the target is or has, asks for nothing; nor does a word out of scope
   said only as the purpose, context or time of an in-scope request: "for the
   photogrammetry", "our camera needs ...", "the chief's camera is broken", "after the photo
   session", "we just refuelled", "docking can wait", "the
   docking port" looked at, "a pass over the ground station in 10 hours"; not what is asked
   to be done: "we want the client serviced", "docking should happen next orbit"; said
   alone, such context places nothing) and requests to enter
   the keep-out zone (a negative margin, "get within 5 m", "pass 2 m from the chief", "fly
   through the keep-out zone", "clip its edge", "ignore the keep-out zone", "the keep-out
   zone can be violated"; "without entering it", "it must not be entered" are no request;
   a word out of scope that is denied, "we're not docking today", asks for nothing);
2. tie bands: a percentage is the tie band of the metric said nearest to it in its clause,
   or in the clause before ("fuel within 5 % counts as equal", "a tie band of 4 % on
   delta-v", "observation first, with a 15 % band", "margins that differ by less than
   25 %"); that metric word still ranks its metric where no other word does ("fuel within
   5 % counts as equal, then time");
3. domains (forbidden: "avoid", "no waypoint in", "... is off limits", "domain e
   forbidden", "forbidden: domain b, domain c"; by the letter alone: "keep out of d", "do
   not enter e", with where it lies said after it: "stay out of e, it's behind the chief";
   "no waypoints in b or c", "don't put any waypoint in domain a";
   terminal: "end in", "wrap up in", "the final waypoint should be in", "terminal: d", "end
   in c via X"), the V-bar axis and
   its halves ("stay off the -V-bar axis": e; "never go behind the chief": d and e), the
   terminal side (+V-bar, ahead, trailing, ...; also said before the end: "+V-bar end",
   "on the +V-bar side at the end", "wrap it up back at the centre"), a side and a domain
   said together ("end ahead, in domain b", "finish ahead, in c", "finish behind the chief,
   on the minus V-bar side, in domain e", "behind the chief, on the V-bar axis, in domain
   e", "wrap up the flyby on the +V-bar side, in domain c", "come out behind it"), "end
   state: -V-bar side", "centred on the chief", a motion "to -V-bar" that "ends there";
4. behaviour names (Table 2, with `_`, `-` or spaces) with what is said of them
   (required: include, use, contain, "... is mandatory", "it must be X", "X: yes";
   forbidden: no, without, avoid, leave out, "avoid using", "... is off the table", "X:
   no"; "X is fine" sets nothing; a name said in words as an order at the start of its
   clause, "expand the RN separation", is required, a bare identifier is not, unless the
   names are listed in the order flown, "first X, then Y", or after "via"; "put X in there
   somewhere" requires it, "..., nothing else" after the names required says no more); one cue
   covers a list of names ("avoid X and Y", "no X, Y or Z", "X, then Y"); a required
   choice ("X or Y is required") abstains;
5. the largest number of phases ("at most 2 phases", "a single phase only", "do not use
   more than 3 phases", "phases: at most 2"); the mission (circumnavigate, fly all the way
   around, a fly-around, lap, flyby, fly past, duck or pass under the chief; "the ducking
   behaviours" name behaviours, no mission; a denied one, "forbid a flyby", sets none);
6. quantities (a number and its unit: m, km, mm/s, cm/s, m/s, s, min, h, days, weeks,
   orbits, orbital periods, steps; the unit may come before the number: "observation steps
   at least 4"), each bound to the limit its nearest cue word names (fuel, budget, margin,
   buffer, range, separation, observation, deadline ...; a label before a colon counts:
   "margin: 11 m") or, without one, to its unit's kind, with its comparator said before or
   after it ("3 cm/s or less", "1.5 cm/s, not more", "half a day, tops", "12 m of
   clearance minimum") and turned round by a negation ("do not spend more than", "never
   drop below");
   the other cue words of that limit next to it are its own; a number in a clause of
   causes ("because the last pass burned 5 cm/s") sets no limit, one of purpose ("so that
   we stay under 3 cm/s") does;
7. the priority: metric words (synonyms: propellant, delta-v, clearance, distance, quick,
   inspect, look at, obs, ...) with ordinals (first, second, "the second most important",
   last, "matters least", top priority, what we care about most, "start with"; a rank said
   in a clause of its own ranks the metric of the clause next to it: "and last, time",
   "nice to have but least important"), negations ("fuel does
   not matter", "no rush", "forget about fuel", "fuel is no object", "spend fuel freely":
   last) and the ranks said between two metrics: reversals ("time is less important than
   fuel", "observation is secondary to safety") and forward words ("fuel ahead of time"),
   chained ("safety below time, and time below observation") or elliptic ("fuel ahead of
   time but behind safety", "we care about fuel more than time but less than safety");
   "X is more important than anything except Y" ranks Y first and X second, "nothing
   beats X" X first; a condition
   is a clause of its own ("we don't care about fuel as long as we get a good look");
   the ranks said after a label's colon rank their own metrics ("quick and cheap: time
   first, fuel second"); "neither time nor fuel is a concern", "time and fuel don't
   matter" put both last in the default order; opposite ranks ("time > fuel, fuel > time") are a
   contradiction. Metric words in a clause of reasons ("so that the ground can still see
   us") rank nothing.
Greetings and sign-offs with a name, enumerations, numbered steps and ticket numbers ("(1)",
"Step 2:", "#4471", "Ops request 12:"), the clock time of a note, a status ("power is
nominal"), "if not possible ..." and the tank's level set no slot (`lexicon.normalise`).
Whatever is left refuses nothing unless it is a number, a negation or a side word (outside
a clause of reasons), or its clause placed nothing and asks for something: a metric the
parser does not know ("minimise the thermal load", a bare list item: "fuel, radiation,
time") or an action ("point the antenna at the sun": out of scope). Filler, politeness,
hedges, reasons ("because the panels are fragile", "so that we can take more passes") and
words about the mission's context set no slot. It abstains (`Abstain`, one line) instead
of guessing: nothing placed at all, an unknown metric (also a metric noun with an unknown
modifier: "communication time", "thermal margin"), an out-of-scope request (also a
question: "how much fuel is left?"), a contradiction, a bare time, a unit of the wrong
kind or one the file does not use ("2 kg", "4 feet"), a request to enter the keep-out zone.
A bare delta-v or distance takes the file's unit (m/s, m) and `understood` says so.
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass, field
from typing import Any

from ..errors import InputError
from ..vocab import BEHAVIORS, METRICS
from .lexicon import (
    CUES,
    FILLER,
    KEEPOUT,
    LOWER,
    LOWER_AFTER,
    METRIC_WORDS,
    MODIFIERS,
    NEGATED_COMPARATOR,
    NEGATION,
    NEGATORS,
    NOUN_METRICS,
    NUM,
    OBJECTIVE,
    ORDINALS,
    OUT_OF_SCOPE,
    POSITIVE,
    QUANTITY,
    REQUEST,
    REVERSAL,
    SIDE_WORDS,
    TIE_WORDS,
    UNIT_RE,
    UNITS,
    UNKNOWN_QUANTITY,
    UPPER,
    UPPER_AFTER,
    normalise,
)
from .model import DEFAULT_ORDER, INTENT_SCHEMA, Intent


class Abstain(InputError):
    """The parser will not guess: `expected` says what it could not place or what is out
    of scope (field `intent.text`)."""

    def __init__(self, why: str) -> None:
        super().__init__("intent.text", why)


@dataclass
class Parsed:
    """An understood text: the intent and one line per slot of what was understood."""

    intent: Intent
    understood: list[str] = field(default_factory=list)


_NOT_NUMBER = r"(?!\s*(?:about |around |roughly |approximately |some |an? )?-?\d)"
_SPLIT = re.compile(
    r"[;,:]|(?<!\d)\.|\.(?!\d)|\b(?:then|and|but|with|after that|also|while|whilst|although"
    r"|(?<!even )though|whereas|followed by|rather than|as well as|so that|because|since|yet"
    # a condition is a clause of its own: "we don't care about fuel as long as we see it"
    r"|as long as|so long as|provided(?: that)?|providing(?: that)?|on condition that)\b"
    r"|(?=\beven (?:if|though)\b)"
    r"|(?<=[a-z] )(?<!what )(?<!that )(?<!which )(?<!when )(?<!where )(?<!if )(?<!as )(?<!so )"
    r"(?=(?:we|i)(?: would like|'d like| want| need| prefer)\b)"
    r"|\b(?:over(?! (?:the )?keepout)|than|before|after|plus)\b" + _NOT_NUMBER)
"""Where a clause ends: punctuation (not a decimal point), joining words, "over", "than",
"before", "after" where no number follows ("fuel over time"; not "over the keep-out zone"),
before "even if", and before a request ("we'd like", "we want") not inside another phrase
("what we want"): "given the thruster issues we'd like the cheapest plan"."""


_REASON = re.compile(r"(?:^|(?<=[,;.:] )|(?<=[,;.:]))\s*(?=(?:as (?:the|we|it|they|our|this"
                     r"|that|there|he|she|you|i|a|agreed|discussed|usual|requested|mentioned"
                     r"|noted|planned|briefed)"
                     r"|given(?: that)?|in order to|so as to|for the sake of|due to|owing to"
                     r"|to allow|to let|to make sure|to keep|to give|which means|that way"
                     r"|otherwise (?=the|we|it|they|our|this|that|there|you|i|he|she)"
                     r"(?!the (?:cheap|fast|quick|safe|short|best|most|least|low|small|larg|great"
                     r"|high)\w*|(?:we|i) (?:want|need|prefer|would|'d|like|care|ask))|per"
                     r"|after all)\b)")
"""Where a clause of reasons or of the mission's context starts, after a comma or at the
start; with "because", "since" and "so that" (`_SPLIT`) such a clause sets no slot."""


@dataclass
class _Text:
    """The normalised text with the words already placed blanked out."""

    s: str
    clauses: list[tuple[int, int]]
    after_colon: set[int] = field(default_factory=set)   # clause starts after a ":"
    reasons: set[int] = field(default_factory=set)   # clause starts after "because", ...
    items: set[int] = field(default_factory=set)   # clause starts of a list: after "," ...
    raw: str = ""   # the text as written, in lower case
    context: list[tuple[int, int]] = field(default_factory=list)   # words out of scope taken
    # as a reason or context: they place nothing ("we just refuelled." alone abstains)

    @classmethod
    def of(cls, s: str) -> _Text:
        cuts = [0]
        colons, reasons, items = set(), set(), set()
        for k, m in enumerate(_SPLIT.finditer(s)):
            if k == 0 and m.group(0) in (",", "and", "or", "then", "plus", "followed by", ";"):
                items.add(0)   # the first item of a list: "radiation, fuel, time"
            cuts += [m.start(), m.end()]
            if m.group(0) == ":":
                colons.add(m.end())
            if m.group(0) in (",", "and", "or", "then", "plus", "followed by", ";"):
                items.add(m.end())
            if m.group(0) in ("because", "since", "so that"):
                reasons.add(m.end())
        cuts.append(len(s))
        for m in _REASON.finditer(s):   # "as the panels are fragile", "in order to ..."
            reasons.add(m.start())
        return cls(s, [(cuts[i], cuts[i + 1]) for i in range(0, len(cuts), 2)], colons,
                   reasons, items)

    def take(self, a: int, b: int) -> None:
        self.s = self.s[:a] + " " * (b - a) + self.s[b:]

    def clause(self, pos: int) -> tuple[int, int]:
        for a, b in self.clauses:
            if a <= pos < b:
                return a, b
        return pos, pos

    def scope(self, pos: int) -> tuple[int, int]:
        """The words said of the word at `pos`: its clause with its label, or for a label
        the clause after its colon too ("time: do not care")."""
        a, b = self.labelled(pos)
        if b + 1 in self.after_colon:
            b = self.clause(b + 1)[1]
        return a, b

    def labelled(self, pos: int) -> tuple[int, int]:
        """The clause of `pos` with the label before a colon: "margin in m: at least 15"."""
        a, b = self.clause(pos)
        if a in self.after_colon and a >= 2:
            a = self.clause(a - 2)[0]
        return a, b


class _Builder:
    def __init__(self, period_s: float, dt_s: float) -> None:
        self.period_s, self.dt_s = period_s, dt_s
        self.limits: dict[str, float | int] = {}
        self.ties: dict[str, float] = {}
        self.mission: str | None = None
        self.terminal: dict[str, str | None] = {"domain": None, "side": None}
        self.required: list[str] = []
        self.forbidden: list[str] = []
        self.forbidden_domains: list[str] = []
        self.max_phases: int | None = None
        self.notes: dict[str, str] = {}
        self.tie_words: set[int] = set()   # where the metric word of a tie band starts
        self.limit_at: list[tuple[int, str]] = []   # where each limit is said, its metric
        self.groups: list[tuple[int, set[str]]] = []   # each list of names: its end, how said

    def set_limit(self, key: str, value: float | int, note: str) -> None:
        old = self.limits.get(key)
        if old is not None and not math.isclose(float(old), float(value), rel_tol=1e-9):
            raise Abstain(f"contradiction: two values for {key} ({old:g} and {value:g})")
        self.limits[key] = value
        self.notes[key] = note


def _num(x: str) -> float:
    return float(x)


def _fmt(v: float) -> str:
    return f"{v:.6g}"


# --- passes ---------------------------------------------------------------------------
_STAY_OUT = re.compile(
    r"\b(?:avoid\w*|(?:stay|keep|remain)\w* (?:out of|outside(?: of)?)|keepout of|respect\w*"
    r"|honou?r\w*|obey\w*)\s+(?:the\s+)?keepout(?:\s+(?:zone|sphere|region|boundary|volume"
    r"|ellipsoid|area|constraint))?"
    r"|\bkeepout(?:\s+(?:zone|sphere|region|boundary|volume|ellipsoid|area))?\s+(?:must|should"
    r"|may|can|shall|will|is to|are to)\s+(?:not|never)\s+(?:ever\s+)?be\s+(?:enter|violat"
    r"|cross|breach|penetrat|infring|touch)\w*")
"""What every plan does anyway ("respect the keep-out zone", "the keep-out zone must not be
entered"): taken, nothing to place."""


_BOTH_RANKS = re.compile(r"\bboth (?:the )?(first|second|third|fourth|last|top|bottom)"
                         r"(?: priority)? and (?:the )?(first|second|third|fourth|last|top"
                         r"|bottom)\b")
"""Two ranks for one metric: "observation should be both first and last"."""


_OTHER_TIME = re.compile(
    r"\b(?:maximi[sz]e|minimi[sz]e|more|less|most|least|longest|shortest|increase|reduce)"
    r" (?:the )?(?:time|duration|hours|fraction of the time|share of the time) (?:that )?(?:the"
    r"|our|its|their) (?!(?:transfer|trajectory|plan|flight|manoeuvre|motion|target|chief"
    r"|client)\b)[a-z]+(?: [a-z]+)? (?:spends?|is|are|stays?|points?|remains?|sits?|keeps?"
    r"|faces?|gets?|runs?)\b(?![^,;.]*\b(?:in view|in sight|visible|see\w*|watch\w*|observ\w*"
    r"|look\w*|in frame)\b)")
"""The time of something that is not the transfer ("maximise the time the panels spend in
sunlight", "the time the antenna points at Earth"): no metric of the intent file (the time
the target is in view is observation)."""
_UNKNOWN_AIM = re.compile(
    r"\b(?:maximi[sz]e|minimi[sz]e|optimi[sz]e|prioriti[sz]e|best|better|good|most|least|more"
    r"|less|favou?r)\b(?:\s+(?!(?:because|since|as|due|so|but|then)\b)[\w']+){0,5}?\s+"
    r"(?:lighting|light|illuminat\w*|sunlight|sun angles?|sun|solar|shadows?|eclipses?|glare)\b")
"""Light on something aimed at ("best lighting for the camera", "maximise the time the
solar panels spend in sunlight"): no metric of the intent file; the sun said as context
("because the sun is on that side") is none."""


_FOREIGN_UNIT = re.compile(
    NUM + r"\s*(?:kg|kilo(?:gram)?s?|grams?|lbs?|pounds?|tonnes?|tons?|litres?|liters?|gallons?"
    r"|feet|foot|ft|inch(?:es)?|yards?|yd|miles?|mi|nautical miles?|nmi|furlongs?|knots?|kts"
    r"|mph|kph|km/h|ft/s|fps|newtons?|joules?|watts?|kw|degrees?|deg)(?![\w/])")
"""A number in a unit the intent file has no limit in (mass, volume, imperial lengths and
speeds, force, energy, power, angle): it abstains rather than taking the number bare."""


def _refusals(t: _Text) -> None:
    for m in _STAY_OUT.finditer(t.s):
        t.take(*m.span())
    unknown = UNKNOWN_QUANTITY.search(t.s) or _UNKNOWN_AIM.search(t.s) \
        or _OTHER_TIME.search(t.s)
    if unknown:
        raise Abstain(f"unknown metric {unknown.group(0)!r} (the metrics are fuel, time, "
                      "observation and safety_margin)")
    for oos in OUT_OF_SCOPE.finditer(t.s):
        a = t.clause(oos.start())[0]
        denied = _DENIED.search(t.s, a, oos.start())
        if denied is not None:   # "we're not docking today": what is not done, no request
            t.take(denied.start(), oos.end())
            continue
        if _reason(t, a) and _MOTIVE.fullmatch(oos.group(0)) or _cause(t, a) \
                or _CONTEXT.match(t.s[a:oos.start()]) \
                or (_TIMED.fullmatch(oos.group(0)) or _MOTIVE.fullmatch(oos.group(0))) \
                and _EVENT.match(t.s, oos.end()) \
                and _WHEN.search(t.s, max(0, a - 16), oos.start()) \
                or _only_context(t, a, oos):
            # "so that we can take pictures", "because the client lost attitude control",
            # "the client is losing attitude control", "the ground station pass in 9
            # hours": a reason, context or an event in time, no request
            t.take(*oos.span())
            t.context.append(oos.span())
            continue
        raise Abstain(f"out of scope: {oos.group(0)!r} (intentguide plans passively safe "
                      "motion around the target, outside its keep-out zone)")
    foreign = next((m for m in _FOREIGN_UNIT.finditer(t.s)
                    if not _reason(t, t.clause(m.start())[0])), None)
    if foreign is not None:   # "at most 2 kg of fuel", "a margin of 4 feet": no bare number
        # (said in a clause of reasons it sets nothing: "because the sun is 30 degrees off")
        raise Abstain(f"{foreign.group(0)!r} is in a unit the intent file does not use (m, km, "
                      "mm/s, cm/s, m/s, s, min, h, days, orbits, steps)")
    both = _BOTH_RANKS.search(t.s)
    if both is not None and both.group(1) != both.group(2):
        raise Abstain(f"contradiction: one metric cannot be both {both.group(1)} and "
                      f"{both.group(2)}")
    for m in KEEPOUT.finditer(t.s):
        if re.match(r"\s+(?:the\s+)?" + _DOMAIN + r"\s+[a-z]\b", t.s[m.end():]):
            continue   # "should not touch domain e": a domain, not the keep-out zone
        neg = re.search(r"\b(?:do_not|never|not|no|without|avoid\w*|stay\w* out|nothing)\b"
                        r"(?:\s+\w+){0,2}\s*$", t.s[:m.start()])
        if neg:   # "without entering the keep-out zone": always so
            end = re.match(r"(?:\s+(?:zone|sphere|region|boundary|volume|ellipsoid|area))?",
                           t.s[m.end():])
            t.take(neg.start(), m.end() + (end.end() if end else 0))
            continue
        raise Abstain(f"refused: {m.group(0).strip()!r} asks to enter the keep-out zone "
                      "(every plan stays outside it)")
    for m in re.finditer(r"\bno keepout (?:violations?|entr(?:y|ies)|incursions?)\b", t.s):
        t.take(*m.span())
    neg_margin = re.search(r"\b(?:margin|clearance|buffer)\b[^,;]*?(-\d+(?:\.\d+)?)", t.s)
    if neg_margin:
        raise Abstain(f"refused: a margin of {neg_margin.group(1)} m would enter the keep-out "
                      "zone")


_DENIED = re.compile(r"\b(?:not|no|never|do_not|will not|would not|can not|must not|should not"
                     r"|nor)\s+(?:(?:be|need|want|plan|planning|intend|going|to|any|more|further"
                     r"|doing|do|performing|perform|attempting|attempt|trying|try|the|a|an|some)"
                     r"\s+){0,3}$")
"""A negation right before a word out of scope: "we're not docking", "no capture this time",
"we don't want to dock" say what the pass is not."""
_CONTEXT = re.compile(r"\s*(?:the|our|this|that) (?:client|target|chief|customer|object)(?:'s)?"
                      r"\s+(?:[a-z]+\s+){0,2}?(?:is|are|has|have|had|was|were|seems?|appears?)\b")
"""A clause that tells of the target ("the client is losing attitude control"): context."""
_MOTIVE = re.compile(r"camera\w*|photo\w*|picture\w*|images?|imag(?:ing|ery)|ground stations?")
"""Words out of scope that a clause of reasons may say without asking for them."""
_TIMED = re.compile(r"ground stations?|downlink\w*|uplink\w*|telemetry")
_EVENT = re.compile(r"\s+(?:pass|contact|window|slot|visibility|coverage|overflight|session"
                    r"|opportunity|campaign)(?:es|s)?\b")
"""Said right after a ground station, a downlink or telemetry, an event in time
("we have the ground station pass in 9 hours"), not a request, where `_WHEN` comes before
it."""
_PURPOSE_FOR = re.compile(r"\bfor (?:the |our |a |an |some |good |better |nice )*(?:[a-z0-9]+ )"
                          r"{0,3}$")
_OWN_INSTRUMENT = re.compile(r"\b(?:our|the|its|my|their) (?:[a-z']+ )?$")
_NEEDS = re.compile(r"(?:s)?\s+(?:needs?|requires?|wants?|must have|has to have)\b[^,;.]*?"
                    r"(?:\bin view\b|\bin sight\b|\d)")
"""What an instrument needs, said as a view or a number: "our camera needs the target in
view for 30 steps" (not "our camera must point at the client")."""
_ASKED = re.compile(r"\b(?:want\w*|need\w*|like|get\w*|have|has|make|please|must|should|let"
                    r"|keep|leave|order\w*|request\w*|ask\w*|plan\w*|would|'d)\b")
_STATE = re.compile(r"(?:s)?\s+(?:is|are|was|were|has|have|had|seems?|remains?)\b"
                    r"(?! (?:to|going to|supposed to|pointed|aimed|slewed|turned)\b)")
"""The state of an instrument said after it (not an order: "the camera is to be pointed")."""
_PAST = re.compile(r"\b(?:(?:we|i|they|you|it|he|she)(?:'ve|'d| have| had)?|(?:was|were|been"
                   r"|being)|(?:the|our|this|that|their) [a-z]+(?: has| had| was)?)"
                   r"(?: (?:just|already|recently|last"
                   r"|only|successfully|finally|fully))*\s+$")
_DEFERRED = re.compile(r"(?:\s+\w+){0,2}?\s+(?:is|are|comes?|will come|can|could|happens?"
                       r"|will happen|will|would|must|should|stays?|remains?)\b[^,;.]*?"
                       r"(?:\b(?:(?:next|another|a later|later|a future|future|a separate"
                       r"|separate|a different|different) (?:quarter|month|year|week|campaign"
                       r"|mission|flight|round|visit|day|time|date|team|group|plan|task|job"
                       r"|story)|tomorrow\w*|wait|postponed|deferred"
                       r"|not (?:for )?(?:now|today|this (?:pass|time|round|plan))"
                       # left to others: "attitude control will be handled by the other team"
                       r"|(?:handled|done|covered|taken care of|dealt with) by)\b"
                       r"|(?:'s|s') (?:problem|concern|job|business|headache|task)\b)")
_PART = re.compile(r"(?:\s+[a-z]+)?\s+(?:ports?|adapters?|rings?|fixtures?|mechanisms?"
                   r"|interfaces?|hatch(?:es)?|probes?|drogues?|handles?|targets?|plates?"
                   r"|markers?|bars?|pins?|points?|latches?)\b")
_OBSERVED = re.compile(r"\b(?:of|at|on|around|near|toward|towards|over|inspect\w*|view\w*"
                       r"|watch\w*|observ\w*|examin\w*|survey\w*|imag\w*|see|check\w*)"
                       r" (?:\w+ )?(?:the|its|their|our)\s+$")
_EVENT_BEFORE = re.compile(r"\b(?:pass|contact|window|slot|overflight|session|opportunity"
                           r"|link|visibility)"
                           r"(?:es|s)? (?:over|with|to|from|of|at|through|by) (?:the |our |a )?$")


def _only_context(t: _Text, a: int, oos: re.Match[str]) -> bool:
    """Whether the word out of scope at `oos` is only the reason, purpose or context of an
    in-scope request, not a request of its own."""
    before, word = t.s[a:oos.start()], oos.group(0)
    # the purpose of a request: "twenty observation steps for the photogrammetry"
    if _MOTIVE.fullmatch(word) and _PURPOSE_FOR.search(before):
        return True
    # an instrument's state: "the chief's camera is broken", "the camera is what we use"
    if _MOTIVE.fullmatch(word) and _OWN_INSTRUMENT.search(before) \
            and _STATE.match(t.s, oos.end()):
        return True
    # an instrument's needs: "our camera needs the target in view for 30 steps"
    if _MOTIVE.fullmatch(word) and _OWN_INSTRUMENT.search(before) \
            and _NEEDS.match(t.s, oos.end()):
        return True
    # what was done already: "we just refuelled", "the client was serviced last year" (not
    # what is asked to be done: "we want the client serviced", "get the target captured")
    past = _PAST.search(before) if word.endswith("ed") else None
    if past is not None and not _ASKED.search(before, 0, past.start()):
        return True
    # what is left for later: "docking is next quarter's problem", "capture can wait"
    if _DEFERRED.match(t.s, oos.end()) and not re.search(r"\b(?:then|after|next)\b", before):
        return True
    # a part of the target looked at: "imagery of the docking port", "the grapple fixture"
    if _OBSERVED.search(before) and _PART.match(t.s, oos.end()):
        return True
    # an event in time said before the station: "a pass over the ground station in 10 h",
    # taken with its word ("a contact with the ground station" touches no target)
    ev = _EVENT_BEFORE.search(t.s, max(0, a - 16), oos.start())
    if _TIMED.fullmatch(word) and ev is not None \
            and _WHEN.search(t.s, max(0, ev.start() - 24), ev.start()):
        t.take(ev.start(), oos.start())
        t.context.append((ev.start(), oos.start()))
        return True
    return False


_WHEN = re.compile(r"(?:\b(?:before|after|during|until|till|by|ahead of|in time for|at|for"
                   r"|(?:we|they|there|i) (?:have|has|had|will have|is|are|'s)|there's|we've got"
                   r"|we've)\s+)(?:(?:the|a|an|our|next|each|every|first|upcoming|coming)\s+)*$")


_TIE_CUES = re.compile(r"\b(?:" + TIE_WORDS + r")\b")


def _metrics_in(t: _Text, a: int, b: int, m: re.Match[str]
                ) -> list[tuple[int, str, tuple[int, int]]]:
    """The metric words in [a, b), each with its distance to the match `m`."""
    said: list[tuple[int, str, tuple[int, int]]] = []
    for pat, metric in METRIC_WORDS.items():
        for w in re.finditer(r"\b(?:" + pat + r")\b", t.s[a:b]):
            span = (a + w.start(), a + w.end())
            if not any(x[2][0] <= span[0] < x[2][1] for x in said):
                said.append((min(abs(span[1] - m.start()), abs(span[0] - m.end())),
                             metric, span))
    return said


_COMPARATIVE_OF = {"slower": "time", "longer": "time", "later": "time", "costlier": "fuel",
                   "pricier": "fuel", "thirstier": "fuel"}
_COMPARATIVE = re.compile(r"\s*(" + "|".join(_COMPARATIVE_OF) + r")\b")
"""A comparative right after a percentage names the metric of its band: "5 % slower"."""


def _ties(t: _Text, out: _Builder) -> None:
    """A percentage is always a tie band ("fuel within 5 % counts as equal", "a tie band
    of 4 % on delta-v"): of the metric said nearest to it in its clause, or in the clause
    before ("observation first, with a 15 % band")."""
    for m in list(re.finditer(NUM + r"\s*percent\b", t.s)):
        a, b = t.labelled(m.start())
        if _cause(t, t.clause(m.start())[0]):
            continue   # "because the tank is at 12 %": a cause, no tie band
        said = _metrics_in(t, a, b, m)
        comp = _COMPARATIVE.match(t.s, m.end())
        if comp is not None:   # "a plan up to 5 % slower counts the same if it saves fuel"
            said = [(-1, _COMPARATIVE_OF[comp.group(1)], (comp.start(1), comp.end(1)))]
        before = [c for c in t.clauses if c[1] <= a and re.search(r"[a-z]", t.s[c[0]:c[1]])]
        if not said and before and not re.search(r"[;.]", t.s[before[-1][1]:a]):
            # said of the clause before: "observation first, with a 15 % tie band"
            said = _metrics_in(t, before[-1][0], a, m)
        clause = t.s[a:b]
        cue = _TIE_CUES.search(clause)
        if not said:
            raise Abstain(f"could not place {m.group(0)!r}: a tie band (\"fuel within 5 % "
                          "counts as equal\") of which metric?")
        if cue is None and not re.search(r"\bwithin\b", clause):
            raise Abstain(f"could not place {m.group(0)!r}: a percentage is a tie band "
                          "(\"fuel within 5 % counts as equal\")")
        _, metric, span = min(said)
        band = _num(m.group(1)) / 100.0
        if not 0.0 <= band <= 1.0:
            raise Abstain(f"a tie band of {m.group(1)} percent is outside 0 to 100 percent")
        if metric in out.ties and out.ties[metric] != band:
            raise Abstain(f"contradiction: two tie bands for {metric}")
        out.ties[metric] = band
        out.notes[f"ties.{metric}_rel"] = f"from {t.s[a:b].strip()!r}"
        out.tie_words.add(span[0])
        for _d, other, osp in said:   # "safety margin": each word of it names the band's metric
            if other == metric and not t.s[min(osp[1], span[1]):max(osp[0], span[0])].strip():
                out.tie_words.add(osp[0])
        t.take(*m.span())
        for w in re.finditer(r"\bwithin\b|" + _TIE_CUES.pattern, t.s[a:b]):
            t.take(a + w.start(), a + w.end())
        # the comparator of the band ranks nothing: "fuel differing by less than 1 % is a
        # tie, then the shortest" ("less than" is no reversal)
        for w in re.finditer(r"\b(?:less than|fewer than|under|below|at most|up to|no more"
                             r" than|not more than|by)(?=\s+$)", t.s[a:m.start()]):
            t.take(a + w.start(), a + w.end())


_DOMAIN = r"(?:domains?|regions?)"
_DOMAIN_END = (r"(?![\w'])(?=\s*(?:$|[,;.:(]|(?:and|or|nor|then|but|with|is|are|at|please|off"
               r"|forbidden|banned|excluded|prohibited|not|must|should|can|may|to|out|during|while"
               r"|throughout|for|in|on|when|along|as|if|entirely|completely|altogether"
               r"|anywhere|too|either|both|always|from|of|alone|untouched)\b))")
_DOMAIN_LIST = (r"([a-z])((?:\s*(?:,|and|or|nor|,\s*and|,\s*or)\s*(?:(?:the\s+)?" + _DOMAIN
                + r"\s+)?[a-z]" + _DOMAIN_END + r")*)")
_GO = r"(?:go|fly|move|travel|pass|venture|wander|route|cut|swing|drift|head|stray)"
# a domain forbidden as the place of no waypoint: "no waypoints in b or c", "don't put any
# waypoint in domain a", "never place a node inside d", "without a single stop in e"
_NO_POINT = (r"(?:no|not (?:a|any|one)|without (?:a|any)?|(?:do_not|never|must not|should not)"
             r" (?:put|place|plan|have|want|use|add|schedule|allow) (?:a|any|one)?)\s*(?:single )?"
             r"(?:way ?points?|nodes?|stops?|points?|burns?)(?: at all| whatsoever)?"
             r" (?:anywhere )?")
_AVOID_DOMAIN = re.compile(
    r"\b(?:avoid\w*|(?:stay|keep|steer)(?:ing)? (?:out of|clear of|away from|outside(?: of)?)"
    # someone kept out: "the thermal team wants us out of domain e"
    r"|(?:us|it|the chaser|the plan) out of"
    r"|keepout of|(?:never|do_not|not|must not|should not|will not) (?:" + _GO
    + r" (?:in|in ?to|to|through|near)|enter\w*|visit\w*|use|touch\w*|go(?:es)?)"
    r"|" + _NO_POINT + r"(?:in|inside|within|near)"
    r"|nothing in|(?:spend\w* )?no time in|not (?:in|through)|no|not|forbid\w*|exclud\w*"
    r"|without|ban|skip|bypass"
    r"|rule out|leave out|banned|barred)\s+(?:the\s+)?" + _DOMAIN + r"\s*[:=]?\s*" + _DOMAIN_LIST
    + r"\b|\b(?:forbid\w*|exclud\w*|banned|avoid|no[\s-]go|off[\s-]limits)\s*[:=]\s*(?:the\s+)?"
    + _DOMAIN + r"\s+" + _DOMAIN_LIST + r"\b")
_AVOID_LETTER = re.compile(
    r"\b(?:avoid\w*|(?:stay|keep|steer)(?:ing)? (?:out of|clear of|away from|outside(?: of)?)"
    r"|keepout of|(?:never|do_not|not|must not|should not|will not|may not) (?:" + _GO
    + r" (?:in|in ?to|through)|enter\w*|visit\w*|touch\w*)|" + _NO_POINT
    + r"(?:in|inside|within|near)"
    # forbidden by a verb of refusal: "forbid b", "exclude c and d"
    r"|forbid\w*|exclud\w*|ban|rule out)\s+([a-z])((?:\s*(?:,|and|or|nor"
    r"|,\s*and|,\s*or)\s*[a-z](?![\w']))*)(?![\w'])(?=\s*(?:$|[,;.:(]|(?:and|but|then|while"
    r"|please|too|either|at all|entirely|completely|altogether)\b))")
"""Domains forbidden by their letters alone: "keep out of d", "do not enter e", "avoid c
and e"."""
_DESCRIBED = re.compile(r"\s*[,;]?\s*\(?\s*(?:(?:it|they|which|that)(?:'s| is| are| lies?| sits?)"
                        r"|i\.e\.?|the ones?)\s+(?:the (?:one|region|domain|half|part) )?"
                        r"(?:(?:too |very )?close to|next to|on|along|in|at|behind|ahead|in front"
                        r"|near|around|toward|towards|below|above|just|right|directly|off|aft"
                        r"|trailing|leading)\b"
                        r"(?:(?!\b(?:and|but|then|so|while)\b)[^,;.)])*\)?")
"""Where a forbidden domain lies, said after it: "stay out of e, it's on the V-bar axis
behind the chief": a description, no slot."""
_DESCRIBED_PAREN = re.compile(r"\s*\(\s*(?:(?:too |very )?close to|next to|on|along|behind|ahead"
                              r"|in front|near|around|toward|towards|below|above|aft|trailing"
                              r"|leading)\b[^()]*\)")
"""Where a forbidden domain lies, said in parentheses alone: "avoid e (behind the chief)"."""
_DOMAIN_OFF = re.compile(
    r"\b(?:the\s+)?" + _DOMAIN + r"\s+" + _DOMAIN_LIST + r"\s+(?:(?:is|are)\s+)?(?:off[\s-]limits"
    r"|forbidden|not allowed|banned|excluded|prohibited|to be avoided|out of bounds|no[\s-]go"
    r"|alone|untouched)\b")
_MISSION_NOUNS = r"flyby|circumnavigation|fly-around|ducking|inspection|pass"
"""The mission a plan's end may be said of ("wrap up the flyby on +V-bar"): its name is kept
for `_missions` when the end is taken (`_take_end`)."""
_END = (r"(?:end\w*|finish\w*|terminat\w*|terminal|arriv\w*|conclud\w*|stop\w*|settl\w*"
        r"|wind(?:s|ing)? (?:(?:it|things|everything) )?up|wrap(?:s|ping)? (?:(?:it|things"
        r"|everything) )?up|(?:final|last|terminal)(?: position| waypoint"
        r"| point| state| location)"
        r"|final"
        r"|end ?point|end state|come to rest|park\w*|remain at the end"
        # the place the plan comes out at is where it ends: "come out behind it on -V-bar"
        r"|c[ao]me(?:s)? out|emerg\w*"
        # where the plan returns to is where it ends: "come back to domain a"
        r"|(?:return\w*|c[ao]me(?:s)? back|go(?:es)? back|head\w* back) to)"
        # a noun of the place: "arrival point: region e"
        r"(?:\s+(?:point|position|waypoint|location|spot))?(?:\s*[:=]\s*|\s+)"
        r"(?:(?:the|this|our|its) (?:transfer|trajectory|plan|manoeuvre|motion|approach|mission"
        r"|path|run|" + _MISSION_NOUNS + r")(?: (?:pass|manoeuvre|mission|run))?\s+)?"
        r"(?:(?:it|things|everything)\s+)?(?:up\s+)?"
        r"(?:(?:should|must|has to|needs to|is to|will|shall|to|is)\s+)?"
        r"(?:be\s+|lie\s+|sit\s+|be located\s+|be placed\s+"
        # "the last waypoint goes in domain c"
        r"|goe?s?\s+|lies\s+|sits\s+|falls\s+|lands\s+)?"
        r"(?:(?:somewhere|anywhere|exactly|right|directly|safely|up|back|close|just|slightly"
        r"|well)\s+){0,2}")
_END_DOMAIN = re.compile(r"\b" + _END + r"(?:(?:in|at|on|inside|within)\s+)?(?:the\s+)?"
                         + _DOMAIN + r"\s+([a-z])\b"
                         r"|\b(?:in\s+)?(?:the\s+)?" + _DOMAIN + r"\s+([a-z])\s+at the end\b"
                         r"|\b(?:terminal|end|final|arrival|ending) (?:domain|region)\s*(?:[:=]|is"
                         r"|should be|must be)?\s*([a-z])\b"
                         r"|\b" + _END + r"(?:in|at|inside)\s+([a-z])(?=\s*(?:$|[,;.)]|(?:via|using"
                         r"|through|then|and|please|by way of)\b))"
                         r"|\b(?:terminal|end|final|finish)\s+([a-z])(?=\s*(?:$|[,;.]))")
"""The domain the plan ends in, also with its letter alone at the end of its clause ("end in
d,", "end in c via X") or after a label ("terminal: d")."""
_SIDES = (r"(\+vbar|ahead(?: of (?:(?:the )?(?:target|chief)|it))?|in front(?: of (?:(?:the )?"
          r"(?:target|chief)|it))?|leading(?: (?:the )?(?:target|chief)| it)?|forward of (?:the )?"
          r"(?:target|chief)|-vbar|behind(?: (?:the )?(?:target|chief)| it)?|trailing(?: (?:the )?"
          r"(?:target|chief)| it)?|aft of (?:the )?(?:target|chief)"
          r"|(?:the )?centre(?: (?:on|at|of) (?:the )?(?:target|chief|client|it))?"
          r"|around (?:the )?(?:target|chief))")
_END_SIDE = re.compile(r"\b" + _END + r"(?:(?:on|at|in)\s+)?(?:the\s+)?" + _SIDES
                       + r"(?:\s+(?:on|at)\s+(?:the\s+)?(\+vbar|-vbar))?(?:\s+(?:side|half|axis))?")


_AVOID_SIDE = re.compile(
    # "avoid the region behind the target entirely": the region said with the verb
    r"\b(?:avoid\w*(?: (?:being|going|flying|passing|drifting|the (?:region|space|area|half"
    r"|side|zone)))?|(?:stay|keep)\w* out of the"
    r" (?:region|space|area|half) |(?:do_not|never|not|must not|should not|will not)"
    r" (?:ever )?(?:go|fly|move|drift|wander|pass|venture|end up|get|be|spend time)"
    # no waypoint there: "nothing in front of the target"
    r"|nothing|no (?:way ?points?|nodes?|stops?)(?: at all)?)\s+"
    r"(?:(behind|ahead of|in front of|aft of|trailing|leading) (?:the )?(?:target|chief)"
    r"|(behind|in front|aft)(?=\s*(?:$|[,;.]|at all|ever)))"
    r"(?: at all| ever| entirely| completely| altogether)?\b")
"""A half of the V-bar forbidden: behind the chief is domains d and e, ahead b and c; the
chief may go unsaid ("never go behind")."""
_SIDE_END = re.compile(r"(?<![\w+-])(?:(?:on|at|in)\s+)?(?:the\s+)?(\+vbar|-vbar|ahead|behind"
                       r"|in front|trailing|leading)(?: of)?(?: (?:the )?(?:target|chief))?"
                       r"(?:\s+(?:side|half))?\s+(?:at the end"
                       r"|end(?:ing|point| point)?|finish|terminal (?:side|point|position)"
                       r"|final (?:side|point|position))\b(?!\s+(?:in|at|on)\b)")


def _domains(t: _Text, out: _Builder) -> None:
    def letters(m: re.Match[str]) -> list[str]:
        k = 1 if m.group(1) is not None else 3   # the label form: "forbidden: domain b"
        got = [m.group(k)] + re.findall(r"\b([a-z])\b", re.sub(
            r"\b(?:and|or|nor|the)\b|\b" + _DOMAIN + r"\b", " ", m.group(k + 1) or ""))
        bad = [d for d in got if d not in "abcde"]
        if bad:
            raise Abstain(f"unknown domain {bad[0]!r} (domains are a to e)")
        return got

    for pat in (_AVOID_DOMAIN, _DOMAIN_OFF, _AVOID_LETTER):
        for m in pat.finditer(t.s):
            out.forbidden_domains += [d for d in letters(m) if d not in out.forbidden_domains]
            said = _DESCRIBED.match(t.s, m.end()) or _DESCRIBED_PAREN.match(t.s, m.end())
            t.take(m.start(), m.end() if said is None else said.end())
    for m in re.finditer(r"\b(?:avoid\w*|(?:stay|keep|steer)(?:ing)? (?:off|clear of|away from"
                         r"|out of)|keepout of|away from|off|(?:do_not|never|not) (?:go|fly|move"
                         r"|drift|wander) (?:near|to|onto|on|along)"
                         r"|" + _NO_POINT + r"(?:on|along|near|in))"
                         r"\s+(?:the\s+)?([+-]?)vbar"
                         r"(?: axis)?(?![\w+-])(?:\s+(?:entirely|completely|altogether))?"
                         r"(?:\s*,?\s*(?:on )?(?:both|either) (?:sides?|halves|half|ends?)"
                         r"(?: of it)?)?"
                         # its domains said again: "stay off the V-bar axis (domains c and e)"
                         r"(?:\s*[,(]\s*(?:i\.e\.?,?\s*|that is,?\s*|namely\s*)?(?:the\s+)?"
                         r"domains? ([ce])(?:\s*(?:,|and|or)\s*([ce]))?\s*\)?)?", t.s):
        # "avoid the V-bar axis, both sides", "no waypoints on the V-bar"
        if _reason(t, t.clause(m.start())[0]):
            continue   # where something lies, in a clause of reasons: "the sun is off the V-bar"
        axis: list[str] = list({"+": "c", "-": "e"}.get(m.group(1), "ce"))
        if m.group(2) is not None:   # its domains said again: "(domains c and e)"
            axis = [d for d in (m.group(2), m.group(3)) if d]
        out.forbidden_domains += [d for d in axis if d not in out.forbidden_domains]
        t.take(*m.span())
    for m in _AVOID_SIDE.finditer(t.s):   # "do not go behind the chief"
        half = ("b", "c") if _side(m.group(1) or m.group(2)) == "+v" else ("d", "e")
        out.forbidden_domains += [d for d in half if d not in out.forbidden_domains]
        t.take(*m.span())
    for m in _SIDE_END.finditer(t.s):   # "+V-bar end", "on the +V-bar side at the end"
        _terminal(out, "side", _side(m.group(1)), m.group(0))
        t.take(*m.span())
    for m in _END_SIDE.finditer(t.s):   # "end ahead of the chief (in domain b)"
        for g in (m.group(1), m.group(2)):
            if g is not None:
                _terminal(out, "side", _side(g), m.group(0))
        end = m.end()
        dom = _IN_DOMAIN.match(t.s[end:])
        if dom is not None:
            _terminal(out, "domain", _domain(dom.group(1) or dom.group(2)),
                      m.group(0) + dom.group(0))
            end += dom.end()
        end = _sides_again(t, out, end, m.group(0))
        dom = _IN_DOMAIN.match(t.s[end:])
        if dom is not None:   # the domain after the side said twice: "..., on -V-bar, in e"
            _terminal(out, "domain", _domain(dom.group(1) or dom.group(2)),
                      m.group(0) + dom.group(0))
            end += dom.end()
        _take_end(t, m.start(), end)
    for m in _END_DOMAIN.finditer(t.s):   # "end in domain b (ahead of the chief)"
        _terminal(out, "domain", _domain(m.group(1) or m.group(2) or m.group(3)
                                         or m.group(4) or m.group(5)), m.group(0))
        end = m.end()
        side = _THEN_SIDE.match(t.s[end:])
        if side is not None:
            _terminal(out, "side", _side(side.group(1)), m.group(0) + side.group(0))
            end = _sides_again(t, out, end + side.end(), m.group(0))
        _take_end(t, m.start(), end)
    for m in _TO_SIDE_THERE.finditer(t.s):   # "goes from +V-bar to -V-bar and ends there"
        _terminal(out, "side", _side(m.group(1)), m.group(0))
        t.take(*m.span())
    for m in _TOWARD_SIDE.finditer(t.s):   # "fly past the target toward the -V-bar side"
        _terminal(out, "side", _side(m.group(2)), m.group(0))
        t.take(*m.span(1))   # the motion may name the mission: "fly past"
    loose = re.search(r"\b" + _DOMAIN + r"\s+([a-z])\b", t.s)
    if loose:
        _domain(loose.group(1))
        raise Abstain(f"could not place {loose.group(0)!r} (avoid it, or end in it?)")


_IN_DOMAIN = re.compile(r"(?:\s*,?\s+(?:in|at|inside)|\s*,)\s+(?:the\s+)?" + _DOMAIN
                        + r"\s+([a-z])\b|\s*,?\s+(?:in|inside)\s+([a-z])(?=\s*(?:$|[,;.]))")
"""The domain said after the side the plan ends on: "end ahead, in domain b", "finish
ahead, in c"."""
_THEN_SIDE = re.compile(r"\s*,?\s*(?:(?:that is|that's|i\.e\.?|ie|namely|which is|meaning"
                        r"|in other words)\s*,?\s*)?(?:(?:on|at|in)\s+)?(?:the\s+)?" + _SIDES
                        + r"(?:\s+(?:side|half))?(?![\w+-])")
"""The side said again after the end, also in other words: ", ahead of the chief", ",
that is on the +V-bar"."""
_TOWARD_SIDE = re.compile(
    r"\b(?:flyby|fly past|fly by|pass(?:es|ing)? by|go(?:es|ing)? past|sweep\w* past|fly\w*"
    r"|flies|head\w*|go|goes|going|mov\w*|travel\w*|swing\w*|sweep\w*|cross\w*|exit\w*"
    r"|pass\w*)\b(?:(?!\b(?:and|then|but|or)\b)[^,;.:]){0,40}?"
    r"\b((?:toward|towards|over to|out to|across to|round to|around to)\s+(?:the\s+)?"
    r"(\+vbar|-vbar)(?:\s+(?:side|half))?)(?![\w+-])")
"""A motion said toward a half of the V-bar, where the plan ends: "fly past the target
toward the -V-bar side", "flyby toward the +V-bar"."""


_TO_SIDE_THERE = re.compile(
    r"(?:\bfrom (?:the )?" + _SIDES.replace("(", "(?:", 1) + r"(?:\s+(?:side|half))?\s+)?"
    r"\b(?:to|toward|towards|over to|round to|around to)\s+(?:the\s+)?" + _SIDES
    + r"(?:\s+(?:side|half))?\s*,?\s*(?:and\s+|then\s+|before\s+)?(?:end\w*|finish\w*|stop\w*"
    r"|settl\w*|stay\w*|remain\w*|wrap\w* up|park\w*)(?:\s+up)?\s+(?:there|at it|on it)\b")
"""The side a motion goes to, where the plan ends: "goes from +V-bar to -V-bar and ends
there", "moves toward the -V-bar side, finishing there"."""


def _sides_again(t: _Text, out: _Builder, end: int, said: str) -> int:
    """Where the side said again after `end` ends ("on +V-bar, in front of the chief",
    "ahead of the target on the +V-bar"), each set as the terminal side."""
    again = _THEN_SIDE.match(t.s[end:])
    while again is not None and again.group(1) not in ("centre", "the centre"):
        _terminal(out, "side", _side(again.group(1)), said + again.group(0))
        end += again.end()
        again = _THEN_SIDE.match(t.s[end:])
    axis = _ON_AXIS.match(t.s[end:])   # "behind the chief, on the V-bar axis, in domain e"
    return end + axis.end() if axis is not None else end


_ON_AXIS = re.compile(r"\s*,?\s*(?:on|along|at)\s+(?:the\s+)?vbar(?:\s+(?:axis|line))?(?![\w+-])")
"""The unsigned V-bar axis said after the side the plan ends on: where that side lies."""


def _take_end(t: _Text, a: int, b: int) -> None:
    """Take the end said in `a:b` but the mission it names: "wrap up the flyby on +V-bar"."""
    kept = [(a + m.start(), m.group(0)) for m in re.finditer(
        r"\b(?:flyby|circumnavigation|fly-around|ducking)\b", t.s[a:b])]
    t.take(a, b)
    for pos, word in kept:
        t.s = t.s[:pos] + word + t.s[pos + len(word):]


def _domain(letter: str) -> str:
    if letter not in "abcde":
        raise Abstain(f"unknown domain {letter!r} (domains are a to e)")
    return letter


def _side(word: str) -> str:
    if word.startswith(("+vbar", "ahead", "in front", "leading", "forward")):
        return "+v"
    if word.startswith(("-vbar", "behind", "trailing", "aft")):
        return "-v"
    return "center"


def _terminal(out: _Builder, key: str, value: str, said: str) -> None:
    old = out.terminal[key]
    if old is not None and old != value:
        raise Abstain(f"contradiction: the plan cannot end both {old!r} and {value!r}")
    out.terminal[key] = value
    out.notes[f"terminal.{key}"] = f"from {said.strip()!r}"


_FORBID = re.compile(r"\b(?:(?:rather\s+)?not\s+(?:want\s+to\s+)?see|(?:do_not|never)\s+want\s+to"
                     # "don't bother with X", "any behaviour except X", "everything but X"
                     r"\s+see|(?:do_not|never) bother with"
                     r"|(?:any|every)(?: behaviou?r| name| phase)? (?:except|but|other than)"
                     r"|(?:anything|everything|all) (?:except|but)"
                     r"|(?:do_not|never)\s+want\s+to"
                     r"\s+see|(?:do_not|never|not|must not|should not|will not|may not|can not)"
                     r"(?: use| include| do| fly| perform| want| have)?|no|without|avoid\w*"
                     r"|forbid\w*|exclud\w*|skip|neither|ban|disallow\w*|prohibit\w*"
                     r"|leave out|rule out|omit\w*|drop|refrain from|eliminat\w*|anything but"
                     r"|(?:stay|keep|steer) (?:away from|clear of))\b")
_REQUIRE = re.compile(r"\b(?:includ\w*|with|use|using|must use|require\w*|need\w*"
                      r"|(?:must|should|has to|have to|needs? to|will|shall) be"
                      r"|contain\w*|featur\w*|involv\w*|incorporat\w*|have|has|perform\w*"
                      r"|do|fly|execut\w*|want|add|via|by way of|by means of"
                      # a name put into the sequence: "put an X in there somewhere"
                      r"|put|insert\w*|slot|squeeze|fit|sneak|work|throw|schedul\w*"
                      # where in the sequence: "begin with X", "finish with Y", "only X"
                      r"|(?:begin\w*|start\w*|open\w*|finish\w*|end\w*|clos\w*|conclud\w*"
                      r"|wrap\w* up) with|let's see|only"
                      r"|(?:behaviour|phases?|sequence)(?=\s*:))\b")
_REQUIRED_AFTER = re.compile(r"\s*(?:phases?\s+)?(?:(?:is|are)\s+)?(?:required|needed|a must"
                             # its place in the sequence or a wish: "X as the last phase",
                             # "X in the middle", "X would be nice"
                             r"|as the (?:first|last|final|opening|closing|second|middle)"
                             r" (?:phase|leg|step|behaviou?r|manoeuvre|segment)"
                             r"|in the middle|at the (?:start|end|beginning)"
                             r"|would be (?:nice|good|great|welcome)|(?:is|are) welcome"
                             r"|mandatory|compulsory|necessary|essential|wanted|must be (?:used"
                             r"|included|in it|flown)|has to be (?:used|included|in it|flown)"
                             r"|should be (?:used|included|in it|flown)"
                             r"|(?:must|should|has to|needs to|is to|will) (?:be )?(?:a )?part of"
                             r" (?:the|this|our) (?:sequence|plan|trajectory|transfer|route)"
                             r"|(?:is|are) (?:(?:always|also|still) )?(?:a )?part of (?:the|this"
                             r"|our) (?:sequence|plan|trajectory|transfer|route)"
                             r"|(?:is|are) in (?:the|this|our) (?:sequence|plan))\b")
_FORBIDDEN_AFTER = re.compile(r"\s*(?:phases?\s+)?(?:(?:is|are)\s+)?(?:forbidden|not allowed"
                              # "leave X out of it", "keep X out of the plan", "not welcome"
                              r"|out of (?:it|this|the (?:plan|sequence|mix|picture|trajectory"
                              r"|transfer))|not welcome|unwelcome"
                              # "X and Y are out" (not "out of ..."): forbidden
                              r"|(?<=is )out(?! of)|(?<=are )out(?! of)"
                              r"|not permitted|banned|prohibited|excluded|off[\s-]limits"
                              r"|off the table|out of the question|not wanted|unwanted"
                              r"|(?:must|should|may|can) not be (?:used|included|flown)"
                              r"|(?:to|should) be avoided"
                              r"|(?:is|are|must|should) not (?:be )?(?:a )?part of (?:the|this"
                              r"|our) (?:sequence|plan|trajectory|transfer|route)"
                              r"|(?:is|are) not in (?:the|this|our) (?:sequence|plan))\b")
_ALLOWED_AFTER = re.compile(r"\s*(?:[:=]\s*)?(?:(?:is|are)\s+)?"
                            r"(?:(?:also|still|perfectly|totally|just)\s+)?"
                            r"(?:fine|ok|okay|allowed|permitted|acceptable|optional|alright"
                            r"|up to you|your call)\b")
"""Said after a behaviour, what neither requires nor forbids it: "X is fine"."""
_ANSWER = re.compile(r"\s*[:=]\s*(yes|no|never|required|forbidden|banned|a must|mandatory)\b")
_BEHAVIOUR_RE = re.compile(r"\b(" + "|".join(sorted(BEHAVIORS, key=len, reverse=True)) + r")\b")
_LIST_JOIN = re.compile(r"\s*(?:,|and|or|nor|plus|as well as|,\s*(?:and|or|nor)|,?\s*(?:and )?then"
                        r"|,?\s*followed by)\s*")
_IMPERATIVE = re.compile(r"\s*(?:(?:please|then|and|first|also|just|next|finally|so|now|start"
                         r"|begin|by)\s+)*(?:(?:with|to)\s+)?")
"""What may come before a behaviour said in words as an order at the start of its clause
("expand the RN separation", "then drift toward -V"): it is required (a bare identifier,
"expand_rn", is no order)."""
_VERB_NAMES = ("drift_", "expand_", "shrink_", "approach_", "retreat_")
_IN_ORDER = re.compile(r"\s*(?:(?:the (?:sequence|plan)|it|we) (?:should|must|will|can|shall)\s+)?"
                       r"(?:(?:please|just|so|now|and)\s+)*(?:first(?:ly)?|foremost|then|next"
                       r"|finally|lastly|after that|afterwards)\s*(?:(?:an?|the)\s+)?")
_ORDER_AFTER = re.compile(r"\s*(?:first(?:ly)?|to (?:start|begin)(?: with)?|to foremost)\b")
"""Names listed in the order they are flown, with no verb ("first X, then Y", "X first,
then Y"): required."""


def _behaviours(t: _Text, out: _Builder) -> None:
    """Each list of names ("X, Y and Z", "neither X nor Y") takes the cue said before it
    ("avoid", "use") or after it ("... are forbidden", "... is required")."""
    found = list(_BEHAVIOUR_RE.finditer(t.s))
    groups: list[list[re.Match[str]]] = []
    for m in found:
        if groups and _LIST_JOIN.fullmatch(t.s[groups[-1][-1].end():m.start()]):
            groups[-1].append(m)
        else:
            groups.append([m])
    for group in groups:
        first, final = group[0], group[-1]
        a, _b = t.labelled(first.start())   # "forbidden behaviours: X, Y"
        lead = max(0, a - 8)  # the clause's separator too: "with", "but"
        if a >= 5 and t.s[a - 5:a] == " with" or re.search(
                r"\b(?:anything|everything|all|any|every)(?: behaviou?r| name| phase)? but$",
                t.s[:a]):
            # the words before "with" or "but" are the cue's: "finish with X", "don't bother
            # with X", "everything but X"
            lead = t.clause(max(0, a - 6))[0]
        left = t.s[lead:first.start()]
        forbid, require = _last(_FORBID, left), _last(_REQUIRE, left)
        cue: re.Match[str] | None = None
        before: str | None = None
        if forbid is not None and (require is None or forbid.end() >= require.start()
                                   or re.fullmatch(r"\s*(?:\w+\s+)?(?:to\s+)?",
                                                   left[forbid.end():require.start()])
                                   # a label forbidden: "ban both ducking behaviours: X, Y"
                                   or require.group(0) in ("behaviour", "phase", "phases",
                                                           "sequence")):
            # "no X", "with no X"; "avoid using X", "do not want to include X"
            before, cue = "forbidden", forbid
        elif require is not None:
            before, cue = "required", require
        right = t.s[final.end():t.clause(final.start())[1]]
        post = _FORBIDDEN_AFTER.match(right) or _REQUIRED_AFTER.match(right)
        after = None if post is None else (
            "forbidden" if post.re is _FORBIDDEN_AFTER else "required")
        answer = _ANSWER.match(t.s[final.end():])   # "X: yes", "X: no"
        if post is None and answer is not None:
            post, after = answer, ("forbidden" if answer.group(1) in ("no", "never", "banned",
                                                                      "forbidden")
                                   else "required")
        if before == "required" and after == "forbidden" and cue is not None \
                and cue.group(0) == "with" and re.fullmatch(r"\s*(?:(?:the|a|an)\s+)?",
                                                            left[cue.end():]):
            before = None   # "the ducking with X forbidden": the word after the name says it
        allowed = None if post is not None else _ALLOWED_AFTER.match(t.s[final.end():])
        if before is None and after is None and allowed is not None:
            # "X is fine": no slot; taken with its joining words
            t.take(final.end(), final.end() + allowed.end())
            for prev, m in zip(group, group[1:], strict=False):
                t.take(prev.end(), m.start())
            for m in group:
                t.take(*m.span())
            continue
        if before is None and after is None and first.group(1).startswith(_VERB_NAMES) \
                and first.group(1) not in t.raw \
                and _IMPERATIVE.fullmatch(t.s[a:first.start()]) \
                and not any(w in NEGATORS for w in re.findall(r"[a-z_]+", t.s[a:t.clause(
                    final.start())[1]])):
            before = "required"   # said as an order: "expand the RN separation"
        joins = [t.s[p.end():q.start()] for p, q in zip(group, group[1:], strict=False)]
        lead_in = t.s[a:first.start()]
        said_first = _ORDER_AFTER.match(right)
        in_order = _IN_ORDER.fullmatch(re.split(r"[,;.:]", left)[-1]) is not None \
            or not lead_in.strip() and (said_first is not None or any(
                re.search(r"\b(?:then|followed by)\b", j) for j in joins))
        if before is None and after is None and in_order \
                and not any(w in NEGATORS for w in re.findall(r"[a-z_]+", t.s[a:t.clause(
                    final.start())[1]])):
            before = "required"   # listed in the order flown: "first X, then Y"
            t.take(a, first.start())
            if said_first is not None:   # "X first, then Y"
                t.take(final.end(), final.end() + said_first.end())
        if before is None and after is None:
            raise Abstain(f"could not place behaviour {first.group(1)!r}: required or "
                          "forbidden?")
        which: list[str] = [str(before or after)] * len(group)
        joins = [t.s[p.end():q.start()] for p, q in zip(group, group[1:], strict=False)]
        if "required" in which and any(re.search(r"\bor\b", j) for j in joins):
            raise Abstain(f"could not place {t.s[first.start():final.end()]!r}: one of "
                          "them is a choice, and the intent file requires each behaviour "
                          "it names")
        if after is not None and before is not None and after != before:
            # "use X, Y is not allowed": the words after the list name its last part
            cut = max((k for k in range(1, len(group)) if t.s[group[k - 1].end():
                       group[k].start()].strip() == ","), default=None)
            if cut is None:
                raise Abstain(f"contradiction: {final.group(1)!r} is said to be both "
                              f"{before} and {after}")
            which = [before] * cut + [after] * (len(group) - cut)
        out.groups.append((final.end(), set(which)))
        for m, w in zip(group, which, strict=True):
            lst = out.forbidden if w == "forbidden" else out.required
            other = out.required if w == "forbidden" else out.forbidden
            if m.group(1) in other:
                raise Abstain(f"contradiction: {m.group(1)!r} is both required and forbidden")
            if m.group(1) not in lst:
                lst.append(m.group(1))
        if cue is not None and cue.group(0) not in ("behaviour", "phase", "phases", "sequence"):
            t.take(lead + cue.start(), lead + cue.end())   # a label keeps its count: "1 phase:"
        if post is not None:
            t.take(final.end(), final.end() + post.end())
        for prev, m in zip(group, group[1:], strict=False):
            t.take(prev.end(), m.start())   # the joining words
        for m in group:
            t.take(*m.span())


def _last(pat: re.Pattern[str], text: str) -> re.Match[str] | None:
    got = list(pat.finditer(text))
    return got[-1] if got else None


_PHASE = r"(?:phases?|behaviour|legs?|manoeuvre|segments?|steps? of the sequence)"


def _phases(t: _Text, out: _Builder) -> None:
    pats = ((re.compile(r"\b(?:at most|no more than|not more than|up to|max(?:imum)?(?: of)?"
                        r"|limit\w*(?: it| this| the plan| us| that)? to|keep it to|just|only"
                        r"|a maximum of)\s+" + NUM + r"\s+" + _PHASE + r"\b"), 0),
            (re.compile(r"\b(?:fewer than|less than|under)\s+" + NUM + r"\s+" + _PHASE
                        + r"\b"), 1),
            (re.compile(r"\b" + NUM + r"\s+" + _PHASE + r"\s+(?:at most|or fewer|or less|max"
                        r"|maximum|tops|at the most|only|in total|at the very most)\b"), 0),
            (re.compile(r"\b(?:do_not|never|not|must not|should not|will not|may not)(?:\s+\w+)?"
                        r"\s+(?:more than|over|exceed\w*|above)\s+" + NUM + r"\s+" + _PHASE
                        + r"\b"), 0),
            (re.compile(r"\b" + _PHASE + r"\s*(?:[:,=]\s*)?(?:at most|no more than|not more than"
                        r"|up to|max(?:imum)?(?: of)?)\s+" + NUM + r"(?!\s*(?:" + UNIT_RE
                        + r")\b)"), 0),
            (re.compile(r"\b" + _PHASE + r"\s*(?:[:,=]\s*)?(?:fewer than|less than|under)\s+"
                        + NUM + r"(?!\s*(?:" + UNIT_RE + r")\b)"), 1),
            (re.compile(r"(?<![\w.])(?<!than )(?<!under )(?<!least )" + NUM + r"\s+"
                        + _PHASE + r"(?! of (?:the )?(?:plan|sequence))\b"), 0))
    for p, fewer in pats:
        for m in p.finditer(t.s):
            n = _num(m.group(1)) - fewer
            if n != int(n) or not 1 <= n <= 3:
                raise Abstain(f"max_phases: {m.group(0)!r} (a plan has 1 to 3 phases)")
            if out.max_phases is not None and out.max_phases != int(n):
                raise Abstain("contradiction: two largest numbers of phases")
            out.max_phases = int(n)
            out.notes["max_phases"] = f"from {m.group(0).strip()!r}"
            t.take(*m.span())


_MISSIONS = ((r"circumnav\w*|orbit (?:the )?(?:target|chief|client)"
              r"|circl\w* (?:a?round )?(?:the )?(?:target|chief|client|it)"
              # "fly around it", also as one word: "a fly-around", "a go-around"
              r"|(?:fly|go|loop|travel|move|swing)(?: all the way)?[\s-]a?round(?: (?:the )?"
              r"(?:target|chief|it))?"
              r"|orbit a?round|(?:a )?(?:full )?(?:lap|loop|circuit|ring) (?:a?round|of)"
              r"(?: (?:the )?(?:target|chief|it))?|encircl\w*",
              "circumnavigation"),
             (r"flyby|fly past|pass by|go past|sweep past|pass (?:the )?(?:target|chief)",
              "flyby"),
             (r"ducking|duck\w*(?: (?:under(?:neath)?|beneath|below))?|dive (?:under(?:neath)?"
              r"|beneath|below)|(?:pass\w*|go|fly|move|dip|slip)\s+(?:under(?:neath)?|beneath"
              r"|below) (?:the )?(?:target|chief|it)|under(?:neath)? (?:the )?(?:target"
              r"|chief)", "ducking"))


_KIND_OF_NAMES = re.compile(r"\s+(?:behaviou?rs?|variants|ones|names|options|kinds|types)\b")
"""A mission's word that names a kind of behaviour names ("the ducking behaviours", "both
ducking variants"), no mission."""


_MISSION_DENIED = re.compile(r"\b(?:forbid\w*|avoid\w*|exclud\w*|ban|rule out|no|not|never"
                             r"|without|skip|instead of)\s+(?:(?:a|an|the|any)\s+)?$")


def _missions(t: _Text, out: _Builder) -> None:
    for pat, name in _MISSIONS:
        for m in re.finditer(r"\b(?:" + pat + r")\b", t.s):
            if t.s[m.start():m.end()] != m.group(0):
                continue   # taken with a denied mission just before: "avoid ducking under it"
            if _KIND_OF_NAMES.match(t.s, m.end()):
                continue   # "forbid both ducking behaviours": the names, not the mission
            denied = _MISSION_DENIED.search(t.s, t.clause(m.start())[0], m.start())
            if denied is not None:
                # "forbid a flyby", "no circumnavigation": not the mission to fly (the
                # intent file names only that one); the words place nothing
                rest = re.match(r"(?:\s+(?:under(?:neath)?|beneath|below|a?round|past|by)\s+"
                                r"(?:the\s+)?(?:target|chief|client|it)\b)?", t.s[m.end():])
                end = m.end() + (rest.end() if rest else 0)
                t.context.append((denied.start(), end))
                t.take(denied.start(), end)
                continue
            if out.mission is not None and out.mission != name:
                raise Abstain(f"contradiction: two missions ({out.mission} and {name})")
            out.mission = name
            out.notes["mission"] = f"from {m.group(0)!r}"
            t.take(*m.span())


_CUE_RES = tuple((re.compile(r"\b(?:" + p + r")\b"), k) for p, k in CUES.items())


def _nearest_cue(t: _Text, qa: int, qb: int) -> tuple[str, tuple[int, int]] | None:
    a, b = t.labelled(qa)
    own = t.clause(qa)[0]
    best: tuple[int, str, tuple[int, int]] | None = None
    for pat, kind in _CUE_RES:
        for m in pat.finditer(t.s[a:b]):
            s0, s1 = a + m.start(), a + m.end()
            if s1 < own and not re.fullmatch(_GAP, t.s[s1:own]):
                continue  # a label's cue only when the label ends with it: "margin:"
            if s1 <= qa:
                d = qa - s1
            elif s0 >= qb:
                d = s0 - qb
                if d > 16:   # a cue after the number: "12 m of margin", "45 m away"
                    continue
            else:
                continue
            if kind == "tf" and _in_metric_phrase(t.s, s0):
                continue   # "how long it takes" is a metric: its number has its own unit
            if kind == "tf" and m.group(0) == "in" and best is not None:
                continue  # "in" is the weakest cue
            if best is None or (d, s0 - s1) < (best[0], best[2][0] - best[2][1]):
                best = (d, kind, (s0, s1))   # the nearest, then the longest
    return None if best is None else (best[1], best[2])


_UPPER_BEFORE = re.compile(r"\b(?:" + UPPER + r")\s*(?:(?:of|an?)\s+)?$")
_LOWER_BEFORE = re.compile(r"\b(?:" + LOWER + r")\s*(?:(?:of|an?)\s+)?$")
_AFTER = re.compile(r"\s*(" + UPPER_AFTER + "|" + LOWER_AFTER + r")\b")
_LOWER_AFTER = re.compile(r"(?:" + LOWER_AFTER + r")$|(?:not|no|never) .*(?:less|fewer|lower"
                          r"|shorter|closer)$")
_AFTER_COMMA = re.compile(r"\s*,\s*(" + UPPER_AFTER + "|" + LOWER_AFTER + r")\b(?=\s*(?:$|[,;.:]))")
"""A comparator said after its number in a clause of its own: "half a day, tops"."""
_AFTER_NOT = re.compile(r"\s*,?\s*(?:(?:but|and)\s+)?((?:not|no|never) (?:(?:any|a|one|single|bit"
                        r"|second|minute|step|cm/s|mm/s|m)\s+){0,3}(?:more|less"
                        r"|longer|fewer|higher|lower|shorter|closer|later|further|farther)"
                        r"(?: than (?:that|this))?)\b(?!\s+than)(?=\s*(?:$|[,;.:]))")
"""A limit said after its number as what it must not pass: "1.5 cm/s, not more"."""


def _direction(t: _Text, qa: int, qb: int) -> tuple[str | None, tuple[int, int] | None]:
    """The comparator of the number at [qa, qb): said before it ("at most", turned round by
    a negation: "do not spend more than", "never drop below") or after it ("or less")."""
    a, _ = t.clause(qa)
    left = t.s[a:qa]
    found = []
    for pat, d in ((_UPPER_BEFORE, "upper"), (_LOWER_BEFORE, "lower")):
        m = pat.search(left)
        if m:
            found.append((m.start(), d, (a + m.start(), a + m.end())))
    if found:  # the longest comparator: "no less than" before "less than"
        _, d, span = min(found)
        neg = NEGATED_COMPARATOR.search(t.s[a:span[0]])
        if neg is not None:
            d = "lower" if d == "upper" else "upper"
            span = (a + neg.start(), span[1])
        again = _AFTER_COMMA.match(t.s[qb:]) or _AFTER.match(t.s[qb:])
        if again is not None and ("lower" if _LOWER_AFTER.match(again.group(1)) else "upper") == d:
            span = (span[0], qb + again.end())   # said twice: "no more than 2 orbits, tops"
        return d, span
    m = _AFTER.match(t.s[qb:]) or _AFTER_NOT.match(t.s[qb:]) or _AFTER_COMMA.match(t.s[qb:])
    if m:
        d = "lower" if _LOWER_AFTER.match(m.group(1)) else "upper"
        return d, (qb + m.start(), qb + m.end())
    return None, None


_WEAK_TF = frozenset({"within", "in"})
"""Time cues that are also comparators: beside a speed they bound a delta-v."""


def _bounds_dv(t: _Text, qa: int, qb: int, cue: tuple[int, int]) -> bool:
    """A speed beside a weak time cue bounds a delta-v when its clause names a delta-v or
    the cue follows the number ("4 cm/s in total"), and nothing in it names a time."""
    a, b = t.clause(qa)
    here = t.s[a:cue[0]] + " " + t.s[cue[1]:b]
    if any(pat.search(here) for pat, k in _CUE_RES if k == "tf"):
        return False
    return cue[0] >= qb or any(pat.search(here) for pat, k in _CUE_RES if k == "dv")


_KIND_OF_UNIT = {"speed": "dv", "time": "tf", "orbits": "tf", "steps": "tf",
                 "obs_steps": "obs"}
_METRIC_OF_KIND = {"dv": "fuel", "margin": "safety_margin", "range": "safety_margin",
                   "tf": "time", "obs": "observation"}
"""The metric a limit bounds: a rank said of a limit ranks it ("at least 25 m of clearance,
whatever it costs")."""
_LIMIT_WORDS = {"dv": "a delta-v", "margin": "a margin", "range": "a range",
                "tf": "a time of flight", "obs": "an observation time"}


def _quantities(t: _Text, out: _Builder) -> None:
    s0 = t.s
    for m in list(QUANTITY.finditer(t.s)):
        if not t.s[m.start():m.end()].strip():
            continue
        qa, qb = m.span()
        if _cause(t, t.clause(qa)[0]):
            continue   # "because the last pass burned 5 cm/s": a cause sets no limit
        value, unit = _num(m.group(1)), m.group(2)
        pre = None if unit is not None else _unit_before(t, qa)
        if pre is not None:  # "observation steps at least 4", "time in hours: under 12"
            unit = pre[0]
            t.take(*pre[1])
        ukind, factor = UNITS[unit] if unit else (None, 1.0)
        cue = _nearest_cue(t, qa, qb)
        kind = cue[0] if cue else None
        if ukind == "obs_steps" or (kind is None and ukind in _KIND_OF_UNIT):
            kind = _KIND_OF_UNIT[ukind] if ukind else None
        if (kind == "tf" and ukind == "speed" and cue is not None
                and t.s[cue[1][0]:cue[1][1]] in _WEAK_TF and _bounds_dv(t, qa, qb, cue[1])):
            kind = "dv"   # "delta-v within 0.04 m/s", "at most 4 cm/s in total"
        if kind == "tf" and ukind == "speed" and cue is not None:
            raise Abstain(f"{m.group(0)!r} is a speed where a time is meant")
        if kind is None:
            what = f"{m.group(0)!r}"
            raise Abstain(f"could not place {what}: which limit is it?" if ukind is None else
                          f"could not place {what}: a margin beyond the keep-out zone or a "
                          "range to the target?" if ukind == "distance" else
                          f"could not place {what}")
        if ukind is not None and ukind != "obs_steps":
            ok = {"dv": ("speed",), "margin": ("distance",), "range": ("distance",),
                  "tf": ("time", "orbits", "steps"), "obs": ("time", "steps")}[kind]
            if ukind not in ok:
                raise Abstain(f"{m.group(0)!r} is a {ukind.rstrip('s')} where "
                              f"{_LIMIT_WORDS[kind]} is meant")
        direction, dspan = _direction(t, qa, qb)
        if direction is None and cue is not None and cue[1][0] >= qb:
            direction, dspan = _late_direction(t, kind, cue[1][1])
        if direction is None:  # a limit's own sense: a budget, a deadline, a margin
            direction = "upper" if kind in ("dv", "tf") else "lower"
        want = "upper" if kind in ("dv", "tf") else "lower"
        if direction != want:
            raise Abstain(f"out of scope: {'a lower' if want == 'upper' else 'an upper'} "
                          f"limit on {_LIMIT_WORDS[kind][2:] if kind != 'obs' else 'observation'}"
                          f" ({m.group(0)!r})")
        if value <= 0 and kind != "margin":
            raise Abstain(f"{m.group(0)!r}: expected a positive value")
        spans = [(qa, qb)] + [x for x in (cue[1] if cue else None, dspan,
                                           pre[1] if pre else None) if x is not None]
        lo, hi = min(x[0] for x in spans), max(x[1] for x in spans)
        said = s0[lo:hi].strip() if pre is None else m.group(0) + " " + pre[0]
        if pre is not None:
            said = " ".join(s0[x[0]:x[1]].strip() for x in sorted(spans))
        _place(out, kind, value, unit, ukind, factor, said)
        out.limit_at.append((qa, _METRIC_OF_KIND[kind]))
        for x in spans:
            t.take(*x)
        _take_same_kind(t, kind, lo, hi)


_GAP = (r"(?:\s|[:=]|\b(?:of|is|are|be|must|should|shall|a|an|the|to|kept|keep|at|limit|limits"
        r"|cap|for"
        r"|ceiling|floor|requirement|constraint|bound)\b)*")


def _late_direction(t: _Text, kind: str, pos: int
                    ) -> tuple[str | None, tuple[int, int] | None]:
    """A comparator said at the end of the clause after the limit's cue words, the cue
    after the number: "12 m of keep-out clearance minimum", "3 cm/s of delta-v, max"."""
    pats = "|".join(p for p, k in CUES.items() if k == kind)
    m = re.match(_GAP[:-2] + r"|,|\b(?:" + pats + r")\b)*(" + UPPER_AFTER + "|" + LOWER_AFTER
                 + r")\b(?=\s*(?:$|[,;.:]))", t.s[pos:])
    if m is None:
        return None, None
    return ("lower" if _LOWER_AFTER.match(m.group(1)) else "upper",
            (pos, pos + m.end(1)))   # with the cue words before it


def _take_same_kind(t: _Text, kind: str, lo: int, hi: int) -> None:
    """Blank the other cue words of the limit just placed at [lo, hi): the ones of the
    same kind next to it, with only joining words between ("finish within", "a margin of
    at least 15 m beyond the keep-out zone", "fuel: at most 3 cm/s of delta-v")."""
    pats = r"\b(?:" + "|".join(p for p, k in CUES.items() if k == kind) + r")\b"
    while True:
        m = re.search(pats + _GAP + r"$", t.s[:lo])
        if m is None or not m.group(0).strip() or _in_metric_phrase(t.s, m.start()):
            break
        t.take(m.start(), lo)
        lo = m.start()
    while True:
        m = re.match(_GAP + pats, t.s[hi:])
        if m is None:
            return
        end = hi + m.end()
        if not re.fullmatch(_GAP, t.s[end:t.clause(end - 1)[1]]):
            return  # the cue starts another phrase: "3 cm/s fuel first"
        t.take(hi, end)
        hi = end


def _in_metric_phrase(s: str, pos: int) -> bool:
    """Whether the cue word at pos ends a longer metric phrase that is not a cue itself:
    the "takes" of "we do not mind how long it takes within 2 days"."""
    return re.search(r"\bhow long (?:it|this|that|the \w+) (?:takes?|lasts?)\s*$",
                     s[:pos] + s[pos:].split(" ", 1)[0]) is not None


def _unit_before(t: _Text, qa: int) -> tuple[str, tuple[int, int]] | None:
    """A unit said before its bare number: "observation steps at least 4", "duration in
    hours: under 12", "delta-v (cm/s) at most 3"."""
    a, _ = t.labelled(qa)
    left = t.s[a:qa]
    cmp = re.search(r"\b(?:" + UPPER + "|" + LOWER + r")\s*(?:of\s+)?$", left)
    if cmp is not None:
        left = left[:cmp.start()]
    m = re.search(r"(?<![\w'/])\(?\s*(?:(?:in|number of)\s+)?(" + UNIT_RE + r")\s*\)?"
                  r"\s*(?:[:=]|\b(?:is|are)\b)?\s*$", left)
    if m is None or m.group(1) in ("mm", "cm"):
        return None
    return m.group(1), (a + m.start(), a + m.end())


def _place(out: _Builder, kind: str, value: float, unit: str | None, ukind: str | None,
           factor: float, said: str) -> None:
    note = f"from {said!r}"
    if kind == "dv":
        if unit is None:
            note += ": no unit given, taken as m/s"
        out.set_limit("max_dv_mps", round(value * factor, 12), note)
    elif kind in ("margin", "range"):
        if unit is None:
            note += ": no unit given, taken as m"
        out.set_limit("min_margin_m" if kind == "margin" else "min_range_m",
                      round(value * factor, 9), note)
    elif kind == "tf":
        if ukind is None:
            raise Abstain(f"{said!r}: a time needs its unit (s, min, h, days, orbits, steps)")
        if ukind == "steps":
            if value != int(value):
                raise Abstain(f"{said!r}: a number of steps must be whole")
            out.set_limit("max_tf_steps", int(value), note)
        elif ukind == "orbits":
            out.set_limit("max_tf_s", value * out.period_s,
                          note + f" at the chief period {out.period_s:.1f} s")
        else:
            out.set_limit("max_tf_s", round(value * factor, 9), note)
    else:  # observation
        if ukind is None:
            raise Abstain(f"{said!r}: an observation needs its unit (steps, min, h)")
        if ukind in ("steps", "obs_steps"):
            if value != int(value):
                raise Abstain(f"{said!r}: a number of steps must be whole")
            out.set_limit("min_observation_steps", int(value), note)
        else:
            steps = math.ceil(value * factor / out.dt_s - 1e-9)
            out.set_limit("min_observation_steps", steps,
                          note + f" = {steps} steps of {out.dt_s:g} s")


_METRIC_RES = tuple((re.compile(r"\b(?:" + p + r")\b"), m) for p, m in METRIC_WORDS.items())
_ORDINAL_RES = tuple((re.compile(r"\b(?:" + p + r")\b"), k) for p, k in ORDINALS)


def _priority(t: _Text, out: _Builder) -> tuple[list[str], list[str]]:
    """(the order, the understood-as lines of it)."""
    mentions: list[tuple[int, str, int | None, bool]] = []   # pos, metric, ordinal, negated
    said = t.s
    scopes: set[tuple[int, int]] = set()
    orphans = _orphan_ordinals(t, said, [p for p, _m in out.limit_at])
    used: set[int] = set()
    for pat, metric in _METRIC_RES:
        for m in pat.finditer(t.s):
            _known_modifier(said, m.start(), m.group(0))
            a, b = t.scope(m.start())
            own = t.labelled(m.start())[1]
            if b > own and any(p.search(said, own, b) for p, _k in _METRIC_RES):
                b = own   # a label of metrics, ranked after its colon: "quick and cheap: time
                # first, fuel second" (the ranks said of metrics there are theirs)
            if _SCARCE.match(said, m.end(), b) and any(k == metric for _p, k in out.limit_at):
                t.take(*m.span())   # "propellant is tight, so keep it below 2 cm/s"
                continue
            scopes.add((a, b))
            clause = said[a:b]
            ranked = REVERSAL.sub(lambda x: " " * len(x.group(0)), clause)  # "secondary to"
            ordinal = next((k for p, k in _ORDINAL_RES if p.search(ranked)), None)
            if ordinal is None and t.clause(m.start())[0] in orphans:
                ordinal, span = orphans[t.clause(m.start())[0]]
                used.add(t.clause(m.start())[0])
                t.take(*span)
            neg = NEGATION.search(clause) is not None and POSITIVE.search(clause) is None
            t.take(*m.span())
            if not _reason(t, t.clause(m.start())[0]):   # "so that we can still see it"
                mentions.append((m.start(), metric, ordinal, neg))
    for start, (k, span) in orphans.items():
        # a rank said of a clause that names its metric only as a limit: "we want at least
        # 25 m of clearance, above all"
        end = t.clause(start)[1]
        limited = [x for x in out.limit_at if start <= x[0] < end]
        if start not in used and limited and not any(start <= x[0] < end for x in mentions) \
                and not _reason(t, start):
            mentions.append((limited[0][0], limited[0][1], k, False))
            t.take(*span)
    for a, b in t.clauses:
        # a rank said after a limit in its clause, the limit naming no metric word: "at
        # least 10 m of margin first", "finish within 3 hours above all" (not "within the
        # next 3 hours", "last at least 4 steps"; "first give us 12 m of clearance" is an
        # order in time)
        limited = [x for x in out.limit_at if a <= x[0] < b]
        if not limited or _reason(t, a) or any(a <= x[0] < b for x in mentions):
            continue
        ranked = REVERSAL.sub(lambda x: " " * len(x.group(0)), t.s[a:b])
        hit = next(((k, w) for p, k in _ORDINAL_RES for w in p.finditer(ranked)
                    if not re.match(r"\s*(?:\d|at |no |not |more |less |longer |under |over "
                                    r"|up to |for )", ranked[w.end():])
                    and (a + w.start() > limited[0][0] or w.group(0) == "above all")), None)
        if hit is not None:
            mentions.append((limited[0][0], limited[0][1], hit[0], False))
            t.take(a + hit[1].start(), a + hit[1].end())
    seconds = [x[0] for x in mentions if x[2] == 2]
    if seconds and not any(x[2] == 1 or x[0] < min(seconds) for x in mentions):
        # "inspect it for at least 12 steps ...; fuel matters next": the first limit said
        # before the second rank is the first
        ranked_metrics = {x[1] for x in mentions}
        first = [x for x in out.limit_at if x[0] < min(seconds) and x[1] not in ranked_metrics]
        if first:
            mentions.append((first[0][0], first[0][1], 1, False))
    strong = {x[1] for x in mentions if x[0] not in out.tie_words}
    # the metric of a tie band ranks only where no other word ranks it
    mentions = [x for x in mentions if x[0] not in out.tie_words or strong
                and x[1] not in strong]
    for a, b in scopes:  # the ordinal and negation words said of a metric
        ranked = REVERSAL.sub(lambda x: " " * len(x.group(0)), said[a:b])
        for pat in _PLAIN_ORDINALS:
            for m in pat.finditer(ranked):
                t.take(a + m.start(), a + m.end())
        for pat in (NEGATION, POSITIVE):
            for m in pat.finditer(said[a:b]):
                t.take(a + m.start(), a + m.end())
    mentions.sort()
    mentions = _reversed(t, mentions)
    slots: list[str | None] = [None] * 4
    last: list[str] = []
    seq: list[str] = []
    for _, metric, ordinal, neg in mentions:
        if neg or ordinal == 4:
            if metric in slots or metric in seq:
                raise Abstain(f"contradiction: {metric} is both important and last")
            if metric not in last:
                last.append(metric)
        elif ordinal is not None:
            if metric in last:
                raise Abstain(f"contradiction: {metric} is both important and last")
            if slots[ordinal - 1] not in (None, metric):
                raise Abstain(f"contradiction: {slots[ordinal - 1]} and {metric} both "
                              f"ranked {('first', 'second', 'third')[ordinal - 1]}")
            if metric in slots and slots.index(metric) != ordinal - 1:
                raise Abstain(f"contradiction: {metric} ranked twice")
            slots[ordinal - 1] = metric
        else:
            if metric in last:
                raise Abstain(f"contradiction: {metric} is both important and last")
            if metric not in seq and metric not in slots:
                seq.append(metric)
    rest = [m for m in seq if m not in slots] + [
        m for m in DEFAULT_ORDER if m not in seq and m not in slots and m not in last]
    for i in range(4):
        if slots[i] is None and rest and i < 4 - len(last):
            slots[i] = rest.pop(0)
    order = [m for m in slots if m is not None]
    order += [m for m in rest if m not in order]
    order += [m for m in last if m not in order]
    if not mentions:
        return list(DEFAULT_ORDER), ["priority: none said: the default order " +
                                     " > ".join(DEFAULT_ORDER)]
    named = [m for m in order if any(x[1] == m for x in mentions)]
    line = "priority: " + " > ".join(order)
    if not last:  # the file's priority: up to the last metric said
        order = order[:max(order.index(m) for m in named) + 1]
    if len(named) < 4:
        line += f" (said: {', '.join(named)}; the rest in the default order"
        line += ", the unimportant last)" if last else ")"
    return order, [line]


_PLAIN_ORDINALS = tuple(p for p, _k in _ORDINAL_RES)
_SCARCE = re.compile(r"\s*(?:(?:use|usage|supply|budget|reserves?|margin)\s+)?(?:is|are|'s"
                     r"|remains?|gets?|getting|running)\s+(?:(?:very|quite|really|a bit|rather"
                     r"|pretty|extremely|so|too|getting|a little)\s+)?(?:tight|limited|scarce"
                     r"|short|low|precious|at a premium|constrained|in short supply|running (?:out"
                     r"|low)|critical|finite)\b")
"""Said right after a metric word, a want of it ("propellant is tight"): where the text
bounds that metric, a reason for the limit, no rank."""


def _orphan_ordinals(t: _Text, said: str, limits: list[int]
                     ) -> dict[int, tuple[int, tuple[int, int]]]:
    """A rank said in a clause of its own ("and last, time", "observing it is nice to have
    but least important"): {the start of the clause of the metric it ranks: (the rank,
    where it is said)}. It ranks the metric of the next clause of its sentence, or where
    none follows or it says "that" or "it" ("that is the top priority"), of the clause
    before; a clause names a metric with a metric word or a
    limit (said at `limits`); only a clause with nothing but filler besides its rank word is
    such a rank."""
    def metrics(c: tuple[int, int]) -> bool:
        return any(p.search(said[c[0]:c[1]]) for p, _m in _METRIC_RES) \
            or any(c[0] <= x < c[1] for x in limits)

    def own_rank(c: tuple[int, int]) -> bool:
        ranked = REVERSAL.sub(lambda x: " " * len(x.group(0)), said[c[0]:c[1]])
        return any(p.search(ranked) for p, _k in _ORDINAL_RES) or NEGATION.search(ranked) \
            is not None

    out: dict[int, tuple[int, tuple[int, int]]] = {}
    cl = [c for c in t.clauses if any(w not in FILLER for w in re.findall(
        r"[a-z_']+", said[c[0]:c[1]])) or any(p.search(said[c[0]:c[1]]) for p, _k in _ORDINAL_RES)
        or any(c[0] <= x < c[1] for x in limits)]
    for i, (a, b) in enumerate(cl):
        if metrics((a, b)) or _reason(t, a):
            continue
        hits = [(k, x) for p, k in _ORDINAL_RES if (x := p.search(said[a:b])) is not None]
        if not hits:
            continue
        k, m = hits[0]
        rest = said[a:a + m.start()] + " " + said[a + m.end():b]
        if any(w not in FILLER for w in re.findall(r"[a-z_']+", rest)):
            continue
        nxt = cl[i + 1] if i + 1 < len(cl) else None
        prv = cl[i - 1] if i > 0 else None
        target = None
        back = re.search(r"\b(?:that|this|it|which)\b", rest) is not None
        if back and prv is not None and metrics(prv) and not own_rank(prv):
            target = prv   # "keep 20 m of margin; that is the top priority"
        elif nxt is not None and not re.search(r"[;.]", said[b:nxt[0]]) and metrics(nxt) \
                and not own_rank(nxt):
            target = nxt
        elif prv is not None and not re.search(r"[;.]", said[prv[1]:a]) and metrics(prv) \
                and not own_rank(prv):
            target = prv
        if target is not None and target[0] not in out:
            out[target[0]] = (k, (a + m.start(), a + m.end()))
    return out


def _known_modifier(s: str, pos: int, word: str) -> None:
    """Abstain when the word right before a metric word names another quantity:
    "communication time", "thermal margin", "power consumption"."""
    if word not in NOUN_METRICS:
        return
    prev = re.search(r"([a-z][a-z_']*)\s$", s[max(0, pos - 40):pos])
    if prev is None or prev.group(1) in MODIFIERS or prev.group(1) in NEGATORS \
            or prev.group(1).endswith(("'", "'s")):   # "the plans' margins"
        return   # a negation left unplaced abstains later, naming it
    start = pos - len(prev.group(0))
    if any(m.start() <= start < m.end() for p in (NEGATION, POSITIVE, *_PLAIN_ORDINALS)
           for m in p.finditer(s)):
        return   # "ignore time", "secondly fuel"
    if any(p.fullmatch(prev.group(1)) for p, _m in _METRIC_RES):
        return
    raise Abstain(f"unknown metric {prev.group(1) + ' ' + word!r} (the metrics are fuel, "
                  "time, observation and safety_margin)")


_FORWARD = re.compile(r"\b(?:over|before|above|ahead of|in front of|then|followed by|trumps?"
                      r"|beats?|outranks?|more important than|matters? more than|comes? before"
                      r"|ranks? above|ranked above|more than(?! \d))\b")
"""Said between two metrics, the first one ranks first: "time over fuel", "fuel ahead of
time", "we care about fuel more than time"."""


def _reversed(t: _Text, mentions: list[tuple[int, str, int | None, bool]]
              ) -> list[tuple[int, str, int | None, bool]]:
    """The mentions in the order they rank. Each pair of plain mentions next to each other
    says which ranks above: a reversal between them the second ("time is less important
    than fuel", "clearance comes after observation"), a forward word the first ("time over
    fuel", "fuel ahead of time"); where a reversal was said, the plain mentions are put in
    the order these pairs make ("safety below time, and time below observation"), and two
    pairs that say opposite things are a contradiction."""
    above: set[tuple[str, str]] = set()
    reversed_ = False
    subject: str | None = None   # the first metric of the last pair that said a rank
    for (p0, m0, o0, n0), (p1, m1, o1, n1) in zip(mentions, mentions[1:], strict=False):
        between = t.s[p0:p1]
        if m0 == m1 or o0 is not None or o1 is not None or n0 or n1 \
                or re.search(r"[;.]", between):
            subject = None
            continue
        rev = REVERSAL.search(between)
        fwd = _FORWARD.search(between)
        said = rev or fwd
        if subject is not None and said is not None and re.match(
                r"\s*,?\s*(?:but|yet|and|while)\s+(?:still\s+|also\s+)?$",
                between[:said.start()]):
            m0 = subject   # "fuel ahead of time but behind safety": fuel behind safety
        subject = m0 if said is not None else None
        if rev is not None:
            t.take(p0 + rev.start(), p0 + rev.end())
            above.add((m1, m0))
            reversed_ = True
        elif fwd is not None:
            above.add((m0, m1))
            if fwd.group(0) in ("ahead of", "in front of"):
                t.take(p0 + fwd.start(), p0 + fwd.end())
    for hi, lo in above:
        if (lo, hi) in above:
            raise Abstain(f"contradiction: {hi} is said to rank both above and below {lo}")
    if not reversed_:
        return list(mentions)
    plain = [x for x in mentions if x[2] is None and not x[3]]
    todo = list(dict.fromkeys(x[1] for x in plain))
    ranked: list[str] = []
    while todo:
        free = [m for m in todo if not any((o, m) in above for o in todo)]
        if not free:
            raise Abstain("contradiction: the metrics are ranked in a circle")
        ranked.append(free[0])
        todo.remove(free[0])
    pos = sorted(x[0] for x in plain)[:len(ranked)]
    return [x for x in mentions if x not in plain] + [
        (p, m, None, False) for p, m in zip(pos, ranked, strict=True)]


def _placed(before: str, after: str, a: int, b: int) -> bool:
    return before[a:b] != after[a:b]


def _leftover(t: _Text, s0: str, out: _Builder) -> None:
    """The words no pass placed: a number, a negation or a side word abstains (outside a
    clause of reasons); any other word is fine, unless its clause placed nothing and asks
    for something ("minimise the thermal load": an unknown metric) or is one or two bare
    words ("fuel, radiation, time"). So filler, politeness,
    hedges, reasons ("because the panels are fragile", "so that we can take pictures")
    and words about the mission's context set no slot and refuse nothing; a text that
    places nothing at all abstains."""
    bare = s0
    for a, b in t.context:   # words out of scope said as context place nothing
        bare = bare[:a] + " " * (b - a) + bare[b:]
    if not _placed(bare, t.s, 0, len(s0)):
        if REQUEST.match(s0):
            raise Abstain(f"out of scope: {s0.strip()[:40]!r} (intentguide plans passively "
                          "safe motion around the target; this asks for something else)")
        if OBJECTIVE.search(s0):
            raise Abstain(f"unknown metric in {s0.strip()[:40]!r} (the metrics are fuel, "
                          "time, observation and safety_margin)")
        raise Abstain(f"could not place {s0.strip()[:40]!r}: no metric, limit, mission, end, "
                      "behaviour or domain")
    for pm in POSITIVE.finditer(t.s):   # "not at the expense of clearance: at least 20 m"
        if _placed(s0, t.s, *t.clause(pm.start())):
            t.take(*pm.span())
    for m in re.finditer(r"[a-z_+\-/']+|\d+(?:\.\d+)?", t.s):
        w = m.group(0).strip("'")
        if not w or w in ("-", "+"):
            continue
        a, b = t.clause(m.start())
        if a == b:
            continue   # a joining word between clauses
        if _reason(t, a):
            continue
        if w[0].isdigit():
            raise Abstain(f"could not place {w!r}: which limit is it?")
        if w in SIDE_WORDS:
            raise Abstain(f"could not place {w!r}: where should the plan end?")
        if w in NEGATORS and _RESTATED.match(t.s, a, b):
            continue   # "avoid shrink_rn, we do not trust them": a reason for what came before
        if w in NEGATORS and _REFUSED_AGAIN.match(t.s, a, b) and _forbidden_before(out, a):
            continue   # "forbid X and Y, we never fly them here": the refusal said again
        if w in NEGATORS and _NOTHING_ELSE.fullmatch(t.s, a, b) and _required_before(out, a):
            continue   # "use X and then Y, nothing else": the names required, said again
        if w in NEGATORS:
            nxt = re.match(r"\s*([a-z_']+)", t.s[m.end():b])
            said = w + (" " + nxt.group(1) if nxt else "")
            raise Abstain(f"could not place {said!r}: what it denies is not clear")
        if w in FILLER or _placed(s0, t.s, a, b) or b + 1 in t.after_colon:
            continue
        words = " ".join(x for x in re.findall(r"[a-z_']+", t.s[a:b]) if x not in FILLER)
        if OBJECTIVE.search(s0[a:b]):   # "minimise the thermal load"
            raise Abstain(f"unknown metric {words!r} (the metrics are fuel, time, "
                          "observation and safety_margin)")
        req = REQUEST.match(s0[a:b])
        if req is not None:   # "use the robotic arm", "keep the antenna pointed at earth"
            raise Abstain(f"out of scope: {s0[a:b].strip()!r} (intentguide plans passively "
                          "safe motion around the target; this asks for something else)")
        if a in t.items and len(re.findall(r"[a-z_']+", s0[a:b])) <= 2 \
                and not all(x.endswith("ly") for x in words.split()):
            # a bare item of a list: "fuel, radiation, time"
            raise Abstain(f"could not place {words!r}: the metrics are fuel, time, "
                          "observation and safety_margin")


_RESTATED = re.compile(r"(?![^,;.]*\b(?:care|mind|matter|worry|bother|want|need|like to"
                       r"|prefer|important)\b)\s*(?:(?:we|i|they|you|the (?:team|crew"
                       r"|operators?))\s+)?(?:really\s+)?"
                       r"(?:do_not|never|not|can not|would not|will not)\s+(?:\w+\s+){0,2}?"
                       r"(?!(?:want|like|need|use|allow|permit|include|fly|do|have)\b)[a-z]+\s+"
                       r"(?:them|it|those|these|that|this one|either)\b"
                       r"(?:\s+(?:on|for|with|in|at|here|now|much|very|at all|anymore|any more"
                       r"|this|that|the|our|[a-z]+))*\s*$")
"""A clause that only says how the operator feels about what was just named, with a
pronoun for it: "we do not trust them on this vehicle", "the crew does not like it"."""


_REFUSED_AGAIN = re.compile(r"\s*(?:(?:we|i|they|you|the (?:team|crew|operators?))\s+)?(?:really"
                            r"\s+)?(?:do_not|never|not|can not|would not|will not)\s+(?:ever\s+)?"
                            r"(?:fly|use|do|want|include|perform|have|need|like)\s+(?:them|it"
                            r"|those|these|that|this one|either(?: of them)?)\b(?:\s+(?:on|for"
                            r"|with|in|at|here|now|anymore|any more|at all|this|that|the|our"
                            r"|[a-z]+))*\s*$")
"""A clause that says again that what was just forbidden is not flown: "we never fly them
here"."""


_NOTHING_ELSE = re.compile(r"\s*(?:(?:and|but|with|so)\s+)?(?:nothing|none|no|not any)\s+(?:else"
                           r"|others?|more|other (?:behaviou?rs?|phases?|names?|manoeuvres?)"
                           r"|besides)(?:\s+(?:at all|please|whatsoever|besides))?\s*")
"""Said after the names required: that they are all ("nothing else", "no others")."""


def _required_before(out: _Builder, a: int) -> bool:
    """Whether the last list of behaviour names before `a` was required, all of it."""
    before = [w for end, w in out.groups if end <= a]
    return bool(before) and before[-1] == {"required"}


def _forbidden_before(out: _Builder, a: int) -> bool:
    """Whether the last list of behaviour names before `a` was forbidden, all of it."""
    before = [w for end, w in out.groups if end <= a]
    return bool(before) and before[-1] == {"forbidden"}


def _reason(t: _Text, a: int) -> bool:
    """Whether the clause starting at `a` gives a reason or context: said after "because",
    "since", "so that", or starting with "as", "given that", "in order to", ... ."""
    return a in t.reasons or any(a <= r < a + 3 and not t.s[a:r].strip() for r in t.reasons)


_PURPOSE = re.compile(r"\s*(?:in order to|so as to|to allow|to let|to make sure|to keep|to give"
                      r"|that way|as (?:an?|agreed|discussed|usual|requested|mentioned|noted"
                      r"|planned|briefed|per)|per)\b")


def _cause(t: _Text, a: int) -> bool:
    """Whether the clause starting at `a` gives a cause ("because the last pass burned 5
    cm/s", "since the chief is 2 km away"): a number there sets no limit. A purpose ("so
    that we stay under 3 cm/s", "to keep the delta-v under 3 cm/s") or a reference ("as
    agreed", "as a maximum", "per the plan") may set one."""
    return _reason(t, a) and _PURPOSE.match(t.s[a:]) is None \
        and re.search(r"so that\s*$", t.s[max(0, a - 9):a]) is None


_QUESTION = re.compile(r"(?:^|[.!?;:]\s*)(?:what|what's|how(?! about)|where|when|which|who"
                       r"|why|is|are|do|does|did|have|has|am)\b[^.!?;]*\?")
"""A question ("how much fuel do we have left?"); "could you plan ...?" is a request."""


def parse_text(text: str, period_s: float, dt_s: float) -> Parsed:
    """The intent of `text` (module docstring), orbits converted with the chief period
    `period_s` and observation times with the step `dt_s`; Abstain when it will not
    guess."""
    if not isinstance(text, str):
        raise InputError("intent.text", "expected a string")
    s = normalise(text)
    if not re.search(r"[a-z0-9]", s):
        raise Abstain("nothing to place: the text is empty")
    question = _QUESTION.search(text.lower())
    if question is not None:
        raise Abstain(f"out of scope: {question.group(0).strip()!r} is a question; "
                      "intentguide plans, it does not answer")
    t = _Text.of(s)
    t.raw = text.lower()
    out = _Builder(period_s, dt_s)
    _refusals(t)
    _ties(t, out)
    _domains(t, out)
    _behaviours(t, out)
    _phases(t, out)
    _missions(t, out)
    _quantities(t, out)
    order, prio_lines = _priority(t, out)
    _leftover(t, s, out)
    data: dict[str, Any] = {
        "schema": INTENT_SCHEMA, "priority": order,
        "limits": dict(out.limits), "ties": {f"{m}_rel": v for m, v in out.ties.items()},
        "mission": out.mission, "terminal": dict(out.terminal),
        "required_behaviors": out.required, "forbidden_behaviors": out.forbidden,
        "forbidden_domains": sorted(out.forbidden_domains), "max_phases": out.max_phases,
        "text": text}
    try:
        intent = Intent.from_json(data)
    except InputError as exc:
        raise Abstain(f"contradiction: {exc.field.removeprefix('intent.')} {exc.expected}"
                      ) from None
    return Parsed(intent, prio_lines + _slot_lines(intent, out))


def _slot_lines(intent: Intent, out: _Builder) -> list[str]:
    units = {"max_tf_s": "s", "max_tf_steps": "steps", "max_dv_mps": "m/s",
             "min_margin_m": "m beyond the keep-out zone", "min_range_m": "m to the target",
             "min_observation_steps": "steps"}
    lines = []
    for k, v in intent.limits.given().items():
        lines.append(f"limits.{k}: {_fmt(v)} {units[k]} ({out.notes.get(k, '')})")
    for m in METRICS:
        band = intent.ties.band(m)
        if band:
            lines.append(f"ties.{m}_rel: {_fmt(band)} (values of {m} within "
                         f"{_fmt(100 * band)} % of the best count as equal)")
    if intent.mission is not None:
        lines.append(f"mission: {intent.mission} ({out.notes.get('mission', '')})")
    if intent.terminal.domain is not None:
        lines.append(f"terminal.domain: {intent.terminal.domain}")
    if intent.terminal.side is not None:
        lines.append(f"terminal.side: {intent.terminal.side}")
    if intent.required_behaviors:
        lines.append(f"required_behaviors: {', '.join(intent.required_behaviors)}")
    if intent.forbidden_behaviors:
        lines.append(f"forbidden_behaviors: {', '.join(intent.forbidden_behaviors)}")
    if intent.forbidden_domains:
        lines.append(f"forbidden_domains: {', '.join(intent.forbidden_domains)}")
    if intent.max_phases is not None:
        lines.append(f"max_phases: {intent.max_phases}")
    return lines
