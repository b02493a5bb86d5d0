"""The words the parser of words knows (`intent.parse`): the normalisation of a text
(case, symbols, spellings, numbers written as words, units, behaviour names), the units,
the comparators, the cue words of each limit, the metric words and their synonyms, the
ordinals, the negations, the requests out of scope or into the keep-out zone, and the
filler words that carry no slot."""

from __future__ import annotations

import re

from ..vocab import BEHAVIORS, METRICS

# --- numbers written as words ---------------------------------------------------------
_SMALL = {w: i for i, w in enumerate(
    "zero one two three four five six seven eight nine ten eleven twelve thirteen fourteen "
    "fifteen sixteen seventeen eighteen nineteen".split())}
_TENS = {w: 10 * (i + 2) for i, w in enumerate(
    "twenty thirty forty fifty sixty seventy eighty ninety".split())}
_NUMBER_WORD = r"(?:" + "|".join(sorted([*_SMALL, *_TENS, "hundred", "thousand", "dozen"],
                                        key=len, reverse=True)) + r")"
_NUMBER_RUN = re.compile(r"\b" + _NUMBER_WORD + r"(?:(?:\s+and\s+|\s+|-)" + _NUMBER_WORD
                         + r")*\b")
_COUNTED = (r"(?:mm/s|cm/s|m/s|km/s|km|cm|mm|m|s|sec|secs|seconds?|min|mins|minutes?|h|hr|"
            r"hrs|hours?|days?|weeks?|orbits?|orbital periods?|periods?|revolutions?|revs?|"
            r"steps?|time steps?|phases?|legs?|manoeuvres?|maneuvers?|behaviour|percent|"
            r"observation steps?)\b")
"""The words a number counts: a lone "one" is a number only before one of them."""


def _number_value(words: str) -> float | None:
    total, current = 0, 0
    for w in re.split(r"\s+and\s+|\s+|-", words):
        if w in _SMALL:
            current += _SMALL[w]
        elif w in _TENS:
            current += _TENS[w]
        elif w == "hundred":
            current = max(current, 1) * 100
        elif w == "thousand":
            total += max(current, 1) * 1000
            current = 0
        elif w == "dozen":
            current = max(current, 1) * 12
        else:
            return None
    return float(total + current)


def _numbers(s: str) -> str:
    """Numbers written as words, to digits: "twenty-five", "one hundred and twenty", "a
    dozen"; a lone "one" only where it counts a unit ("the cheapest one" stays)."""
    def rep(m: re.Match[str]) -> str:
        words = m.group(0)
        if words == "one" and not re.match(r"\s*(?:and a half\s+)?" + _COUNTED,
                                           s[m.end():]):
            return words
        v = _number_value(words)
        return words if v is None else _digits(v)

    s = re.sub(r"(?<![\w.\d])\.(\d)", r"0.\1", s)   # ".02 m/s"
    s = re.sub(r"\b(relative (?:tolerance|band|tie band|slack)) (of |on \w+ of )?(\d*\.\d+)\b",
               lambda m: f"{m.group(1)} {m.group(2) or ''}{_digits(100 * float(m.group(3)))}"
               " percent", s)   # "a relative tolerance of 0.1"
    s = re.sub(r"(?<![\w.])(\d*\.\d+) (?:relative|fractional|in relative terms)\b",
               lambda m: _digits(100 * float(m.group(1))) + " percent", s)   # "0.05 relative"
    s = re.sub(r"(?<![\w.,])\d{1,3}(?:,\d{3})+(?![\d,])", lambda m: m.group(0).replace(",", ""),
               s)   # "10,000 s"
    s = re.sub(r"(?<![\w.,])(\d+),(\d{1,2})(?=\s*(?:mm|cm|m|km|h|s|min|percent|orbit|day|step"
               r"|rev)\b)", r"\1.\2", s)   # "3,5 cm/s"
    s = re.sub(r"(?<![\w.])(\d+(?:\.\d+)?)e([+-]?\d{1,2})\b",
               lambda m: _digits(float(m.group(0))), s)   # "1e-2 m/s"
    s = _NUMBER_RUN.sub(rep, s)
    s = re.sub(r"\ba dozen\b", "12", s)
    s = re.sub(r"(?<![\w./])(\d+)/(\d+)(?= ?(?:an? )?(?:orbit|day|hour|h\b|min|rev|week))",
               lambda m: _digits(int(m.group(1)) / int(m.group(2)))
               if int(m.group(2)) else m.group(0), s)   # "1/2 orbit"
    return _COMPOUND.sub(_compound, s)


_TIME_UNIT = {"day": 86400.0, "days": 86400.0, "h": 3600.0, "hr": 3600.0, "hrs": 3600.0,
              "hour": 3600.0, "hours": 3600.0, "min": 60.0, "mins": 60.0, "minute": 60.0,
              "minutes": 60.0, "s": 1.0, "sec": 1.0, "secs": 1.0, "second": 1.0,
              "seconds": 1.0}
_T = r"(\d+(?:\.\d+)?) ?(" + "|".join(sorted(_TIME_UNIT, key=len, reverse=True)) + r")\b"
_COMPOUND = re.compile(_T + r" (?:and )?" + _T + r"(?! of)")


def _compound(m: re.Match[str]) -> str:
    """A duration said in two units, in the smaller one: "10 h 30 min" -> "630 min"."""
    big, small = _TIME_UNIT[m.group(2)], _TIME_UNIT[m.group(4)]
    if small >= big:
        return m.group(0)
    return f"{_digits((float(m.group(1)) * big + float(m.group(3)) * small) / small)} " \
           f"{m.group(4)}"


def _digits(v: float) -> str:
    """A number in plain digits, no exponent: 1e-05 -> "0.00001"."""
    return f"{v:.12f}".rstrip("0").rstrip(".") or "0"


# --- normalisation --------------------------------------------------------------------
_SPACING: tuple[tuple[str, str], ...] = (
    (r"\s[\u2013\u2014]\s|\s--?\s|\s/\s(?!s\b|sec)", " ; "), (r"[\u2010-\u2015]", "-"),
    (r"[\u2018\u2019`]", "'"),
    (r"[\u201c\u201d\"]", " "), (r"\u2264|<=|=<", " at most "),
    (r"\u2265|>=|=>", " at least "), (r"<\s*(?=[-\d.])", " under "),
    (r">\s*(?=[-\d.])", " more than "), (r">", " over "), (r"&", " and "),
    (r"[~\u2248]\s*", " about "), (r"[\u0394\u03b4]\s?v\b", "delta-v"), (r"\u00b5", "u"),
    (r"[!?]", " ; "),
    (r"\s+", " "))
_NAME_WORDS = {"plus": r"(?:plus|\+|positive)", "minus": r"(?:minus|-|negative)",
               "vbar": r"v[\s_-]?bar", "rn": r"r[\s_/-]?n"}
_NAME_GAP = r"(?:[\s_-]+(?:the|towards?|to|from|along|on|at|of)(?=\s)){0,2}[\s_-]*"
_VERB_FORMS = {"drift": r"drift(?:s|ing|ed)?", "expand": r"expand(?:s|ing|ed)?",
               "shrink": r"shrink(?:s|ing)?", "approach": r"approach(?:es|ing|ed)?",
               "retreat": r"retreat(?:s|ing|ed)?"}
NAMES = tuple((re.compile(r"(?<![\w+-])" + _NAME_GAP.join(
    _NAME_WORDS.get(w, _VERB_FORMS.get(w, w)) for w in b.split("_"))
    + (r"(?:\s+(?:separation|distance|gap|spacing))?" if b.endswith("_rn") else "")
    + (r"(?:[\s-]?bar(?:\s+side)?)?" if b.endswith("_v") else "")
    + r"\b"), b)
    for b in sorted(BEHAVIORS, key=len, reverse=True))
"""Behaviour names written with spaces, hyphens, `+` / `-` or `V-bar`, with a joining word
("drift toward minus V", "approach from the -V-bar", "expand the RN separation"): one
token each."""
_NAME_TURNS: tuple[tuple[str, str], ...] = tuple(
    (r"(?<![\w+-])(?:the\s+)?" + _NAME_WORDS[sign] + r"\s?v[\s-]?bar " + verb + r"\b",
     f"{verb}_{'from' if verb == 'approach' else 'to'}_{sign}_vbar")
    for verb in ("approach", "retreat") for sign in ("plus", "minus")) + (
    (r"\b(?:keep|keeping|hold|holding) (?:the )?station\b", "station_keeping"),)
"""Behaviour names said the other way round: "the minus V-bar approach", "keep station"."""
_UNIT_REWRITES: tuple[tuple[str, str], ...] = (
    (r"\bkilomet(?:re|er)s?\b|\bkms\b", "km"), (r"\bcentimet(?:re|er)s?\b|\bcms\b", "cm"),
    (r"\bmillimet(?:re|er)s?\b", "mm"), (r"\bmet(?:re|er)s?\b|\bmtrs?\b", "m"),
    (r"(?<![\w/])(km|mm|cm|m) ?(?:/ ?|per ?|an? |each )(?:s|sec|second)\b", r"\1/s"),
    (r"(?<=\d) ?mps\b", " m/s"), (r"\bfortnight\b", "14 days"),
    (r"\s*%", " percent"), (r"(\d)\s*(?:percent\b|per ?cent\b|pct\b)", r"\1 percent"),
    (r"\b(?:per ?cent|pct)\b", "percent"),
    (r"\b(?:a|one) tenth\b(?! of an? (?:orbit|day|hour|minute|week|revolution))",
     "10 percent"),

    (r"(\d)-(?=[a-z])", r"\1 "),   # "a 12-hour deadline"
    (r"\btime[\s-]?steps?\b", "steps"),
    (r"\borbit(?:al)? (?:periods?|revolutions?|revs?|laps?)\b", "orbit"),
    (r"(?<![\w/])(km|mm|cm|m) ?s ?\^? ?-1\b", r"\1/s"),
    (r"\b(\d+(?:\.\d+)?|an?|one|two|three|four|five|six|seven|eight|nine|ten) periods?\b",
     r"\1 orbit"),
)
_PRE_NUMBER: tuple[tuple[str, str], ...] = (
    (r"\b(?:an?|1) (day|hour|orbit|week|minute|revolution|rev)s? and a half\b", r"1.5 \1"),
    (r"\b(\d+) and a half (day|hour|orbit|week|minute|revolution|rev)s?\b", r"\1.5 \2"),
    (r"\b(\d+) and a half (mm/s|cm/s|m/s|km/s|mm|cm|m|km|steps?)(?![\w/])", r"\1.5 \2"),
    (r"\b(?:a )?quarter of an? (day|hour|orbit|revolution)\b", r"0.25 \1"),
    (r"\bhalf (?:of )?an? (day|hour|orbit|week|minute|revolution|m/s|cm/s|mm/s|km|m)(?!\w)",
     r"0.5 \1"),
    (r"\bhalf[\s-](day|hour|orbit|revolution)\b", r"0.5 \1"),
    (r"\ban? (?:single |full )?(day|hour|orbit|week|minute|revolution)\b", r"1 \1"),
    (r"\b(?:a |one )?single (phase|leg|manoeuvre|maneuver|behaviour)\b", r"1 \1"),
    # one of a unit said as a word: "below a centimetre per second", "within a kilometre"
    (r"\b(?:a|one) (mm/s|cm/s|m/s|km/s|km|cm|mm)(?![\w/])", r"1 \1"),
    # a comparator between the number and its unit: "25 or more steps of observation"
    (r"\b(\d+(?:\.\d+)?) (or (?:more|fewer|less|longer|shorter|greater)) (observation steps?"
     r"|steps?|orbits?|hours?|minutes?|days?|h|min|s|m|km|mm/s|cm/s|m/s)(?![\w/])",
     r"\1 \3 \2"),
    # the target in a sensor's reach is the target in view: "the chief within range (of
    # the camera)", "the client in frame", "the target in the field of view"
    (r"\b(target|chief|client) (?:with)?in (?:camera |sensor |imager )?(?:range|frame"
     r"|the (?:field of view|fov|frame)|fov)(?: of (?:the|our) (?:camera|sensor|imager)s?)?",
     r"\1 in view"),
    # a part of the steps counted by what is seen: "at least 8 of them with the target in
    # view", "12 of those in sight of the chief"
    (r"\b(\d+) of (?:them|those|these|the steps|which) (?:with (?:the )?(?:target|chief"
     r"|client) )?(?:in view|in sight|visible)\b", r"\1 steps in view"),
    (r"\b(\d+) of (?:them|those|these|the steps|which)(?= (?:observing|watching|looking))",
     r"\1 steps"),
    # a distance to clear the target by is a lower bound: "stay clear of the chief by 30 m"
    (r"\b(clear of (?:the )?(?:target|chief|client)) by (?=\d)", r"\1 at least "),
)
_SUM = re.compile(r"(?<![\w.])(\d+(?:\.\d+)?) (orbit|day|hour|h|min|minute|week|s|m|km|cm/s"
                  r"|mm/s|m/s)s? (?:and|plus) (?:another|an additional|a further|an extra"
                  r"|additional|extra) (\d+(?:\.\d+)?) (?:more )?\2s?\b")
"""Two amounts of one unit added: "8 orbits and another half an orbit" -> "8.5 orbit"."""
_LIMITED = (r"(?:fuel|propellant|deltav|time|time of flight|duration|margin|clearance|range"
            r"|observation)")
"""What a limit is on, in "no fuel limit", "delta-v is not limited": no limit to place."""
_CLOSING = (r"gets?|getting|comes?|coming|go|goes|going|fly|flies|flying|moves?|moving"
            r"|approach(?:es|ing)?|pass(?:es|ing)?|drifts?|drifting|ventures?|strays?|creeps?")
"""The verbs of closing in on the target, in any person: "never comes closer than 55 m"."""
_REWRITES: tuple[tuple[str, str], ...] = (
    # abbreviations of console notes: "prio fuel>obs", "term side +V-bar"
    (r"\bprios\b", "priorities"), (r"\bprio\b", "priority"),
    (r"\bterm(?=\s+(?:side|domain|region|point|position)\b)", "terminal"),
    (r"\bminus (?=\d)", "-"), (r"\bnegative (?=\d)", "-"), (r"(\d)-(?=[a-z])", r"\1 "),
    (r"(?:\b(?:1st|no\. ?1|number 1|priority 1|priority number 1|first and foremost)"
     r"|(?<![\w#])#1)\b", "first"),
    (r"(?:\b(?:2nd|number 2|priority 2)|(?<![\w#])#2)\b", "second"), (r"\b3rd\b", "third"),
    (r"\b4th\b", "fourth"),
    (r"(?<![\w+-])\+\s?v[\s-]?bar\b|\bplus v[\s-]?bar\b|\bpositive v[\s-]?bar\b|\+v\b"
     r"|\b(?:plus|positive) v\b", "+vbar"),
    (r"(?<![\w+-])-\s?v[\s-]?bar\b|\bminus v[\s-]?bar\b|\bnegative v[\s-]?bar\b"
     r"|(?<![\w+-])-v\b|\b(?:minus|negative) v\b", "-vbar"),
    (r"\bv[\s-]?bar\b", "vbar"), (r"\bkeep[\s-]?out\b|\bkoz\b", "keepout"),
    (r"\bdelta[\s-]?v\b|\bd-?v\b|\bdeltav\b", "deltav"), (r"\bfly[\s-]by\b", "flyby"),
    (r"\bde-?orbit", "deorbit"), (r"\bre-?fuel", "refuel"),
    # contractions, also written without the apostrophe: "doesnt", "dont", "cant"
    (r"\bdoesn'?t\b|\bdoes not\b|\bdon'?t\b|\bdo not\b|\bdidn'?t\b|\bdid not\b", "do_not"),
    (r"\bisn'?t\b", "is not"), (r"\baren'?t\b", "are not"), (r"\bshouldn'?t\b", "should not"),
    (r"\bmustn'?t\b", "must not"), (r"\bcan'?t\b|\bcannot\b|\bcan not\b", "can not"),
    (r"\bwon'?t\b", "will not"), (r"\bwouldn'?t\b", "would not"),
    (r"\bneedn't\b", "need not"),
    (r"\bminimi[sz](?:e|es|ed|ing)\b", "minimise"), (r"\bmaximi[sz](?:e|es|ed|ing)\b",
                                                     "maximise"),
    (r"\bprioriti[sz](?:e|es|ed|ing)\b", "prioritise"), (r"\bbehaviou?rs?\b", "behaviour"),
    (r"\bcent(?:er(?:ed)?|red?)\b", "centre"), (r"\bfavou?r\w*\b", "favour"),
    (r"\bmanoeuv(?:re|er)s?\b|\bmaneuv(?:er|re)s?\b", "manoeuvre"),
    (r"\bt_?f\b|\btof\b", "time of flight"), (r"\basap\b", "as soon as possible"),
    (r"\b(max|min|approx)\.(?!\d)", r"\1"), (r"\bsafety_margin\b", "safety"),
    (r"\s*,?\s*\b(?:(?:whatever|no matter what) (?:it|that|this) (?:costs?|takes)|(?:whatever"
     r"|regardless of) the cost|cost what it may)(?: (?:us )?(?:in|of) (?:the )?(?:fuel"
     r"|propellant|deltav|time|flight time|duration|observation|margin|clearance))?\b"
     r"|(?<!not )\s*,?\s*\bat (?:any|all) costs?\b", ", that above all"),
    (r"\bno matter (?:what|how|which|the cost)\b", "anyway"),
    (r"(?:^|(?<=[.;:] ))(?:look|listen|see|well|okay|ok|right)\s*,\s*", ""),
    (r"\bpassively[\s-]safe\b", "anyway"),
    (r"\b([a-z]+(?: margin)?) and ([a-z]+(?: margin)?) (?:first|on top|at the top),? in"
     r" (?:that|this) order\b", r"\1 first, \2 second"),
    (r"\b(?:no|not|never|do_not|should not|must not)\s+(?:\w+\s+)?(?:" + _CLOSING
     + r"|be|is)\s+(?:any\s+)?(?:closer|nearer)\b", "never closer"),
    (r"\b(?:no|not|never|do_not|should not|must not)\s+(?:\w+\s+)?(?:" + _CLOSING
     + r")\s+(?:to\s+)?within\b", "never closer than"),
    (r"\bnearer than\b", "closer than"),
    (r"\b(?:running |run |are |is )?(?:short|low|tight) on\b", "anyway"),
    (r"\b(?:is|are) (?:watching|looking|observing)\b(?!\s+(?:at |on |after )?(?:the )?(?:target"
     r"|chief|it)\b)", "anyway"),
    (r"\bnothing (?:else )?(?:really )?(?:matters|counts) (?:but|except|apart from|other than"
     r"|besides)\b", "above all"),
    (r"\bbetween (?:us|the (?:deputy|servicer|chaser|inspector|two vehicles|two spacecraft)"
     r"|(?:the )?(?:deputy|servicer|chaser|inspector)) and (?:the )?(target|chief)\b",
     r"from the \1"),
    (r"\bbetween (?:us|the (?:deputy|servicer|chaser|inspector)|(?:the )?(?:deputy|servicer"
     r"|chaser|inspector)) and (?:the )?keepout\b", "from the keepout"),
    (r"\b(?:look(?:s|ing)? (?:at|after)|think(?:ing)? about|consider(?:ing)?|focus(?:ing)? on"
     r"|tak(?:e|es|ing) care of|pay(?:s|ing)? attention to|keep(?:s|ing)? an eye on"
     r"|watch(?:es|ing)? (?:over|out for))\s+"
     r"(?=(?:the )?(?:fuel|propellant|deltav|time|duration|margins?|clearances?|safety|buffer"
     r"|risk|separation|distance)\b)", ""),
    (r"\b(?:the |our |this |that |an? )?(?:(?:next|upcoming|coming|planned|first|second|third|last"
     r"|final|previous|current) )?(?:inspection|observation|survey|imaging) (?:pass|run|attempt"
     r"|session|mission|campaign|sortie|visit|flight|opportunity)(?:es|s)?\b"
     r"|\b(?:the |our |this )?next (?:pass|run|attempt|session|campaign|sortie|visit"
     r"|opportunity)\b", "anyway"),
    (r"\b(?:and )?follow(?:ed)?(?: it| that)?(?: up)? with\b", "then"),
    (r"\b(?:behind|ahead of|on|off) (?:the )?(?:schedule|timeline|plan)\b(?! (?:of|for|to)\b)"
     r"|\bnothing (?:fancy|special|unusual|complicated|exotic|clever|new|more)\b|\bno frills\b",
     "anyway"),
    (r"\s*,?\s*\b(?:but|yet|though|however)\s+((?:the )?[a-z]+(?: margin)?) (?:matters?|counts?"
     r"|is|are) (?:(?:even|much|far|a lot|still|a bit|slightly) )?more(?: important| crucial)?\b"
     r"(?! than)", r" less important than \1"),
    (r"\b(?:start|begin|lead|open)(?:s|ing)? (?:off )?with\b(?!\s+(?:an? |the )?\d)", "foremost"),
    (r"\b(second|third) most (?:important|crucial|significant|pressing)\b", r"\1"),
    (r"\b(second|third)[\s-](?:highest|top|biggest) priority\b", r"\1"),
    (r"\b(?:last|next|past|this|previous|coming) (?:year|month|week|night|quarter|weekend"
     r"|session|campaign|shift|summer|winter|spring|autumn)\b", "anyway"),
    (r"\b(?:within reason|where (?:possible|feasible)|if (?:possible|feasible|you can|we can)"
     r"|when(?:ever)? possible|to the extent possible)\b", "anyway"),
    (r"\b(?:do_not |no )?split(?:ting)? hairs(?: (?:on|over|about))?", "tolerance for"),
    (r"\b(?:i'm |i am |we're |we are )?not (?:entirely |quite |completely |100 percent )?"
     r"(?:sure|certain)\b", "anyway"),
    (r"\b(?:but )?not (?:too|overly|excessively) (?:much|hard|aggressive\w*|strict\w*"
     r"|tight\w*|obsessive\w*)\b|\bbut not (?:at all costs|religiously|obsessively)\b",
     "anyway"),
    (r"(?<![\w.])\d+ (plans?|options?|candidates?|trajector(?:y|ies)|solutions?)\b", r"\1"),
    (r"\b(?:safety|flight dynamics|ops|operations|science|mission|fuel|propulsion|timeline)"
     r" (?:people|team|officers?|folks|guys|lead|engineers?|board|review|desk)\b", "team"),
    (r"\b(?:follow|in|keep|use) (?:the |its )?(?:usual|default|normal|standard|regular)"
     r" (?:order(?:ing)?|ranking|priorit\w*)\b", "anyway"),
    (r"\bnothing else (?:really )?(?:matters|counts|is important)\b|\bthat(?:'s| is) all\b",
     "anyway"),
    (r"\bsafe(?:ty)? distance\b", "distance"),
    (r"\b(?:the rest|everything else|all else|the others?|the other (?:metrics|things)"
     r"|anything else)\b[^,;.]*?\b(?:do_not (?:\w+ )?matter|(?:is|are) (?:\w+ )?irrelevant"
     r"|can wait|(?:is|are) secondary|matters? less|(?:is|are) (?:not|less) important"
     r"|in any order|however)\b", "anyway"),
    (r"\btime[\s-](?:efficien\w*|saving)\b", "quick"),
    # a note's header, no wish for speed: "quick question", "Team, quick one: ..."
    (r"\bquick (?:question|note|word|update|heads[\s-]?up|reminder|query)\b"
     r"|(?:^|(?<=[,;:.] ))quick one(?=\s*[:,;.])", "anyway"),
    (r"(?<![\w.])\d+ times\b", "anyway"),
    # also with a word of firmness: "we have no hard deadline"
    (r"\b(?:no|without(?: an?| any)?)\s+(?:(?:hard|firm|real|strict|particular|fixed)\s+)?"
     r"(?:" + _LIMITED + r"\s+)?(?:limit|cap|constraint|budget"
     r"|deadline|bound)s?(?: (?:on|for) (?:the )?" + _LIMITED + r")?\b", "anyway"),
    (r"\b" + _LIMITED + r" (?:is|are) (?:not limited|unlimited|unconstrained|not constrained)\b",
     "anyway"),
    (r"\b(end|terminal|final|finish)(?: side| point| position| location)?\s*[:=]\s*", r"\1 "),
    (r"\b(end|terminal|final|finish) side\b", r"\1"),
    (r"\b(?:at the same time|at any time|at all times|all the time|this time|every time"
     r"|(?<!percent )(?<!tolerance )(?<!band )(?<!slack )(?<!leeway )(?<!ties )(?<!tie )on time"
     r"|some time|the whole time|at a time|next time|(?:the )?first time|let's see"
     r"|we'll see|you see|see (?:what|if|whether)|watch out(?: for)?|in my view|in view of"
     r"|in short)\b", "anyway"),
    (r"\b(?:for|during|on) (?:this|that|our|the) (?:next |coming |first |second |third )?"
     r"(?:inspection|survey|imaging) (?:pass |campaign |mission )?of (?:the )?(?:chief|target"
     r"|client)\b(?=\s*,)", "anyway"),
    (r"\b(?:last|lasts)(?=\s+(?:at most|at the most|no more than|no longer than|up to|under"
     r"|less than|for|about|around|roughly|only|just|\d))", "takes"),
    (r"(?:^|(?<=[.;:,] ))(observation|fuel|time|safety|margin|clearance|propellant|deltav)"
     r" priority(?=\s*(?:[,;.]|$))", r"\1 first"),
    (r"(\bmatters?\b[^.;:]*?\b[a-z]+ (?:do_not|does not|is not|are not))(?=\s*(?:[,;.!]|$))",
     r"\1 matter"),
    (r"(?<![\w.])(?:only )?[1-4] (?:priorities|priority|metrics|criteria)(?: only)?(?=\s*(?:[:;,.]"
     r"|$))", "priorities"),
    (r"\b([a-z]+)\s+(?:comes?|goes|ranks?|is|should come|must come)?\s*(?:before|over|above"
     r"|ahead of) (?:everything|anything|all)(?: else)? (?:except|but|apart from|other than"
     # the one excepted in as many words as it takes: "except the keep-out margin"
     r"|save(?: for)?) (?:the )?((?:(?!\b(?:and|then|but)\b)[^,;.])+)", r"\2 first, \1 second"),
    # context that refuses nothing: "no preference which domain", "power and comms are
    # nominal", "nothing to worry about there", "if not possible the planner will say"
    (r"\b(?:(?:we have|i have|with) )?no (?:particular |real |strong )?preference(?: (?:as to "
     r"|about |on )?(?:which|what|where)(?: (?:domain|region|side|half|one))?)?"
     r"(?=\s*(?:$|[,;.]))", "anyway"),
    (r"(?:^|(?<=[,;:.] ))(?:[a-z]+ ){0,4}?(?:is|are|looks?|seems?|remains?) (?:all )?(?:nominal"
     r"|green|healthy)\b|\b(?:is|are|looks?|seems?|remains?) (?:all )?(?:nominal|green"
     r"|healthy)\b", "anyway"),
    (r"\b(?:so |and )?nothing (?:to worry about|to report|of note)(?: (?:there|here|on that"
     r" front))?\b", "anyway"),
    (r"(?:\b(?:if|where|when) (?:(?:that|this|it)(?: is|'s) )?(?:not (?:possible|feasible|doable)"
     r"|impossible|infeasible|unfeasible)\b"
     r"|\b(?:if|where|when) (?:that|this|it) can not be done\b)(?:\s*,?\s*(?:(?:the planner"
     r"|the tool|you|it) (?:will |can |should |may |must )?|just |please )?(?:tell|let|inform"
     r"|warn|notify|flag|report)\w* (?:us|me)(?: know| so)?)?", "anyway"),
    # the rest said not to matter after a rank: "safety first; after that we don't mind"
    (r"\b(?:after|beyond|apart from|other than|besides) (?:that|this|those|it|them),? (?:we|i)"
     r" (?:really )?do_not (?:\w+ )?(?:mind|care)(?: (?:much|about the rest|about the others"
     r"|about anything else))?(?=\s*(?:$|[,;.]|but\b))", "anyway"),
    # a negated reach past a number is an upper limit: "we can't go past 3 orbits"
    (r"\b(?:can not|must not|should not|do_not|never|will not|may not|not)\s+(?:\w+\s+)?(?:go"
     r"|run|get|stretch|extend|last|take)\s+(?:past|beyond|over|longer than|more than)\s+"
     r"(?=\d)", "at most "),
    # a nearest approach said as a clause: "120 m is the closest we may get to the target"
    (r"\b(?:is |as )?the (?:closest|nearest) (?:we|it|you|i|the \w+) (?:may |can |should "
     r"|are allowed to |is allowed to |will |shall |ever )*(?:get|come|go|approach|pass)\b",
     "closest approach"),
    # "ahead of the deadline" is a time, no side
    (r"\bahead of (the |our |a )?deadline\b", r"before \1deadline"),
    # the time the target is seen is observation, no time of flight: "maximise the time the
    # chief is in view", "more time spent near the target", "the time we spend watching it"
    (r"\b(?:the )?(?:time|duration|share of the time|fraction of the time) (?:that )?"
     r"(?:we (?:spend|are|stay) |spent |the (?:target|chief|client) (?:is|stays|spends|remains) |it"
     r" (?:is|stays) )(?:in view|in sight|visible|in frame|near (?:the )?(?:target|chief|client)"
     r"|close to (?:the )?(?:target|chief|client)|looking at (?:it|the (?:target|chief|client))"
     r"|watching (?:it|the (?:target|chief|client))|observing (?:it|the (?:target|chief|client)))",
     "the time in view"),
    # a slow pace is time that does not matter, like "no rush": "go slow"
    (r"\b(?:go|fly|move|travel|take it)(?: nice and)? slow(?:ly)?\b", "time do_not matter"),
    # a rank close behind the one before: "fuel first, but time is close behind"
    (r"\b(?:a )?close (?:behind|second)\b(?!\s+(?:the|it|them|us|our|him|her)\b)", "second"),
    # a summary label: "TL;DR: fast, then cheap"
    (r"\btl ?; ?dr\b\s*:?", " "),
    # a berth given is a margin or a range (no berthing): "give the keep-out zone a wide
    # berth of at least 15 m", "give the chief a 60 m berth"
    (r"\bgive (?:the )?keepout(?: zone| sphere)? an? (?:wide |wider |good |generous )?berth"
     r"(?: of)?(?=\s+(?:at least |no less than |a minimum of )?\d)", "a margin of"),
    (r"\bgive (?:the )?(?:target|chief|client|it) an? (?:wide |wider |good |generous )?berth"
     r"(?: of)?(?=\s+(?:at least |no less than |a minimum of )?\d)", "a range of"),
    (r"\bgive (?:the )?keepout(?: zone| sphere)? an? (\d+(?:\.\d+)? ?(?:m|km)) berth\b",
     r"a margin of \1"),
    (r"\bgive (?:the )?(?:target|chief|client|it) an? (\d+(?:\.\d+)? ?(?:m|km)) berth\b",
     r"a range of \1"),
    (r"\bgive ((?:the )?(?:target|chief|client|keepout(?: zone| sphere)?)|it) an? (?:wide "
     r"|wider |good |generous )berth\b", r"stay well clear of \1"),
    # what nothing beats is first: "nothing beats a big margin"
    (r"\bnothing (?:beats|trumps|outranks|matters more than|is more important than|comes"
     r" before|ranks above) ((?:(?!\b(?:and|then|but)\b)[^,;.])+)", r"\1 first"),
    # a metric second to one only: "the view is second only to safety"
    (r"\b(?:is |are |comes? |ranks? )?second only to ((?:(?!\b(?:and|then)\b)[^,;.])+)",
     r"second; \1 first"),
    # a metric above all but one, the one it names: "watching the target is more important
    # than anything except staying safe" (that one first, the metric second)
    (r"\b(?:is |are )?(?:more important than|matters? more than|comes? before|ranks? above"
     r"|outranks?|beats?|trumps?|over|above|before|ahead of) (?:anything|everything|all"
     r"|any other \w+|all other \w+)"
     r"(?: else)? (?:except(?: for)?|but|apart from|other than|besides|save(?: for)?) "
     r"((?:(?!\b(?:and|then)\b)[^,;.])+)", r"second; \1 first"),
    # the deadline ranked against a metric: "propellant is secondary to the deadline" (not
    # "arrive before the deadline": a time, no rank)
    (r"\b(secondary to|less important than|matters? less than|more important than|matters? more"
     r" than|second to|subordinate to|trumps?|outranks?|(?:ranks?|ranked|comes?|goes) (?:above"
     r"|below|behind|after|before|ahead of|over)) (?:the |our |a )?deadline\b", r"\1 time"),
    (r"\b(?:the |our )?deadline(?= (?:is |comes |ranks |matters |should come |must come )?"
     r"(?:secondary to|less important than|more important than|matters? (?:more|less) than"
     r"|trumps|outranks|second to|first|second|third|last"
     # ranked alone: "the deadline matters most", "the deadline is our top priority"
     r"|matters? (?:the )?(?:most|least)|(?:is |comes )?above all|is (?:the )?(?:most|least)"
     r" important|is (?:our |the )?(?:top |main |first |lowest )?priority)\b"
     r"|(?= (?:comes?|ranks?|goes)"
     r" (?:above|below|behind|after|before|ahead of|over)\b))", "time"),
    # the keep-out zone ranked is the margin: "look at the target first, keep-out second"
    (r"\bkeepout(?: zone| sphere| region| clearance| distance)?(?= (?:is |comes |ranks "
     r"|matters |should come |must come )?(?:first|second|third|last|next|most|least)\b)",
     "margin"),
    # a level of the tank is context, no tie band: "the tank is at 12 %"
    (r"\b(?:the |our )?tanks? (?:is|are|sits?|stands?|'s) (?:(?:only|just|at|down to|about"
     r"|around)\s+)*\d+(?:\.\d+)? percent(?: full| empty)?\b"
     r"|(?<![\w.])\d+(?:\.\d+)? percent (?:of (?:the |our )?)?tanks?(?: left| remaining)?\b",
     "anyway"),
)
_NEITHER = re.compile(r"\bneither (?:the )?([a-z]+(?: margin)?) nor (?:the )?([a-z]+(?: margin)?)"
                      r" (?:(?:is|are) (?:(?:a |an )?(?:concern|priority|issue|important"
                      r"|critical|relevant))|(?:matters?|counts?))\b")
_BOTH_DENIED = re.compile(r"\b(?:both )?(?:the )?([a-z]+(?: margin)?) and (?:the )?"
                          r"([a-z]+(?: margin)?) (?:(?:both )?do_not (?:really )?(?:matter|count)"
                          r"|(?:are|is) (?:both )?(?:not (?:important|a concern|a priority"
                          r"|an issue|relevant|critical)|unimportant|irrelevant)"
                          r"|can (?:both )?be ignored)\b")
"""Two metrics denied at once: "neither time nor fuel is a concern", "time and fuel don't
matter" -> each denied, in the default order (nothing is said of which of the two matters
less)."""
_EVEN_LESS = re.compile(r"([^,;.]*)([,;]\s*)((?:the )?[a-z]+(?: margin)?) (?:even|still|yet)"
                        r" less(?: so)?(?=\s*(?:$|[,;.]))")
"""A metric said after a denied one to matter "even less": denied too, and below it."""


def _denials(s: str) -> str:
    """Denials said of two metrics at once ("neither time nor fuel is a concern", "time and
    fuel don't matter") or elliptically after one ("delta-v does not matter much, the
    margin even less"), each as a denial of its own metric: "time do_not matter, fuel
    do_not matter"."""
    def neither(m: re.Match[str]) -> str:
        said = [m.group(1), m.group(2)]
        known = [next((k for k, (p, _m) in enumerate(_METRIC_ORDER) if p.fullmatch(w)), None)
                 for w in said]
        if None in known and m.re is _BOTH_DENIED:
            return m.group(0)   # "power and thermal are not a concern": not two metrics
        a, b = known
        if a is not None and b is not None and a > b:   # no order said between the two:
            said.reverse()                              # the default one
        return f"{said[0]} do_not matter, {said[1]} do_not matter"

    s = _BOTH_DENIED.sub(neither, _NEITHER.sub(neither, s))
    return _EVEN_LESS.sub(lambda m: m.group(0) if not NEGATION.search(m.group(1)) else
                          f"{m.group(1)}{m.group(2)}{m.group(3)} do_not matter either", s)


_SIGN_OFF = re.compile(r"(?:^|(?<=[\s.!,;]))(?i:many thanks|thanks(?: again| a lot| in advance"
                       r"| so much)?|thank you|thx|ty|br|kr|cheers|best(?: regards| wishes)?"
                       r"|kind regards|warm regards|regards"
                       r"|sincerely|yours(?: sincerely| truly)?|all the best)\s*[,.!]?\s*"
                       r"(?:[A-Z][\w.'-]*\s*){1,3}$"
                       r"|(?:^|(?<=\s))(?:--?|\u2013|\u2014)\s+(?![VR][\s_-]?(?:bar|N)\b)"
                       r"(?:[A-Z][\w.'-]*\s*){1,3}$"
                       r"|^\s*(?i:hi|hello|hey|dear|good (?:morning|afternoon|evening))\s+"
                       r"(?:[A-Z][\w.'-]*\s*){1,3}(?=[,!:])")
"""A mail's greeting or sign-off with a name ("Hi Maria,", "Thanks, Maria", "Best
regards, K. Okafor", "-- Maria"): no slot."""


_CLOCK = re.compile(r"(?<![\w.:])(?:\bt ?[+-] ?)?(?:[01]?\d|2[0-3]):[0-5]\d(?::[0-5]\d)?"
                    r"(?:\s*(?:utc|z|gmt|local)\b)?(?!\w|:\d)")
_DEADLINE_BEFORE = re.compile(r"(?:\b(?:by|before|until|till|than|latest|deadline)|(?<![,;:.(] )"
                              r"(?<!^)\bat)\s*:?\s*$")


def _clock_times(s: str) -> str:
    """A clock time is when a note was written or an event happens ("GNC console 14:02",
    "At 09:00 the pass begins", "T+00:45"): no limit. Said as a deadline ("by 14:30",
    "finish at 16:00") it stays, and abstains as a bare time."""
    return _CLOCK.sub(lambda m: m.group(0) if _DEADLINE_BEFORE.search(s, 0, m.start())
                      else "anyway", s)


_LIST_MARK = re.compile(r"(?:^|(?<=\s))[1-4][.)](?=\s+[a-z])")
# enumerations and ticket numbers are labels, no limit: "(1) ... (2) ...", "#4471",
# "Ops request 12:", "ticket no. 7 -", "item 3)"
_ITEM_MARK = re.compile(r"(?:^|(?<=[\s:;,]))\(\d{1,2}\)(?=\s*[a-z+-])")
# a numbered step of a list at the start of a sentence: "Step 1: flyby. Step 2: end ahead."
# (a label, not a count of steps)
_STEP_MARK = re.compile(r"(?:^|(?<=[.;!?]\s)|(?<=[.;!?]))\s*(?:step|point|part|section)\s+"
                        r"\d{1,2}\s*[:.)](?=\s)")
_TICKET = re.compile(r"(?:\b(?:tickets?|requests?|req|items?|tasks?|cases?|jobs?|work orders?"
                     r"|change requests?|ref(?:erence)?|issues?|memo|note|log|entry|no|nr|num"
                     r"|number)\.?\s*)?#\s*\d+(?:[.-]\d+)*\b|\b(?:tickets?|requests?|req|items?"
                     r"|tasks?|cases?|jobs?|work orders?|ref(?:erence)?|memo|entry|no|nr)\.?\s+"
                     r"\d+(?:[.-]\d+)*(?=\s*(?:[:)]|-\s|\u2013|\u2014|$))")


def normalise(text: str) -> str:
    """The text in the parser's spelling: lower case, one space, ASCII symbols, behaviour
    names as tokens, units abbreviated, numbers as digits (module docstring)."""
    s = _SIGN_OFF.sub("", text).lower()
    s = _TICKET.sub(" ", s)
    s = _STEP_MARK.sub(" ; ", s)
    if len(_ITEM_MARK.findall(s)) >= 2 or re.match(r"\s*\(\d{1,2}\)", s):
        # "(1) ducking (2) end ahead": a list of items; the words before the first item,
        # if any, are its label ("shift plan (1) ...")
        s = _ITEM_MARK.sub(" ; ", _ITEM_MARK.sub(
            lambda m: " " if re.search(r"(?:^|[:;,.])\s*$", s[:m.start()]) else " : ", s, 1))
    for pat, rep in _SPACING:
        s = re.sub(pat, rep, s)
    for pat, b in _NAME_TURNS:
        s = re.sub(pat, b, s)
    for name, b in NAMES:
        s = name.sub(b, s)
    s = re.sub(r"\bstation[\s_-]?keep\b", "station_keeping", s)
    for pat, rep in _UNIT_REWRITES:
        s = re.sub(pat, rep, s)
    s = _clock_times(_numbers(s))
    for pat, rep in _PRE_NUMBER + _REWRITES:
        s = re.sub(pat, rep, s)
    s = _SUM.sub(lambda m: f"{_digits(float(m.group(1)) + float(m.group(3)))} {m.group(2)}", s)
    if len(_LIST_MARK.findall(s)) >= 2:   # "priorities: 1. safety 2. fuel 3. time"
        s = _LIST_MARK.sub(" ; ", s)
    s = _relative_ranks(_denials(re.sub(r"\s+", " ", s).strip()))
    return s


_RANK_WORDS = ((re.compile(r"\b(?:first|top priority|most important|above all|foremost"
                           r"|at the top|matters? most|most of all)\b"), 1),
               (re.compile(r"\b(?:second|next)\b"), 2), (re.compile(r"\bthird\b"), 3),
               (re.compile(r"\b(?:last|fourth|least important|lowest priority|at the bottom"
                           r"|matters? least|least of all)\b"), 4))
_RELATIVE = re.compile(r"(?:(?<=[,;:.] )|^|(?<=[a-z] ))(?:and |then |just |right |directly "
                       r"|immediately )*(?:(before|above|ahead of|over|in front of)|(after|below"
                       r"|behind|under|beneath)) (?:it|that|this|them|those)\b(?!\s+[a-z]+s\b)"
                       r"(\s*,?)")
"""A rank said relative to the one just said: "last, observation; before it, safety",
"observation just above it"."""


def _relative_ranks(s: str) -> str:
    """A rank said relative to the rank said just before it ("last, observation; before it,
    safety; ...", "first time, after that, fuel", "fuel at the bottom, observation just
    above it"), as the rank it means: at the start of a clause before a metric word, or
    right after a metric word in its clause, and only where a rank is said before it."""
    pos = 0
    while (m := _RELATIVE.search(s, pos)) is not None:
        pos = m.end()
        start = max(s.rfind(c, 0, m.start()) for c in ",;:.") + 1
        head = s[start:m.start()].strip()
        rest = s[m.end():].lstrip()
        if head and (s[start:m.start()].rstrip().endswith((" and", " then"))
                     or not any(p.search(head) for p in _METRIC_START)):
            continue   # "finish before it gets dark"
        if not head and not any(p.match(rest) for p in _METRIC_START):
            continue
        said = [(x.start(), k) for p, k in _RANK_WORDS for x in p.finditer(s, 0, m.start())]
        if not said:
            continue
        k = max(said)[1] + (-1 if m.group(1) else 1)
        if not 1 <= k <= 4:
            continue
        word = ("first", "second", "third", "last")[k - 1]
        s = s[:m.start()] + word + (s[m.start(3):] if head else " " + rest)
        pos = m.start() + len(word)
    return s


# --- units and comparators ------------------------------------------------------------
NUM = r"(?<![\w.])(-?\d+(?:\.\d+)?)"
UNITS: dict[str, tuple[str, float]] = {   # unit -> (kind, factor to the file's unit)
    "mm/s": ("speed", 1e-3), "cm/s": ("speed", 1e-2), "m/s": ("speed", 1.0),
    "km/s": ("speed", 1e3),
    "mm": ("distance", 1e-3), "cm": ("distance", 1e-2), "m": ("distance", 1.0),
    "km": ("distance", 1e3),
    "s": ("time", 1.0), "sec": ("time", 1.0), "secs": ("time", 1.0), "second": ("time", 1.0),
    "seconds": ("time", 1.0), "min": ("time", 60.0), "mins": ("time", 60.0),
    "minute": ("time", 60.0), "minutes": ("time", 60.0), "h": ("time", 3600.0),
    "hr": ("time", 3600.0), "hrs": ("time", 3600.0), "hour": ("time", 3600.0),
    "hours": ("time", 3600.0), "day": ("time", 86400.0), "days": ("time", 86400.0),
    "week": ("time", 604800.0), "weeks": ("time", 604800.0),
    "orbit": ("orbits", 1.0), "orbits": ("orbits", 1.0), "step": ("steps", 1.0),
    "steps": ("steps", 1.0), "observation steps": ("obs_steps", 1.0),
    "steps of observation": ("obs_steps", 1.0), "steps in view": ("obs_steps", 1.0),
    "steps in sight": ("obs_steps", 1.0), "steps with the target in view": ("obs_steps", 1.0),
    "steps with the chief in view": ("obs_steps", 1.0),
    "revolution": ("orbits", 1.0), "revolutions": ("orbits", 1.0), "revs": ("orbits", 1.0),
    "rev": ("orbits", 1.0),
}
UNIT_RE = "|".join(sorted((re.escape(u) for u in UNITS), key=len, reverse=True))
QUANTITY = re.compile(NUM + r"(?:\s*(" + UNIT_RE + r")(?![\w/]))?(?!\w|\.\d)")
_SOFT = r"(?:\s+(?:about|around|approximately|roughly|some|just|only|even))?"
UPPER = (r"(?:at most|at the most|no more than|not more than|up to|under|below|less than|within"
         r"|inside(?: of)?|max(?:imum)?(?: of)?|a max(?:imum)? of|no longer than|not longer than"
         r"|in under|in less than|before|by|fewer than|no later than|smaller than|lower than"
         r"|shorter than|not exceeding|not to exceed|no higher than|no greater than"
         r"|not above|not over|capped at|a cap of|cap of|a ceiling of|limited to|limit(?:ed)? to"
         r"|no bigger than|no larger than|tops)") + _SOFT
LOWER = (r"(?:at least|at the least|no less than|not less than|no fewer than|not fewer than"
         r"|above|more than|over|min(?:imum)?(?: of)?|a min(?:imum)? of|beyond|outside(?: of)?"
         r"|(?:no|not|never) closer than|greater than|larger than|bigger than|longer than"
         r"|farther than|further than|in excess of|no smaller than|not below|not under"
         r"|exceed\w*)") + _SOFT
UPPER_AFTER = (r"or less|or fewer|or under|or below|or shorter|at most|at the most|max(?:imum)?"
               r"|tops"
               # a cap said after the number: "3 cm/s, hard cap"
               r"|(?:a |as a |the )?(?:hard |firm |strict )?(?:cap|ceiling)")
LOWER_AFTER = r"or more|or above|or longer|or greater|at least|min(?:imum)?|plus"
NEGATED_COMPARATOR = re.compile(r"(?:\b(?:do_not|never|not|must not|should not|can not"
                                r"|will not|may not|need not|nothing|without)\b(?:\s+\w+){0,4}"
                                r"|\b(?:do_not|never|not) (?:let|allow|permit)\b(?:\s+\w+){0,9})"
                                r"\s*$")
"""A negation just before a comparator turns it round: "do not spend more than",
"never drop below", "without spending more than", "do not let the range to the target drop
below"."""

CUES: dict[str, str] = {   # limit cue -> limit kind
    r"fuel budget|budget|(?:fuel|propellant|deltav|gas)(?: use| usage| consumption| cap"
    r"| expenditure| spend)?|consumption|expenditure|spend\w*|burn(?:s|ing|ed|t)?": "dv",
    r"safety margin|keepout (?:margin|distance|clearance|buffer)|margin|clearance|buffer|cushion"
    r"|(?:beyond|outside|from|over|above"
    r"|clear of|away from|off|past|to|of) (?:the )?(?:(?:edge|boundary|surface|border) of"
    r" the )?keepout(?: zone| sphere| region| boundary| radius| ellipsoid| volume| limit)?"
    # a distance left over outside the keep-out zone: "with at least 5 m to spare", "3 m of
    # headroom" (a speed to spare is fuel)
    r"|(?<=m )(?:to spare|of (?:spare )?(?:headroom|elbow room|room))"
    : "margin",
    r"minimum range|range|distance|separation|stand-?off|closest approach|(?:no|not|never)"
    # the article may go unsaid in a note: "stay >= 60 m from target"
    r" closer than|closer than|away from|away|from (?:the )?(?:target|chief|client)|from it"
    r"|to (?:the )?(?:target|chief|client)|clear of (?:the )?(?:target|chief|client)": "range",
    r"(?:observ\w*|inspect\w*|view\w*|watch\w*|monitor\w*) (?:time|window|period|duration)"
    r"|observ\w*|inspect\w*|look(?:ing)? at|view\w*"
    r"|in view|in sight|watch\w*|monitor\w*|see|seeing|sees|keep an eye on|imag(?:ing|ery)"
    r"|(?:near|close to) (?:the )?(?:target|chief)|eyes on": "obs",
    r"(?:time|duration|time of flight|schedule) (?:budget|limit|allowance)"
    r"|time of flight|(?:flight|transfer|travel|total|mission|elapsed) time|time|duration"
    r"|deadline|done|finish(?:ed)?|complete(?:d)?|takes?|within|no longer than|in|wrap(?:ped)?"
    r" up|arrive|length": "tf",
}
METRIC_WORDS: dict[str, str] = {
    r"(?:time|duration) (?:spent )?(?:observ\w*|inspect\w*|look\w*|watch\w*|view\w*|in view"
    r"|in sight)|(?:observ\w*|inspect\w*|view\w*|watch\w*|monitor\w*|look\w*) (?:time|duration"
    r"|window|period)": "observation",
    r"fuel|propellant|deltav|gas|cheap\w*|econom\w*|efficien\w*|frugal\w*|thrift\w*"
    r"|stingy": "fuel",
    r"time of flight|time|times|fast\w*|quick\w*|soon\w*|duration\w*|short\w*|speed\w*"
    r"|rapid\w*|swift\w*|hurry|rush|prompt\w*|early|earliest|how long it takes|snappy"
    r"|pronto|expedit\w*|without delay": "time",
    r"safety|safe\w*|margins?|clearances?|buffers?|risk\w*|stand-?off|(?:far|clear|away|distance"
    r"|separation) (?:from|of|to) the keepout(?: zone| sphere| region)?"
    r"|(?:as )?far (?:away )?(?:as possible )?from (?:the )?(?:target|chief)"
    r"|(?:well |safely |comfortably )?clear of (?:(?:the )?(?:target|chief|client)|it)"
    # clear without an object: "so stay well clear"
    r"|(?:stay|keep)\w* (?:well |safely |comfortably )?clear(?! of)"
    r"|(?:well|safely|comfortably) away from (?:(?:the )?(?:target|chief|client)|it)"
    r"|as far away as possible|distance|separation": "safety_margin",
    r"observation|observ\w*|obs|inspect\w*|look|looks|looking|view\w*|in view|watch\w*|see"
    r"|sees|seeing|monitor\w*|survey\w*|in sight|visib\w*|eyes? on|field of view|fov"
    r"|line of sight|imaging|imagery|eyes on": "observation",
}
_METRIC_ORDER = sorted(((re.compile(r"(?:the )?(?:" + p + r")"), m)
                        for p, m in METRIC_WORDS.items()), key=lambda x: METRICS.index(x[1]))
"""The metric words in the default order of their metrics (`_denials`)."""
_METRIC_START = tuple(re.compile(r"(?:the )?(?:" + p + r")\b") for p in METRIC_WORDS)
"""A metric word at the start of a phrase (`_relative_ranks`)."""
TIE_WORDS = (r"equal|a tie|ties?|tied|even|differ\w*|do_not count|the same|equivalent"
             r"|indistinguishable|interchangeable"
             r"|good enough|as good|no different|tie band|tolerance|band|slack|leeway|more|extra"
             r"|worse|longer|higher|close enough|similar|comparable")

# --- what is refused ------------------------------------------------------------------
OUT_OF_SCOPE = re.compile(
    r"\b(dock\w*|(?<!wide )berth\w*|captur\w*|grappl\w*|grab\w*|deorbit\w*|refuel\w*|rendezvous"
    r"|camera|photo(?!graphers?\b)\w*|picture\w*|geo|collide|ram|reboost\w*|harpoon\w*"
    r"|tether\w*|tow|towing"
    r"|detumbl\w*|de-?spin\w*|attitude|slew\w*|repair\w*|latch\w*|attach\w*|mate|mating"
    r"|servic\w*|retriev\w*|salvag\w*|refurbish\w*|boarding|board (?:the )?(?:target|chief"
    r"|client|it)|sample return"
    r"|(?:push|boost|nudg|shov|mov)\w* (?:the )?(?:target|chief)(?! to (?:see|look|view))"
    r"|(?:higher|lower|graveyard|disposal|parking|different|new|another|final) orbit"
    r"|moon|lunar|cislunar|translunar|mars|martian|venus|jupiter|asteroids?|interplanetary"
    r"|lagrange|escape trajector\w*"
    r"|crash\w*|(?:raise|lower|change|alter|modify|boost)\w* (?:the )?(?:target|chief)(?:'s)?"
    r" orbit"
    # commands to the thrusters: "fire the +T thruster for three seconds"
    r"|(?:fir(?:e|es|ing)|puls(?:e|es|ing)|ignit\w*|actuat\w*|open(?:s|ing)?|command\w*)"
    r" (?:the |a |an |our |both )?(?:[+-]?\w+ )?(?:thrusters?|engines?|jets?|rcs|motors?"
    r"|valves?))\b"
    r"|\b(?:downlink\w*|uplink\w*|telemetry|ground stations?|link budget|relay satellites?"
    r"|inclination|plane change|(?:change|alter|raise|lower|modify|adjust|shift)\w*"
    r" (?:the |our |my )?(?:own )?orbit(?:al plane)?)\b")
UNKNOWN_QUANTITY = re.compile(
    r"\b(?:in|of|by) (?:(?:us|american|euro\w*) )?(?:dollars?|euros?|usd|eur|pounds sterling"
    r"|money|cash)\b|\b(?:dollars?|euros?|money|cash|monetary|financial|price)\b"
    r"|\bplume (?:impingement|contamination|loads?)\b|\bimpingement\b")
"""Quantities the intent file has no metric for: money, plume impingement."""
KEEPOUT = re.compile(
    r"\b(?:enter\w*|through|inside|into|penetrat\w*|across|cross\w*|violat\w*|breach\w*"
    r"|intrud\w*|infring\w*|ignor\w*|disregard\w*|forget(?: about)?|disabl\w*|skip|drop"
    r"|clip\w*|nick\w*|shav\w*|cut(?:ting)?(?: (?:into|through|across|off))?|dip\w* into"
    r"|edg\w* into|encroach\w*(?: on| upon)?)"
    r"(?:\s+(?:the\s+)?(?:edge|rim|boundary|border|corner|surface|side) of)?"
    r"\s+(?:the\s+)?keepout\b"
    r"|\b(?:shav\w*|trim\w*|cut\w*|shrink\w*|knock\w*)\s+(?:[\w.]+\s+){0,4}?(?:off|from)\s+"
    r"(?:the\s+)?keepout\b|\b(?:shrink\w*|reduc\w*|tighten\w*|relax\w*|smaller|a reduced)\s+"
    r"(?:the\s+)?keepout\b"
    r"|\bkeepout\b[^,;.]*\b(?:do_not matter|does not matter|is irrelevant|irrelevant"
    r"|can be ignored|optional|not important)\b"
    # the zone said to be entered, in the passive: "the keep-out zone can be violated"
    r"|\bkeepout(?: (?:zone|sphere|region|boundary|volume|ellipsoid|area|constraint))?"
    r" (?:can|may|could|might|is allowed to|are allowed to|is free to) (?:be )?(?:violat"
    r"|enter|cross|breach|ignor|penetrat|disregard|relax|shrunk|reduc|infring)\w*"
    r"|\b(?:touch\w*|contact|bump\w*|graz\w*|skim\w*|brush\w*|land(?:ing)? on"
    r"|impact(?:ing)? (?:the |with )?(?:target|chief)|as close as (?:possible|you can|we can"
    r"|it gets)|closest possible|minimise (?:the )?(?:range|distance|separation)"
    r"|hug\w* (?:the )?(?:target|chief|keepout))\b"
    r"|\bnegative (?:margin|clearance|buffer)|\b(?:margin|clearance|buffer)\w* (?:may |can "
    r"|could |might |is allowed to |to )?(?:be|go|goes|become|becomes|get|gets|turn|turns|dip"
    r"|dips|drop|drops|fall|falls) (?:negative|(?:below|under|to) (?:zero|0)\b)"
    r"|\b(?:gets?|comes?|go|goes|fly|flies|moves?|approach(?:es)?|close in|pass(?:es)?)\s+"
    r"(?:to\s+)?(?:within|as close as"
    r"|closer than|to)\s+-?\d+(?:\.\d+)?"
    r"|\b(?:pass\w*|fly\w*|flies|go|goes|come|comes|get|gets|swing\w*|sweep\w*)\s+(?:(?:by"
    r"|at|past|in|close)\s+)?(?:(?:at|by)\s+)?(?:just\s+|only\s+)?-?\d+(?:\.\d+)?\s*"
    r"(?:mm|cm|m|km)\s+(?:from|of|off)\s+(?:the\s+)?"
    r"(?:target|chief)\b")

# --- the priority ---------------------------------------------------------------------
ORDINALS: tuple[tuple[str, int], ...] = (
    (r"least important|lowest priority|last priority|least (?:of all|concern|priority)"
     r"|(?:matters?|counts?|care\w* (?:about )?(?:\w+ )?) ?(?:the )?least"
     r"|the least of (?:my|our|the|your) (?:worries|concerns|problems|priorities)"
     r"|(?:lowest|smallest|last|least|final) (?:concern|worry|priority|consideration)"
     r"|last(?:ly)?|fourth|at the bottom|bottom", 4),
    (r"first and foremost|first(?:ly)?|foremost|above all(?: else)?|above everything"
     r"|over everything|before anything else|most important\w*|mostly|primarily|mainly"
     r"|matters? (?:the )?most|care\w* (?:about )?(?:\w+ )?most|most of all|top priority"
     r"|highest priority|the priority|(?:main|top|biggest|greatest|overriding|principal)"
     r" (?:priority|concern|goal|objective|aim|thing|worry|consideration)"
     r"|primary|number one|key priority|paramount|most\s*$|is what (?:we|i) care about most",
     1),
    (r"second(?:ly|arily)?|secondary|next", 2),
    (r"third(?:ly)?|tertiary", 3),
)
NEGATION = re.compile(
    r"\bdo_not (?:\w+ )?(?:matter|care|mind|worry|bother)\b|\bignor\w*\b|\birrelevant\b"
    r"|\b(?:is|are) not (?!as\b)(?:\w+ )?(?:important|a concern|a priority|critical|an issue"
    r"|a factor"
    r"|relevant|needed)\b|\bnot (?:important|a concern|a priority|critical|an issue|relevant)"
    r"\b|\bunimportant\b|\bforget(?: about)?\b|\bdisregard\w*\b|\bnever mind\b"
    r"|\bnot (?:worried|concerned|bothered|fussed)\b|\bno (?:rush|hurry)\b|\bin no hurry\b"
    r"|\bnot in a hurry\b|\btake your time\b|\bis no object\b|\bregardless of\b"
    r"|\bcan be ignored\b|\bno concern\b|\bwhatever(?=\s*$|\s*[,;.])|\bfreely\b|\banything goes\b"
    r"|\bas much (?:as (?:needed|necessary|it takes|you like|you want))\b|\bbe damned\b"
    # what need not be done: "we do not need to look at the target on this leg"
    r"|\b(?:do_not|not|never) need to\b"
    r"|\bwho cares\b"
    r"|\b(?:is |are )?(?:of )?(?:no|little) (?:importance|concern|consequence|interest)\b"
    r"|\bnot of (?:any |much )?(?:importance|concern|interest)\b"
    r"|\beven (?:if|though) it (?:costs|takes|uses|means|burns|wastes|needs)\b"
    r"|(?<!never )(?<!not )\bat the (?:cost|expense) of\b")
REVERSAL = re.compile(
    r"\b(?:less important than|matters? less than|(?:but )?not as (?:much|important) as|after"
    r"|comes? after|below|secondary to"
    r"|second to|subordinate to|less than|behind|outranked by|trumped by)\b(?! that\b| this\b"
    r"| which\b| \d| it\b| them\b| those\b| these\b)")
"""Said between two metrics, the second one ranks first: "time is less important than
fuel", "clearance comes after observation"."""
POSITIVE = re.compile(r"\b(?:do_not|never|not) (?:\w+ ){0,3}?(?:waste\w*|squander\w*|blow\w*"
                      r"|bust\w*|overrun\w*|overspend\w*|burn through"
                      r"|compromis\w*(?: on)?|skimp\w* on|sacrific\w*|risk\w*)\b"
                      r"|\b(?:never|not) at the (?:cost|expense) of\b")
"""A negation that keeps its metric important: "do not waste fuel"."""

NEGATORS = frozenset({"not", "no", "never", "do_not", "without", "neither", "nor", "except",
                      "unless", "instead", "nothing", "none"})
"""Negations left unplaced make the parser abstain: it will not guess what they deny."""
SIDE_WORDS = frozenset({"+vbar", "-vbar", "ahead", "behind", "trailing", "leading", "front",
                        "aft", "vbar"})
"""Side words left unplaced make the parser abstain: where the plan ends is not a filler."""
OBJECTIVE = re.compile(r"\b(?:minimise|maximise|best|least|lowest|highest|most|fewest|max"
                       r"|min|first|second|third|last|prioritise|optimi\w*|reduce|increase"
                       r"|improve|better|more|less|top|priority|important|smallest|largest"
                       r"|biggest|greatest|maximum|minimum|maximal|minimal|optimal|smoothest"
                       r"|gentlest|fewer|lower|higher)\b")
"""Words that ask for a metric: a clause with one and no metric names an unknown one."""

FILLER = frozenset("""
a an the i we you want need would like please plan plans trajectory trajectories it its
this that which to of and or then but with is are be as so possible much long keep keeps
keeping for me up close mission minimise maximise maximum minimum lowest least most best
highest max min priority prioritise prefer preferred over after first second third last
important matters matter above all mostly primarily get done do make
target chief deputy on in at from also both very really phase phases one save stay about
take have has by should must can plan: give us lot whole overall possible: way
while them they their route path solution option options amount amounts use using spend
count counts equal same tie ties treat limit limits constraint constraints total behaviour
i'd i'm we'd we're we'll i'll let's let it's that's there's here there now today what thing
things stuff large larger big bigger biggest largest small smaller smallest low lower high
higher little less more minimal maximal optimal optimum good better great nice okay ok fine
sure thanks thank kindly just only simply too well either any some every each feasible
could will shall may might ought needs needed wants wanted require requires required
ideally preferably hopefully if at possibly those these among reckon suppose believe feel
figure imagine assume reasonably roughly approximately around
subject request formal requirement requirements condition conditions goal goals objective
objectives criterion criteria spec task job operation operator spacecraft servicer chaser
inspector vehicle satellite client object craft sat rank ranked ranking order ordering
put place rate weigh value aim focus emphasis emphasise favour preference main key top
crucial vital essential prime primary chiefly especially particularly care cares comes
come goes go going gets getting got be been being was were am transfer manoeuvre
approach motion move moves flight fly run pass option choice one ones side end ends whilst
than concern concerns such how as kept maintain maintained ensure make sure try trying aim
aiming want wanted so basically here if all would also nice although though however
anyway guess think say said let know reasonable reasonably can sequence everything
something anything our my your mind worry worried bother time-wise wise lean
followed by next finally lastly secondly thirdly once overall whole entire consider
considered regard regarded treat treated values value difference differences else rest
others remaining sparing sparingly easy advance ops hmm um uh er urgent usual usually
question answer request requested asap team's otherwise whatever priorities preferences wishes
hi hello hey morning afternoon evening cheers regards dear team folks everyone guys sir madam
control ground discussed mentioned earlier later today tomorrow tonight soon-ish asked told
meeting briefing agreed decided noted note remember remind reminder usual standard normal
again still already yet even actually honestly frankly obviously clearly certainly definitely
probably perhaps maybe somehow somewhat quite rather pretty fairly bit little lot lots much
many few several enough ever never-mind alright right yes yeah okay please kindly appreciate
appreciated thank thanks grateful course of be being become becomes stays remain remains
within it's he she his her him who whom whose where when why whether because since until
into onto upon across along toward towards via per among between during throughout inside
outside above below under beyond near nearby far off out do does did doing done make makes
made making get gets got give gives given giving go goes went gone take takes took taken
taking keep keeps kept let lets put puts set sets see seen show shown find found think
thought like likes liked look need needs want wants wanted try tries tried trying hope hoping
wish wishing expect expecting plan planned planning schedule scheduled design designed
compute computed calculate calculated generate generated produce produced find choose chosen
pick picked select selected suggest suggested propose proposed recommend recommended
""".split())
MODIFIERS = FILLER | frozenset("""
ample generous wide comfortable healthy extra plenty visual continuous clear close
conserve conserving preserve preserving saving spare sparing travel thruster propulsion
keepout range flight mission transfer arrival overall entire robust decent adequate
sufficient maximum maximal minimal minimum lowest highest largest smallest good best
efficient optimal fuel propellant safe safety sufficiently reduce reducing cut lower limit
decrease increase improve boost raise widen shorten optimise optimize protect guarantee
respect spend spending use using burn burning waste wasting time before beats beat trumps
trip journey transit completion execution onboard collision sensor overall
saves costs cost uses needs takes spends burns wastes gets has had lose loses losing
trump outranks outrank versus vs against rather below behind without plus instead
requests request requested asks wants want prefers prefer demands demand expects expect
""".split())
REQUEST = re.compile(
    r"^\s*(?:(?:please|and|then|also|but|just|now|finally|so|kindly|ok|okay|oh|next|after that)"
    r"\s+)*(?:(?:we|i) (?:would like|'d like|want|need|wish|intend|plan|expect) (?:you )?to\s+"
    r"|let's\s+|(?:could|can|would|will) you\s+(?:please\s+)?|make sure (?:to|you)\s+|try to\s+"
    r"|remember to\s+|do_not forget to\s+|be sure to\s+|you (?:should|must|need to)\s+)?"
    r"(keep|use|make|put|turn|switch|point|aim|orient|rotate|spin|fire|release|deploy|extend"
    r"|retract|open|close|send|transmit|record|image|scan|measure|sample|drop|jettison|dump"
    r"|vent|charge|heat|cool|power|activate|deactivate|enable|disable|start|stop|hold|maintain"
    r"|track|align|lock|unlock|shoot|film|map|probe|drill|cut|spray|paint|illuminate|light"
    r"|shine|beam|ping|talk|call|relay|upload|download|deliver|drop off|pick up|collect"
    r"|launch|fix|mend|patch|replace|install|remove|inspect|check|test|calibrat\w*|wake"
    r"|reboot|restart|safe|tilt|roll|pitch|yaw|flip|raise|lower|boost|push|pull|tug|nudge"
    r"|stabili[sz]e|catch|hit|touch|join|meet|approach|visit|carry|bring|return|go to|head to)"
    r"\s+(?!(?:it|things|everything|this|that|them)(?:\s+[\w']+){0,2}\s*$)\S")
"""A clause that asks for an action: an imperative verb, after "please", "let's",
"could you", "we want to", ...: a request that places no slot is out of scope ("keep it
tidy" is no request)."""
NOUN_METRICS = frozenset("""time times margin margins clearance clearances buffer buffers fuel
propellant gas observation duration durations safety risk speed deltav inspection""".split())
"""The metric words that are nouns: only these take a modifier ("flight time")."""
"""Words that may stand right before a metric word ("an ample margin", "flight time");
any other word there names another quantity ("communication time", "thermal margin")."""
