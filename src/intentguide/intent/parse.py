"""Words -> intent: an offline, deterministic parser of what an operator says
(docs/CONCEPTS.md, "Intent in words").

It reads a small grammar over the project's vocabulary with regular expressions, in
passes that each consume the words they place:
1. refusals: requests out of scope (docking, capture, ...) and requests to enter the
   keep-out zone (a negative margin, "get within 5 m", "fly through the keep-out zone");
2. tie bands ("fuel within 5 % counts as equal");
3. domains (forbidden, terminal), the V-bar axis, the terminal side (+V-bar, ahead, ...);
4. behaviour names (Table 2, with `_`, `-` or spaces) with what is said of them
   (required: include, with, use, "... are required"; forbidden: no, without, avoid,
   never, neither ... nor, "... is not allowed"); one cue covers a list of names ("avoid
   X and Y", "no X, Y or Z"); a required choice ("X or Y is required") abstains;
5. the largest number of phases; the mission;
6. quantities (a number and its unit: m, km, mm/s, cm/s, m/s, s, min, h, days, orbits,
   steps; the unit may come before the number: "observation steps at least 4", "duration
   in hours: under 12"), each bound to the limit its nearest cue word names (fuel, margin,
   range, observation, deadline ...; a label before a colon counts: "margin: 11 m") or,
   without one, to its unit's kind; the other cue words of that limit next to it are its
   own ("a margin of at least 15 m beyond the keep-out zone");
7. the priority: metric words (synonyms: propellant, delta-v, clearance, quick, inspect,
   look at, ...) with ordinals (first, second, last, then, above all) and negation
   ("fuel does not matter": last).
Whatever is left must be filler words. It abstains (`Abstain`, one line) instead of
guessing: a word it cannot place, an out-of-scope request, a contradiction, a bare time,
a unit of the wrong kind. A bare delta-v or distance takes the file's unit (m/s, m) and
`understood` says so.
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass, field
from typing import Any

from ..errors import InputError
from ..vocab import BEHAVIORS, METRICS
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


# --- normalisation --------------------------------------------------------------------
_NUMBER_WORDS = {w: str(i) for i, w in enumerate(
    "zero one two three four five six seven eight nine ten eleven twelve thirteen fourteen "
    "fifteen sixteen seventeen eighteen nineteen twenty".split())}
_NUMBER_WORDS.update({"thirty": "30", "forty": "40", "fifty": "50", "sixty": "60"})
_SPACING: tuple[tuple[str, str], ...] = (
    (r"[\u2010-\u2015]", "-"), (r"[\u2018\u2019]", "'"), (r"\s+", " "))
_NAME_WORDS = {"plus": r"(?:plus|\+)", "minus": r"(?:minus|-)", "vbar": r"v[\s_-]?bar",
               "rn": r"r[\s_-]?n"}
_NAMES = tuple((re.compile(r"(?<![\w+-])" + r"[\s_-]*".join(
    _NAME_WORDS.get(w, w) for w in b.split("_")) + r"\b"), b)
    for b in sorted(BEHAVIORS, key=len, reverse=True))
"""Behaviour names written with spaces, hyphens, `+` / `-` or `V-bar`: one token each."""
_REWRITES: tuple[tuple[str, str], ...] = (
    (r"\bhalf an? (day|hour|orbit)\b", r"0.5 \1"), (r"\ban? (day|hour|orbit)\b", r"1 \1"),
    (r"\bcentimet(?:re|er)s? per second\b", "cm/s"),
    (r"\bmillimet(?:re|er)s? per second\b", "mm/s"), (r"\bmet(?:re|er)s? per second\b", "m/s"),
    (r"\bkilomet(?:re|er)s?\b", "km"), (r"\bmet(?:re|er)s?\b", "m"),
    (r"\bcentimet(?:re|er)s?\b", "cm"), (r"\bmillimet(?:re|er)s?\b", "mm"),
    (r"(?<![\w/])(mm|cm|m) ?(?:/|per) ?(?:s|sec|second)\b", r"\1/s"),
    (r"(\d)\s*%", r"\1 percent"), (r"\bper ?cent\b", "percent"),
    (r"(?<![\w+-])\+\s?v[\s-]?bar\b|\bplus v[\s-]?bar\b|\+v side\b|\bthe \+v side\b", "+vbar"),
    (r"(?<![\w+-])-\s?v[\s-]?bar\b|\bminus v[\s-]?bar\b|-v side\b|\bthe -v side\b", "-vbar"),
    (r"\bv[\s-]?bar\b", "vbar"), (r"\bkeep[\s-]?out\b", "keepout"),
    (r"\bdelta[\s-]?v\b|\bdelta v\b|\bd-?v\b", "deltav"), (r"\bfly[\s-]by\b", "flyby"),
    (r"\bdoesn't\b|\bdoes not\b|\bdon't\b|\bdo not\b", "do_not"), (r"\bisn't\b", "is not"),
    (r"\bminimi[sz]e\b", "minimise"), (r"\bmaximi[sz]e\b", "maximise"),
    (r"\bprioriti[sz]e\b", "prioritise"), (r"\bbehaviou?rs?\b", "behaviour"),
    (r"\bcent(?:er|re)\b", "centre"),
)


def normalise(text: str) -> str:
    s = text.lower()
    for pat, rep in _SPACING:
        s = re.sub(pat, rep, s)
    for name, b in _NAMES:
        s = name.sub(b, s)
    for pat, rep in _REWRITES:
        s = re.sub(pat, rep, s)
    s = re.sub(r"\b(" + "|".join(_NUMBER_WORDS) + r")\b",
               lambda m: _NUMBER_WORDS[m.group(1)], s)
    s = re.sub(r"\bsafety_margin\b", "safety", s)
    return s.strip()


# --- vocabulary -----------------------------------------------------------------------
NUM = r"(-?\d+(?:\.\d+)?)"
_UNITS: dict[str, tuple[str, float]] = {   # unit -> (kind, factor to the file's unit)
    "mm/s": ("speed", 1e-3), "cm/s": ("speed", 1e-2), "m/s": ("speed", 1.0),
    "mm": ("distance", 1e-3), "cm": ("distance", 1e-2), "m": ("distance", 1.0),
    "km": ("distance", 1e3),
    "s": ("time", 1.0), "sec": ("time", 1.0), "secs": ("time", 1.0), "second": ("time", 1.0),
    "seconds": ("time", 1.0), "min": ("time", 60.0), "mins": ("time", 60.0),
    "minute": ("time", 60.0), "minutes": ("time", 60.0), "h": ("time", 3600.0),
    "hr": ("time", 3600.0), "hrs": ("time", 3600.0), "hour": ("time", 3600.0),
    "hours": ("time", 3600.0), "day": ("time", 86400.0), "days": ("time", 86400.0),
    "orbit": ("orbits", 1.0), "orbits": ("orbits", 1.0), "step": ("steps", 1.0),
    "steps": ("steps", 1.0), "observation steps": ("obs_steps", 1.0),
    "revolution": ("orbits", 1.0), "revolutions": ("orbits", 1.0), "revs": ("orbits", 1.0),
}
_UNIT_RE = "|".join(sorted((re.escape(u) for u in _UNITS), key=len, reverse=True))
_QUANTITY = re.compile(NUM + r"(?:\s*(" + _UNIT_RE + r")(?![\w/]))?")
UPPER = r"at most|no more than|not more than|up to|under|below|less than|within|max(?:imum)?" \
        r"|no longer than|in under|in less than|before|by|fewer than"
LOWER = r"at least|no less than|not less than|no fewer than|not fewer than|above|more than" \
        r"|over|min(?:imum)?|beyond|outside|(?:no|not|never) closer than"
_CUES: dict[str, str] = {   # limit cue -> limit kind
    r"fuel budget|budget|(?:fuel|propellant|deltav)(?: use| usage| consumption)?|consumption"
    r"|spend": "dv",
    r"safety margin|keepout margin|margin|clearance|(?:beyond|outside|from|clear of|away from"
    r"|off|past|to) (?:the )?(?:(?:edge|boundary|surface) of the )?keepout(?: zone| sphere"
    r"| region| boundary| radius| ellipsoid| volume)?": "margin",
    r"minimum range|range|distance|(?:no|not|never) closer than|closer than|away from|away"
    r"|from the (?:target|chief)"
    r"|from it": "range",
    r"observation time|observation window|observ\w*|inspect\w*|look(?:ing)? at|view\w*"
    r"|watch\w*|see|seeing": "obs",
    r"time of flight|(?:flight|transfer|travel|total|mission) time|time|duration|deadline|done"
    r"|finish(?:ed)?|complete(?:d)?|takes?|within|no longer than|in": "tf",
}
_METRIC_WORDS: dict[str, str] = {
    r"fuel|propellant|deltav|cheap\w*|economical\w*|efficient\w*": "fuel",
    r"time of flight|time|times|fast\w*|quick\w*|soon|duration|short\w*": "time",
    r"safety|safe\w*|margins?|clearance|far from the keepout(?: zone| sphere)?": "safety_margin",
    r"observation|observ\w*|inspect\w*|look|looking|view\w*|watch\w*|see|seeing": "observation",
}
_TIE_METRIC = {"fuel": "fuel", "propellant": "fuel", "deltav": "fuel", "time": "time",
               "times": "time", "margin": "safety_margin", "margins": "safety_margin",
               "safety": "safety_margin", "observation": "observation"}
_OUT_OF_SCOPE = re.compile(r"\b(dock\w*|berth\w*|captur\w*|grappl\w*|deorbit\w*|refuel\w*|"
                           r"rendezvous|camera|photo\w*|geo|collide|ram)\b")
_KEEPOUT = re.compile(r"\b(?:enter\w*|through|inside|into|penetrat\w*)\s+(?:the\s+)?keepout\b"
                      r"|\b(?:touch\w*|contact)\b"
                      r"|\b(?:get|come|go|fly|move)\s+within\s+-?\d")
_FILLER = set("""
a an the i we you want need would like please plan plans trajectory trajectories it its
this that which to of and or then but with is are be as so possible much long keep keeps
keeping for me up close mission minimise maximise maximum minimum lowest least most best
highest max min priority prioritise prefer preferred over after first second third last
important matters matter matters above all mostly primarily get done do make
target chief deputy on in at from also both very really phase phases one save stay about
take have has by should must can plan: give us lot whole overall possible: way
while them they their route path solution option amount amounts use using spend
count counts equal same tie ties treat limit limits constraint constraints total behaviour
""".split())
_ORDINALS = (("first", 1), ("1st", 1), ("above all", 1), ("most important", 1),
             ("mostly", 1), ("primarily", 1), ("matters most", 1), ("second", 2),
             ("2nd", 2), ("third", 3), ("3rd", 3), ("last", 4), ("least important", 4))
_NEGATION = re.compile(r"\bdo_not (?:matter|care)\b|\bdoes not matter\b|\bignore\b"
                       r"|\birrelevant\b|\bis not important\b|\bnot important\b"
                       r"|\bno matter\b|\bunimportant\b")


@dataclass
class _Text:
    """The normalised text with the words already placed blanked out."""

    s: str
    clauses: list[tuple[int, int]]
    after_colon: set[int] = field(default_factory=set)   # clause starts after a ":"

    @classmethod
    def of(cls, s: str) -> _Text:
        cuts = [0]
        colons = set()
        for m in re.finditer(r"[;,:.]|\bthen\b|\band\b|\bbut\b|\bwith\b|\bafter that\b", s):
            cuts += [m.start(), m.end()]
            if m.group(0) == ":":
                colons.add(m.end())
        cuts.append(len(s))
        return cls(s, [(cuts[i], cuts[i + 1]) for i in range(0, len(cuts), 2)], colons)

    def take(self, a: int, b: int) -> None:
        self.s = self.s[:a] + " " * (b - a) + self.s[b:]

    def clause(self, pos: int) -> tuple[int, int]:
        for a, b in self.clauses:
            if a <= pos < b:
                return a, b
        return pos, pos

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
def _refusals(t: _Text) -> None:
    m = _OUT_OF_SCOPE.search(t.s)
    if m:
        raise Abstain(f"out of scope: {m.group(0)!r} (intentguide plans passively safe motion "
                      "around the target, outside its keep-out zone)")
    m = _KEEPOUT.search(t.s)
    if m:
        raise Abstain(f"refused: {m.group(0).strip()!r} asks to enter the keep-out zone "
                      "(every plan stays outside it)")
    m = re.search(r"\b(?:margin|clearance)\b[^,;]*?(-\d+(?:\.\d+)?)", t.s)
    if m:
        raise Abstain(f"refused: a margin of {m.group(1)} m would enter the keep-out zone")


def _ties(t: _Text, out: _Builder) -> None:
    pat = re.compile(r"\b(?:treat\s+)?(fuel|propellant|deltav|times?|margins?|safety|"
                     r"observation)\s+(?:values?\s+)?within\s+" + NUM + r"\s*percent\s*"
                     r"(?:counts?\s+as|is|are|as)?\s*(?:equal|a tie|ties|the same)?")
    for m in pat.finditer(t.s):
        metric = _TIE_METRIC[m.group(1)]
        band = _num(m.group(2)) / 100.0
        if not 0.0 <= band <= 1.0:
            raise Abstain(f"a tie band of {m.group(2)} percent is outside 0 to 100 percent")
        if metric in out.ties and out.ties[metric] != band:
            raise Abstain(f"contradiction: two tie bands for {metric}")
        out.ties[metric] = band
        out.notes[f"ties.{metric}_rel"] = f"from {m.group(0).strip()!r}"
        t.take(*m.span())


_DOMAIN_LIST = r"([a-z])((?:\s*(?:,|and|or)\s*[a-z]\b)*)"


def _domains(t: _Text, out: _Builder) -> None:
    def letters(m: re.Match[str]) -> list[str]:
        got = [m.group(1)] + re.findall(r"\b([a-z])\b", m.group(2) or "")
        bad = [d for d in got if d not in "abcde"]
        if bad:
            raise Abstain(f"unknown domain {bad[0]!r} (domains are a to e)")
        return got

    for m in re.finditer(r"\b(?:avoid|stay out of|never (?:go to|enter|visit)|no|not|forbid"
                         r"\w*|keepout of|stay away from|exclude|without)\s+(?:the\s+)?"
                         r"domains?\s+" + _DOMAIN_LIST + r"\b", t.s):
        out.forbidden_domains += [d for d in letters(m) if d not in out.forbidden_domains]
        t.take(*m.span())
    for m in re.finditer(r"\b(?:avoid|stay off|keep off|keepout of|stay away from|away from|off)\s+"
                         r"(?:the\s+)?vbar axis\b", t.s):
        out.forbidden_domains += [d for d in ("c", "e") if d not in out.forbidden_domains]
        t.take(*m.span())
    for m in re.finditer(r"\b(?:end\w*|finish\w*|terminat\w*|terminal|arriv\w*)\s+(?:up\s+)?"
                         r"(?:(?:in|at|on)\s+)?(?:the\s+)?(?:domain\s+)([a-z])\b", t.s):
        if m.group(1) not in "abcde":
            raise Abstain(f"unknown domain {m.group(1)!r} (domains are a to e)")
        _terminal(out, "domain", m.group(1), m.group(0))
        t.take(*m.span())
    loose = re.search(r"\bdomains?\s+([a-z])\b", t.s)
    if loose:
        if loose.group(1) not in "abcde":
            raise Abstain(f"unknown domain {loose.group(1)!r} (domains are a to e)")
        raise Abstain(f"could not place {loose.group(0)!r} (avoid it, or end in it?)")
    sides = (r"(\+vbar|ahead(?: of (?:the )?(?:target|chief))?|in front(?: of (?:the )?"
             r"(?:target|chief))?|-vbar|behind(?: (?:the )?(?:target|chief))?|(?:the )?centre"
             r"|around (?:the )?(?:target|chief))")
    pat = re.compile(r"\b(?:end\w*|finish\w*|terminat\w*|terminal|arriv\w*)\s+(?:up\s+)?"
                     r"(?:(?:on|at|in)\s+)?(?:the\s+)?" + sides
                     + r"(?:\s+(?:on|at)\s+(?:the\s+)?(\+vbar|-vbar))?")
    for m in pat.finditer(t.s):
        for g in (m.group(1), m.group(2)):
            if g is not None:
                _terminal(out, "side", _side(g), m.group(0))
        t.take(*m.span())


def _side(word: str) -> str:
    if word.startswith(("+vbar", "ahead", "in front")):
        return "+v"
    if word.startswith(("-vbar", "behind")):
        return "-v"
    return "center"


def _terminal(out: _Builder, key: str, value: str, said: str) -> None:
    old = out.terminal[key]
    if old is not None and old != value:
        raise Abstain(f"contradiction: the plan cannot end both {old!r} and {value!r}")
    out.terminal[key] = value
    out.notes[f"terminal.{key}"] = f"from {said.strip()!r}"


_FORBID = re.compile(r"\b(?:(?:do_not|never|not|must not|should not)(?: use| include)?|no"
                     r"|without|avoid\w*|forbid\w*|exclude|skip|neither|ban|disallow\w*"
                     r"|prohibit\w*)\b")
_REQUIRE = re.compile(r"\b(?:include\w*|with|use|using|must use|require\w*|need\w*)\b")
_REQUIRED_AFTER = re.compile(r"\s*(?:phases?\s+)?(?:(?:is|are)\s+)?(?:required|needed|a must"
                             r"|mandatory|compulsory|must be (?:used|included|in it))\b")
_FORBIDDEN_AFTER = re.compile(r"\s*(?:phases?\s+)?(?:(?:is|are)\s+)?(?:forbidden|not allowed"
                              r"|not permitted|banned|prohibited|excluded|off[\s-]limits"
                              r"|(?:must|should|may) not be used)\b")
_BEHAVIOUR_RE = re.compile(r"\b(" + "|".join(sorted(BEHAVIORS, key=len, reverse=True)) + r")\b")
_LIST_JOIN = re.compile(r"\s*(?:,|and|or|nor|plus|as well as|,\s*(?:and|or|nor))\s*")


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
        left = t.s[lead:first.start()]
        forbid, require = _last(_FORBID, left), _last(_REQUIRE, left)
        cue: re.Match[str] | None = None
        before: str | None = None
        if forbid is not None and (require is None or forbid.end() >= require.start()):
            before, cue = "forbidden", forbid
        elif require is not None:
            before, cue = "required", require
        right = t.s[final.end():t.clause(final.start())[1]]
        post = _FORBIDDEN_AFTER.match(right) or _REQUIRED_AFTER.match(right)
        after = None if post is None else (
            "forbidden" if post.re is _FORBIDDEN_AFTER else "required")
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
        for m, w in zip(group, which, strict=True):
            lst = out.forbidden if w == "forbidden" else out.required
            other = out.required if w == "forbidden" else out.forbidden
            if m.group(1) in other:
                raise Abstain(f"contradiction: {m.group(1)!r} is both required and forbidden")
            if m.group(1) not in lst:
                lst.append(m.group(1))
        if cue is not None:
            t.take(lead + cue.start(), lead + cue.end())
        if post is not None:
            t.take(final.end(), final.end() + post.end())
        for prev, m in zip(group, group[1:], strict=False):
            t.take(prev.end(), m.start())   # the joining words
        for m in group:
            t.take(*m.span())


def _last(pat: re.Pattern[str], text: str) -> re.Match[str] | None:
    got = list(pat.finditer(text))
    return got[-1] if got else None


def _phases(t: _Text, out: _Builder) -> None:
    unit = r"(?:phases?|behaviour|legs?|manoeuvres?|maneuvers?|steps? of the sequence)"
    pats = (re.compile(r"\b(?:at most|no more than|not more than|up to|max(?:imum)?(?: of)?)\s+"
                       + NUM + r"\s+" + unit + r"\b"),
            re.compile(r"\b" + NUM + r"\s+" + unit + r"\s+(?:at most|or fewer|or less|max)\b"))
    for p in pats:
        for m in p.finditer(t.s):
            n = _num(m.group(1))
            if n != int(n) or not 1 <= n <= 3:
                raise Abstain(f"max_phases: {m.group(1)} (a plan has 1 to 3 phases)")
            if out.max_phases is not None and out.max_phases != int(n):
                raise Abstain("contradiction: two largest numbers of phases")
            out.max_phases = int(n)
            out.notes["max_phases"] = f"from {m.group(0).strip()!r}"
            t.take(*m.span())


_MISSIONS = ((r"circumnavigat\w*|circle (?:around )?(?:the )?(?:target|chief)|fly around"
              r"|orbit around", "circumnavigation"),
             (r"flyby|fly past|pass by", "flyby"),
             (r"ducking|duck(?: under)?", "ducking"))


def _missions(t: _Text, out: _Builder) -> None:
    for pat, name in _MISSIONS:
        for m in re.finditer(r"\b(?:" + pat + r")\b", t.s):
            if out.mission is not None and out.mission != name:
                raise Abstain(f"contradiction: two missions ({out.mission} and {name})")
            out.mission = name
            out.notes["mission"] = f"from {m.group(0)!r}"
            t.take(*m.span())


def _nearest_cue(t: _Text, qa: int, qb: int) -> tuple[str, tuple[int, int]] | None:
    a, b = t.labelled(qa)
    own = t.clause(qa)[0]
    best: tuple[int, str, tuple[int, int]] | None = None
    for pat, kind in _CUES.items():
        for m in re.finditer(r"\b(?:" + pat + r")\b", t.s[a:b]):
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
            if kind == "tf" and m.group(0) == "in" and best is not None:
                continue  # "in" is the weakest cue
            if best is None or d < best[0]:
                best = (d, kind, (s0, s1))
    return None if best is None else (best[1], best[2])


def _direction(t: _Text, qa: int, qb: int) -> tuple[str | None, tuple[int, int] | None]:
    a, _ = t.clause(qa)
    left = t.s[a:qa]
    found = []
    for pat, d in ((UPPER, "upper"), (LOWER, "lower")):
        m = re.search(r"\b(?:" + pat + r")\s*(?:of\s+)?$", left)
        if m:
            found.append((m.start(), d, (a + m.start(), a + m.end())))
    if found:  # the longest comparator: "no less than" before "less than"
        _, d, span = min(found)
        return d, span
    m = re.match(r"\s*(or less|or fewer|or more|at most|at least|max|min)\b", t.s[qb:])
    if m:
        d = "lower" if m.group(1) in ("or more", "at least", "min") else "upper"
        return d, (qb + m.start(), qb + m.end())
    return None, None


_KIND_OF_UNIT = {"speed": "dv", "time": "tf", "orbits": "tf", "steps": "tf",
                 "obs_steps": "obs"}
_LIMIT_WORDS = {"dv": "a delta-v", "margin": "a margin", "range": "a range",
                "tf": "a time of flight", "obs": "an observation time"}


def _quantities(t: _Text, out: _Builder) -> None:
    s0 = t.s
    for m in list(_QUANTITY.finditer(t.s)):
        if not t.s[m.start():m.end()].strip():
            continue
        qa, qb = m.span()
        value, unit = _num(m.group(1)), m.group(2)
        pre = None if unit is not None else _unit_before(t, qa)
        if pre is not None:  # "observation steps at least 4", "time in hours: under 12"
            unit = pre[0]
            t.take(*pre[1])
        ukind, factor = _UNITS[unit] if unit else (None, 1.0)
        cue = _nearest_cue(t, qa, qb)
        kind = cue[0] if cue else None
        if ukind == "obs_steps" or (kind is None and ukind in _KIND_OF_UNIT):
            kind = _KIND_OF_UNIT[ukind] if ukind else None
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
        for x in spans:
            t.take(*x)
        _take_same_kind(t, kind, lo, hi)


_GAP = r"(?:\s|[:=]|\b(?:of|is|are|be|must|should|shall|a|an|the|to|kept|at)\b)*"


def _take_same_kind(t: _Text, kind: str, lo: int, hi: int) -> None:
    """Blank the other cue words of the limit just placed at [lo, hi): the ones of the
    same kind next to it, with only joining words between ("finish within", "a margin of
    at least 15 m beyond the keep-out zone", "fuel: at most 3 cm/s of delta-v")."""
    pats = r"\b(?:" + "|".join(p for p, k in _CUES.items() if k == kind) + r")\b"
    while True:
        m = re.search(pats + _GAP + r"$", t.s[:lo])
        if m is None or not m.group(0).strip():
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


def _unit_before(t: _Text, qa: int) -> tuple[str, tuple[int, int]] | None:
    """A unit said before its bare number: "observation steps at least 4", "duration in
    hours: under 12", "delta-v (cm/s) at most 3"."""
    a, _ = t.labelled(qa)
    left = t.s[a:qa]
    cmp = re.search(r"\b(?:" + UPPER + "|" + LOWER + r")\s*(?:of\s+)?$", left)
    if cmp is not None:
        left = left[:cmp.start()]
    m = re.search(r"(?<![\w'/])\(?\s*(?:(?:in|number of)\s+)?(" + _UNIT_RE + r")\s*\)?"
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


def _priority(t: _Text, out: _Builder) -> tuple[list[str], list[str]]:
    """(the order, the understood-as lines of it)."""
    mentions: list[tuple[int, str, int | None, bool]] = []   # pos, metric, ordinal, negated
    for pat, metric in _METRIC_WORDS.items():
        for m in re.finditer(r"\b(?:" + pat + r")\b", t.s):
            a, b = t.clause(m.start())
            clause = t.s[a:b]
            ordinal = None
            for word, k in _ORDINALS:
                if re.search(r"\b" + word + r"\b", clause):
                    ordinal = k
                    break
            neg = _NEGATION.search(clause) is not None
            mentions.append((m.start(), metric, ordinal, neg))
            t.take(*m.span())
    for a, b in t.clauses:  # the ordinal and negation words of the clauses with a metric
        if any(a <= p < b for p, *_ in mentions):
            for word, _k in _ORDINALS:
                for m in re.finditer(r"\b" + word + r"\b", t.s[a:b]):
                    t.take(a + m.start(), a + m.end())
            for m in _NEGATION.finditer(t.s[a:b]):
                t.take(a + m.start(), a + m.end())
    mentions.sort()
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
    rest = seq + [m for m in DEFAULT_ORDER if m not in seq and m not in slots
                  and m not in last]
    for i in range(4):
        if slots[i] is None and rest and i < 4 - len(last):
            slots[i] = rest.pop(0)
    order = [m for m in slots if m is not None]
    order += [m for m in rest if m not in order]
    order += [m for m in last if m not in order]
    if not mentions:
        return list(DEFAULT_ORDER), ["priority: none said: the default order " +
                                     " > ".join(DEFAULT_ORDER)]
    said = [m for m in order if any(x[1] == m for x in mentions)]
    line = "priority: " + " > ".join(order)
    if not last:  # the file's priority: up to the last metric said
        order = order[:max(order.index(m) for m in said) + 1]
    if len(said) < 4:
        line += f" (said: {', '.join(said)}; the rest in the default order"
        line += ", the unimportant last)" if last else ")"
    return order, [line]


def _leftover(t: _Text) -> None:
    words = re.findall(r"[a-z_+\-/']+|\d+(?:\.\d+)?", t.s)
    bad = [w for w in words if w.strip("'") not in _FILLER and w not in ("-", "+", "'")]
    if bad:
        raise Abstain(f"could not place {' '.join(bad[:3])!r}")


def parse_text(text: str, period_s: float, dt_s: float) -> Parsed:
    """The intent of `text` (module docstring), orbits converted with the chief period
    `period_s` and observation times with the step `dt_s`; Abstain when it will not
    guess."""
    if not isinstance(text, str):
        raise InputError("intent.text", "expected a string")
    s = normalise(text)
    if not re.search(r"[a-z0-9]", s):
        raise Abstain("nothing to place: the text is empty")
    t = _Text.of(s)
    out = _Builder(period_s, dt_s)
    _refusals(t)
    _ties(t, out)
    _domains(t, out)
    _behaviours(t, out)
    _phases(t, out)
    _missions(t, out)
    _quantities(t, out)
    order, prio_lines = _priority(t, out)
    _leftover(t)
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
