"""The decision's reason, built from measured metrics, and a checker of every claim in it.

`explain` names the intent's top two metrics with the chosen plan's measured values and
compares each with the next plan (the strict lexicographic best of the other converged
candidates, `selection`, operator reading of observation), e.g.

  "Chosen for safety margin then fuel over 7 other converged plans: it keeps 18.7 m of
  margin, 7.2 m more than the next plan; it uses 0.019 m/s of delta-v, 0.0031 m/s more
  than the next plan."

Numbers are printed with VALUE_DIGITS significant digits (differences DIFF_DIGITS; times
in whole seconds, a multiple of dt); values tied to within the selection's relative
tolerance (`selection.tied`: float noise) read "the same as the next plan".

`check_reason` parses such a sentence back and recomputes every claim from the candidates'
metrics (its own ordering of the candidates: a sort comparing the oriented metrics one by
one, tied values equal, not `selection`'s elimination): the two metrics named and their
order, the count of other converged plans, each value, each difference and its direction.
It returns the list of false or unparsable claims (empty: the reason is true).
"""

from __future__ import annotations

import re
from collections.abc import Mapping, Sequence
from functools import cmp_to_key
from typing import Any

from ..metrics.ranking import converged, metrics_of, status_of
from .selection import Candidate, oriented, strict_best, tied

VALUE_DIGITS = 4
DIFF_DIGITS = 3
LABELS: dict[str, str] = {"fuel": "fuel", "time": "time", "observation": "observation",
                          "safety_margin": "safety margin"}
_METRIC_OF = {v: k for k, v in LABELS.items()}
NEXT = "the next plan"


def _v(x: float) -> str:
    return format(x, f".{VALUE_DIGITS}g")


def _d(x: float) -> str:
    return format(x, f".{DIFF_DIGITS}g")


def _diff(a: float, b: float) -> float:
    """a - b, zero when the two are `tied` (float noise is no difference)."""
    return 0.0 if tied(float(a), float(b)) else float(a) - float(b)


def _cmp(diff: float, unit: str, up: str, down: str) -> str:
    """', {|diff|} {unit} {up|down} than the next plan' (diff = chosen - next, `_diff`)."""
    if diff == 0:
        return f", the same as {NEXT}"
    return f", {_d(abs(diff))}{unit} {up if diff > 0 else down} than {NEXT}"


def _clause(metric: str, m: Mapping[str, Any], alt: Mapping[str, Any] | None) -> str:
    if metric == "fuel":
        s = f"it uses {_v(m['fuel_mps'])} m/s of delta-v"
        return s + ("" if alt is None else _cmp(_diff(m["fuel_mps"], alt["fuel_mps"]),
                                                " m/s", "more", "less"))
    if metric == "time":
        s = f"it takes {m['time_s']:.0f} s"
        return s + ("" if alt is None else _cmp_time(_diff(m["time_s"], alt["time_s"])))
    if metric == "safety_margin":
        s = f"it keeps {_v(m['safety_margin_m'])} m of margin"
        return s + ("" if alt is None else _cmp(_diff(m["safety_margin_m"],
                                                      alt["safety_margin_m"]),
                                                " m", "more", "less"))
    steps = int(m["observation_steps"])
    if steps == 0:
        s = "it never enters the observation sphere"
        if alt is None:
            return s
        k = int(alt["observation_steps"])
        return s + (f", nor does {NEXT}" if k == 0 else f", {NEXT} observes for {k} steps")
    s = f"it observes for {steps} steps at R_o {_v(m['observation'])}"
    if alt is None:
        return s
    if int(alt["observation_steps"]) == 0:
        return s + f", {NEXT} never enters the observation sphere"
    return s + _cmp(_diff(m["observation"], alt["observation"]), "", "higher", "lower")


def _cmp_time(diff: float) -> str:
    if diff == 0:
        return f", the same as {NEXT}"
    return f", {abs(diff):.0f} s {'more' if diff > 0 else 'less'} than {NEXT}"


def explain(candidates: Sequence[Candidate], chosen: int, intent: Sequence[str]) -> str:
    """The reason for choosing candidates[chosen] (module docstring). Candidates: typed
    outcomes or their records (`selection`: candidates.json entries, trajectory dicts)."""
    m1, m2 = intent[0], intent[1]
    met = metrics_of(candidates[chosen])
    others = sum(1 for i, c in enumerate(candidates) if i != chosen
                 and converged(c))
    nxt = strict_best(candidates, intent, exclude=chosen)
    alt = metrics_of(candidates[nxt]) if nxt is not None else None
    head = f"Chosen for {LABELS[m1]} then {LABELS[m2]}"
    if alt is None:
        head += f", the only converged plan of {len(candidates)} evaluated"
    else:
        head += f" over {others} other converged plan{'s' if others != 1 else ''}"
    return f"{head}: {_clause(m1, met, alt)}; {_clause(m2, met, alt)}."


# --- the checker -------------------------------------------------------------------------
_NUM = r"(-?\d+(?:\.\d+)?(?:e[+-]?\d+)?)"
_HEAD = re.compile(r"^Chosen for (fuel|time|observation|safety margin) then "
                   r"(fuel|time|observation|safety margin)(?: over (\d+) other converged "
                   r"plans?|, the only converged plan of (\d+) evaluated): (.*)\.$")


def _cmp_re(unit: str) -> str:
    return rf"(?:, the same as {NEXT}|, {_NUM}{unit} (more|less|higher|lower) than {NEXT})"


_CMP = _cmp_re("")
_CLAUSES = {
    "fuel": re.compile(rf"^it uses {_NUM} m/s of delta-v({_cmp_re(' m/s')})?$"),
    "time": re.compile(rf"^it takes {_NUM} s({_cmp_re(' s')})?$"),
    "safety_margin": re.compile(rf"^it keeps {_NUM} m of margin({_cmp_re(' m')})?$"),
}
_OBS_NONE = re.compile(rf"^it never enters the observation sphere(?:, nor does {NEXT}|, "
                       rf"{NEXT} observes for (\d+) steps)?$")
_OBS = re.compile(rf"^it observes for (\d+) steps at R_o {_NUM}(?:, {NEXT} never enters the "
                  rf"observation sphere|{_CMP})?$")
_KEYS = {"fuel": ("fuel_mps", "more", "less"), "time": ("time_s", "more", "less"),
         "safety_margin": ("safety_margin_m", "more", "less"),
         "observation": ("observation", "higher", "lower")}


def _independent_next(candidates: Sequence[Candidate], chosen: int,
                      intent: Sequence[str]) -> int | None:
    """The best other converged candidate by a sort comparing the oriented metrics in
    intent order (tied values equal), then the index."""
    rest = [i for i, c in enumerate(candidates) if i != chosen
            and converged(c)]
    if not rest:
        return None

    def better(i: int, j: int) -> int:
        for m in intent:
            a, b = (oriented(metrics_of(candidates[k]), m) for k in (i, j))
            if not tied(a, b):
                return -1 if a > b else 1
        return -1 if i < j else (1 if i > j else 0)

    return sorted(rest, key=cmp_to_key(better))[0]


def _check_diff(metric: str, text_num: str | None, word: str | None, same: bool,
                diff: float, problems: list[str]) -> None:
    key, up, down = _KEYS[metric]
    if same:
        if diff != 0:
            problems.append(f"{metric}: says the same as {NEXT}, differs by {diff:g}")
        return
    want = _cmp_time(diff) if metric == "time" else _d(abs(diff))
    got = text_num
    if metric == "time":
        ok = diff != 0 and f", {got} s {word} than {NEXT}" == want
    else:
        ok = diff != 0 and got == want and word == (up if diff > 0 else down)
    if not ok:
        problems.append(f"{metric}: says {got} {word} than {NEXT}, measured difference "
                        f"{diff:g}")


def check_reason(reason: str, candidates: Sequence[Candidate], chosen: int,
                 intent: Sequence[str]) -> list[str]:
    """The false or unparsable claims of `reason` (module docstring); [] when all true."""
    problems: list[str] = []
    h = _HEAD.match(reason)
    if h is None:
        return ["the reason does not have the form 'Chosen for M1 then M2 ...: ...; ....'"]
    named = [_METRIC_OF[h.group(1)], _METRIC_OF[h.group(2)]]
    if named != list(intent[:2]):
        problems.append(f"names {named}, the intent's top two are {list(intent[:2])}")
    met = metrics_of(candidates[chosen])
    if status_of(candidates[chosen]) != "converged" or met is None:
        problems.append("the chosen plan did not converge")
        return problems
    nxt = _independent_next(candidates, chosen, intent)
    alt = metrics_of(candidates[nxt]) if nxt is not None else None
    others = sum(1 for i, c in enumerate(candidates) if i != chosen
                 and converged(c))
    if h.group(3) is not None:
        if alt is None or int(h.group(3)) != others:
            problems.append(f"says {h.group(3)} other converged plans, there are {others}")
    elif alt is not None or int(h.group(4)) != len(candidates):
        problems.append(f"says the only converged plan of {h.group(4)}, there are "
                        f"{others + 1} converged of {len(candidates)}")
    clauses = h.group(5).split("; ")
    if len(clauses) != 2:
        return problems + [f"expected two clauses, got {len(clauses)}"]
    for metric, clause in zip(named, clauses, strict=True):
        _check_clause(metric, clause, met, alt, problems)
    return problems


def _check_clause(metric: str, clause: str, met: Mapping[str, Any],
                  alt: Mapping[str, Any] | None, problems: list[str]) -> None:
    if metric == "observation":
        _check_observation(clause, met, alt, problems)
        return
    c = _CLAUSES[metric].match(clause)
    if c is None:
        problems.append(f"{metric}: cannot parse {clause!r}")
        return
    key = _KEYS[metric][0]
    want = f"{met[key]:.0f}" if metric == "time" else _v(met[key])
    if c.group(1) != want:
        problems.append(f"{metric}: says {c.group(1)}, measured {want}")
    if (c.group(2) is None) != (alt is None):
        problems.append(f"{metric}: comparison with {NEXT} "
                        + ("missing" if alt is not None else "without a next plan"))
        return
    if alt is not None:
        _check_diff(metric, c.group(3), c.group(4), c.group(3) is None,
                    _diff(met[key], alt[key]), problems)


def _check_observation(clause: str, met: Mapping[str, Any], alt: Mapping[str, Any] | None,
                       problems: list[str]) -> None:
    steps = int(met["observation_steps"])
    alt_steps = None if alt is None else int(alt["observation_steps"])
    n = _OBS_NONE.match(clause)
    if n is not None:
        if steps != 0:
            problems.append(f"observation: says it never enters, it observes {steps} steps")
        said_alt = None if clause.endswith("sphere") else (
            0 if n.group(1) is None else int(n.group(1)))
        if said_alt != alt_steps:
            problems.append(f"observation: says {NEXT} observes {said_alt} steps, it "
                            f"observes {alt_steps}")
        return
    o = _OBS.match(clause)
    if o is None:
        problems.append(f"observation: cannot parse {clause!r}")
        return
    if int(o.group(1)) != steps or o.group(2) != _v(met["observation"]):
        problems.append(f"observation: says {o.group(1)} steps at {o.group(2)}, measured "
                        f"{steps} at {_v(met['observation'])}")
    tail = clause[o.end(2):]
    if alt is None:
        if tail:
            problems.append("observation: a comparison without a next plan")
        return
    if not tail:
        problems.append(f"observation: comparison with {NEXT} missing")
    elif "never enters" in tail:
        if alt_steps != 0:
            problems.append(f"observation: says {NEXT} never enters, it observes "
                            f"{alt_steps} steps")
    elif alt_steps == 0:
        problems.append(f"observation: compares R_o with {NEXT}, which never observes")
    else:
        _check_diff("observation", o.group(3), o.group(4), o.group(3) is None,
                    _diff(met["observation"], alt["observation"]), problems)

