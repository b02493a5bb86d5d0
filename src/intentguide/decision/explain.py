"""Explain: the decision's reason as structured claims, rendered to one sentence, and a
checker that re-checks every claim against the evaluated candidates' numbers.

The claims (`Explanation.claims`):
- `Chosen`: the intent's top two metrics that decided, and over how many other converged
  plans (or that it is the only converged one of those evaluated); `within_limits`: the
  comparison is among the plans that meet every limit of the intent;
- `Compared`, one per named metric: the chosen plan's measured value and the next plan's
  (the strict lexicographic best of the other converged candidates, `select`, operator
  reading of observation), and the difference, zero when the two are `select.tied`;
- `Excluded`: a measured limit, its bound, how many of the converged plans it excluded;
- `Pruned`: the intent's rules known before solving and how many admissible answers they
  left; `Binding`: the limits without which the choice would differ; `TieBands`;
- `NoPlan`: no converged plan meets every limit: the limits missed and the closest plan
  with its misses; `NoneConverged`: none converged, the best attempt and its diagnosis.

`render` writes them as one sentence, e.g.

  "Chosen for safety margin then fuel over 7 other converged plans: it keeps 18.7 m of
  margin, 7.2 m more than the next plan; it uses 0.019 m/s of delta-v, 0.0031 m/s more
  than the next plan."

Numbers are printed with VALUE_DIGITS significant digits (differences DIFF_DIGITS; times
in whole seconds, a multiple of dt); a zero difference reads "the same as the next plan".

`check` recomputes every claim from the candidates (its own ordering for the next plan:
a sort comparing the oriented metrics one by one, tied values equal, not `select`'s
elimination; its own counts of the limits' exclusions from the candidates' verdicts; its
own best attempt and closest plan) and returns the false claims (empty: all are true).
Which limits bind is recomputed with the selection rule itself (`select.strict_best`);
the bounds are checked against the operator's intent when it is given; `Pruned` counts the
admissible answers before solving, not candidates, and is not re-checked here.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from functools import cmp_to_key
from typing import Any

from ..intent.limits import Miss, Pruning, bound_text
from ..intent.model import Intent
from .evaluate import Candidate
from .select import Choice, oriented, strict_best, tied

VALUE_DIGITS = 4
DIFF_DIGITS = 3
LABELS: dict[str, str] = {"fuel": "fuel", "time": "time", "observation": "observation",
                          "safety_margin": "safety margin"}
KEYS: dict[str, str] = {"fuel": "fuel_mps", "time": "time_s", "observation": "observation",
                        "safety_margin": "safety_margin_m"}
"""metric -> its key in the metrics."""
NEXT = "the next plan"
NO_PLAN = "no plan satisfies"
"""The head of the reason when no converged plan meets every limit."""


def _v(x: float) -> str:
    return format(x, f".{VALUE_DIGITS}g")


def _d(x: float) -> str:
    return format(x, f".{DIFF_DIGITS}g")


def difference(a: float, b: float) -> float:
    """a - b, zero when the two are `tied` (float noise is no difference)."""
    return 0.0 if tied(float(a), float(b)) else float(a) - float(b)


# --- the claims ----------------------------------------------------------------------------
@dataclass(frozen=True)
class Chosen:
    """The metrics that decided and the field: `others` other converged plans of
    `evaluated` (module docstring)."""

    first: str
    second: str
    others: int
    evaluated: int
    within_limits: bool = False

    def text(self) -> str:
        head = f"Chosen for {LABELS[self.first]} then {LABELS[self.second]}"
        if self.others == 0:
            return head + f", the only converged plan of {self.evaluated} evaluated"
        return head + f" over {self.others} other converged plan{'s' if self.others != 1 else ''}"


@dataclass(frozen=True)
class Compared:
    """One metric of the chosen plan against the next plan: the measured values (and the
    observation steps, for observation), None without a next plan; `diff` = value -
    next_value, 0 when tied."""

    metric: str
    value: float
    next_value: float | None
    diff: float | None
    steps: int = 0
    next_steps: int | None = None

    def text(self) -> str:
        if self.metric == "observation":
            return self._observation()
        s = {"fuel": f"it uses {_v(self.value)} m/s of delta-v",
             "time": f"it takes {self.value:.0f} s",
             "safety_margin": f"it keeps {_v(self.value)} m of margin"}[self.metric]
        if self.diff is None:
            return s
        if self.diff == 0:
            return s + f", the same as {NEXT}"
        more = "more" if self.diff > 0 else "less"
        if self.metric == "time":
            return s + f", {abs(self.diff):.0f} s {more} than {NEXT}"
        unit = " m/s" if self.metric == "fuel" else " m"
        return s + f", {_d(abs(self.diff))}{unit} {more} than {NEXT}"

    def _observation(self) -> str:
        if self.steps == 0:
            s = "it never enters the observation sphere"
            if self.next_steps is None:
                return s
            return s + (f", nor does {NEXT}" if self.next_steps == 0
                        else f", {NEXT} observes for {self.next_steps} steps")
        s = f"it observes for {self.steps} steps at R_o {_v(self.value)}"
        if self.next_steps is None or self.diff is None:
            return s
        if self.next_steps == 0:
            return s + f", {NEXT} never enters the observation sphere"
        if self.diff == 0:
            return s + f", the same as {NEXT}"
        return s + f", {_d(abs(self.diff))} {'higher' if self.diff > 0 else 'lower'} than {NEXT}"


@dataclass(frozen=True)
class Excluded:
    """A measured limit, its bound, and how many of the `converged` plans miss it."""

    limit: str
    bound: float
    excluded: int
    converged: int

    def text(self) -> str:
        return (f"{bound_text(self.limit, self.bound)} excluded {self.excluded} of "
                f"{self.converged} converged plans")

    def missed_text(self) -> str:
        return (f"{bound_text(self.limit, self.bound)} ({self.excluded} of "
                f"{self.converged} converged plans miss it)")


@dataclass(frozen=True)
class Pruned:
    """The intent's rules before solving: `allowed` of `total` admissible answers left,
    the answers each rule excluded (an answer can break several)."""

    total: int
    allowed: int
    excluded: tuple[tuple[str, int], ...]

    def text(self) -> str:
        return Pruning(self.total, self.allowed, dict(self.excluded)).note()


@dataclass(frozen=True)
class Binding:
    """The limits that bind the chosen plan (empty: none binds)."""

    limits: tuple[str, ...]

    def text(self) -> str:
        if self.limits:
            return "binding on the chosen plan: " + ", ".join(self.limits)
        return "none binds the chosen plan"


@dataclass(frozen=True)
class TieBands:
    """The intent's tie bands (metric, relative band), the non-zero ones."""

    bands: tuple[tuple[str, float], ...]

    def text(self) -> str:
        return "tie bands: " + ", ".join(f"{m} within {100 * b:g} %" for m, b in self.bands)


@dataclass(frozen=True)
class NoPlan:
    """No converged plan meets every limit: the limits missed, the closest plan (its
    rank) and its misses."""

    unmet: tuple[Excluded, ...]
    closest_rank: int
    misses: tuple[Miss, ...]

    def text(self) -> str:
        head = ", ".join(e.missed_text() for e in self.unmet)
        return (f"{NO_PLAN}: {head}; the closest plan (rank {self.closest_rank}) misses "
                + "; ".join(x.text() for x in self.misses) + ".")


@dataclass(frozen=True)
class NoneConverged:
    """None of the `evaluated` plans converged: the best attempt's rank, status and
    diagnosis."""

    evaluated: int
    rank: int
    status: str
    diagnosis: str

    def text(self) -> str:
        return (f"None of the {self.evaluated} evaluated plans converged; the best attempt "
                f"(rank {self.rank}) ended {self.status}: {self.diagnosis}")


Claim = Chosen | Compared | Excluded | Pruned | Binding | TieBands | NoPlan | NoneConverged


@dataclass(frozen=True)
class Explanation:
    """The claims of a decision's reason (module docstring); `text()`: the sentence."""

    claims: tuple[Claim, ...]

    def of(self, kind: type[Any]) -> list[Any]:
        """The claims of one kind, in order."""
        return [c for c in self.claims if isinstance(c, kind)]

    def text(self) -> str:
        return render(self)


def render(explanation: Explanation) -> str:
    """The one sentence of an explanation (module docstring)."""
    e = explanation
    none = e.of(NoneConverged)
    if none:
        return str(none[0].text())
    pruned = [p.text() for p in e.of(Pruned) if p.text()]
    no_plan = e.of(NoPlan)
    if no_plan:
        s = str(no_plan[0].text())
        return s + (f" Before solving, {pruned[0]}." if pruned else "")
    chosen, (c1, c2) = e.of(Chosen)[0], e.of(Compared)
    s = f"{chosen.text()}: {c1.text()}; {c2.text()}."
    parts = []
    excluded = e.of(Excluded)
    if excluded:
        parts.append("Limits: " + ", ".join(x.text() for x in excluded))
    parts += [f"before solving, {p}" for p in pruned]
    parts += [b.text() for b in e.of(Binding)]
    parts += [t.text() for t in e.of(TieBands)]
    note = "; ".join(parts)
    return s + (f" {note[0].upper()}{note[1:]}." if note else "")


# --- building them -------------------------------------------------------------------------
def _compared(metric: str, m: Mapping[str, Any], alt: Mapping[str, Any] | None) -> Compared:
    key = KEYS[metric]
    nv = None if alt is None else float(alt[key])
    diff = None if nv is None else difference(m[key], nv)
    if metric != "observation":
        return Compared(metric, m[key], nv, diff)
    return Compared(metric, m[key], nv, diff, int(m["observation_steps"]),
                    None if alt is None else int(alt["observation_steps"]))


def explain(cands: Sequence[Candidate[Any]], chosen: int, intent: Sequence[str],
            within_limits: bool = False) -> Explanation:
    """The claims for choosing cands[chosen] over the others (module docstring)."""
    met = cands[chosen].metrics
    assert met is not None
    others = sum(1 for i, c in enumerate(cands) if i != chosen and c.converged)
    nxt = strict_best([c.metrics for c in cands], intent, exclude=chosen)
    alt = cands[nxt].metrics if nxt is not None else None
    return Explanation((Chosen(intent[0], intent[1], others, len(cands), within_limits),
                        _compared(intent[0], met, alt), _compared(intent[1], met, alt)))


def explain_choice(cands: Sequence[Candidate[Any]], choice: Choice, order: Sequence[str],
                   wanted: Intent | None = None, pruning: Pruning | None = None
                   ) -> Explanation:
    """The claims of the decision stage's choice (`select.choose`) among its candidates,
    under the operator's intent `wanted` and the pruning of its rules."""
    lim = choice.limits
    if choice.chosen is None and lim is None:
        a = cands[choice.attempt]
        return Explanation((NoneConverged(len(cands), a.rank, a.status, a.diagnosis),))
    assert wanted is not None or lim is None
    pruned: tuple[Claim, ...] = ()
    if pruning is not None and pruning.note():
        pruned = (Pruned(pruning.total, pruning.allowed, tuple(pruning.excluded.items())),)
    if lim is None:
        assert choice.chosen is not None
        return explain(cands, choice.chosen, order)
    assert wanted is not None
    given = wanted.limits.given()
    excluded = tuple(Excluded(k, given[k], n, lim.converged) for k, n in lim.excluded.items())
    if not lim.satisfied:
        c = cands[choice.attempt]
        return Explanation((NoPlan(tuple(x for x in excluded if x.excluded), c.rank,
                                   c.misses), *pruned))
    assert choice.chosen is not None
    ok = [i for i, c in enumerate(cands) if c.meets_limits]
    plain = explain([cands[i] for i in ok], ok.index(choice.chosen), order, True)
    tail: list[Claim] = [*excluded, *pruned]
    if excluded:
        tail.append(Binding(lim.binding))
    bands = tuple((m, b) for m, b in lim.bands.items() if b)
    if bands:
        tail.append(TieBands(bands))
    return Explanation(plain.claims + tuple(tail))


# --- the checker ---------------------------------------------------------------------------
def _independent_next(pool: Sequence[Candidate[Any]], chosen: int, intent: Sequence[str]
                      ) -> int | None:
    """The best other converged candidate by a sort comparing the oriented metrics in
    intent order (tied values equal), then the index."""
    rest = [i for i, c in enumerate(pool) if i != chosen and c.metrics is not None]
    if not rest:
        return None

    def better(i: int, j: int) -> int:
        for m in intent:
            a, b = (oriented(_metrics(pool[k]), m) for k in (i, j))
            if not tied(a, b):
                return -1 if a > b else 1
        return -1 if i < j else (1 if i > j else 0)

    return sorted(rest, key=cmp_to_key(better))[0]


def _metrics(c: Candidate[Any]) -> Mapping[str, Any]:
    m = c.metrics
    assert m is not None
    return m


def check(explanation: Explanation, cands: Sequence[Candidate[Any]], chosen: int | None,
          intent: Sequence[str], wanted: Intent | None = None) -> list[str]:
    """The false claims of an explanation of choosing cands[chosen] (None: no choice)
    for the intent (module docstring); [] when every claim is true. `wanted`: the
    operator's intent, whose bounds and tie bands the limit claims must name."""
    e = explanation
    problems: list[str] = []
    if e.of(NoneConverged):
        _check_none(e.of(NoneConverged)[0], cands, chosen, problems)
        return problems
    conv = [i for i, c in enumerate(cands) if c.converged]
    for x in e.of(Excluded) + [u for p in e.of(NoPlan) for u in p.unmet]:
        _check_excluded(x, cands, conv, wanted, problems)
    if e.of(NoPlan):
        _check_no_plan(e.of(NoPlan)[0], cands, chosen, conv, problems)
        return problems
    heads = e.of(Chosen)
    if len(heads) != 1 or chosen is None:
        return problems + [f"expected one chosen plan, got {len(heads)} and {chosen}"]
    head = heads[0]
    pool = [c for c in cands if c.meets_limits] if head.within_limits else list(cands)
    if head.within_limits and not cands[chosen].meets_limits:
        return problems + ["the chosen plan misses a limit"]
    if not cands[chosen].converged:
        return problems + ["the chosen plan did not converge"]
    at = [c is cands[chosen] for c in pool].index(True)
    _check_head(head, pool, at, intent, problems)
    nxt = _independent_next(pool, at, intent)
    met, alt = _metrics(pool[at]), (None if nxt is None else _metrics(pool[nxt]))
    compared = e.of(Compared)
    if [c.metric for c in compared] != list(intent[:2]):
        problems.append(f"compares {[c.metric for c in compared]}, the intent's top two "
                        f"are {list(intent[:2])}")
    for c in compared:
        _check_compared(c, met, alt, problems)
    _check_binding(e, cands, chosen, conv, intent, problems)
    return problems


def _check_none(claim: NoneConverged, cands: Sequence[Candidate[Any]], chosen: int | None,
                problems: list[str]) -> None:
    if chosen is not None or any(c.converged for c in cands):
        problems.append("says none converged, a plan converged")
    if claim.evaluated != len(cands):
        problems.append(f"says {claim.evaluated} evaluated plans, there are {len(cands)}")
    best = min(range(len(cands)), key=lambda i: (cands[i].max_violation, i))
    b = cands[best]
    if (claim.rank, claim.status, claim.diagnosis) != (b.rank, b.status, b.diagnosis):
        problems.append(f"names the attempt of rank {claim.rank} ({claim.status}), the "
                        f"smallest violation is rank {b.rank} ({b.status})")


def _check_excluded(x: Excluded, cands: Sequence[Candidate[Any]], conv: list[int],
                    wanted: Intent | None, problems: list[str]) -> None:
    n = sum(any(m.limit == x.limit for m in cands[i].misses) for i in conv)
    if (x.excluded, x.converged) != (n, len(conv)):
        problems.append(f"{x.limit}: says it excluded {x.excluded} of {x.converged} "
                        f"converged plans, it excludes {n} of {len(conv)}")
    if wanted is not None and wanted.limits.given().get(x.limit) != x.bound:
        problems.append(f"{x.limit}: says bound {x.bound:g}, the intent's is "
                        f"{wanted.limits.given().get(x.limit)}")


def _check_no_plan(claim: NoPlan, cands: Sequence[Candidate[Any]], chosen: int | None,
                   conv: list[int], problems: list[str]) -> None:
    if chosen is not None or not conv or any(cands[i].meets_limits for i in conv):
        problems.append("says no plan satisfies, a converged plan meets every limit")
        return
    closest = min(conv, key=lambda i: (sum(x.relative for x in cands[i].misses), i))
    c = cands[closest]
    if (claim.closest_rank, claim.misses) != (c.rank, c.misses):
        problems.append(f"names the closest plan of rank {claim.closest_rank}, the closest "
                        f"is rank {c.rank}")
    unmet = [x.limit for x in claim.unmet]
    missed = sorted({m.limit for i in conv for m in cands[i].misses})
    if sorted(unmet) != missed or any(x.excluded == 0 for x in claim.unmet):
        problems.append(f"names the limits {unmet} as missed, the plans miss {missed}")


def _check_head(head: Chosen, pool: Sequence[Candidate[Any]], at: int,
                intent: Sequence[str], problems: list[str]) -> None:
    if [head.first, head.second] != list(intent[:2]):
        problems.append(f"names {[head.first, head.second]}, the intent's top two are "
                        f"{list(intent[:2])}")
    others = sum(1 for i, c in enumerate(pool) if i != at and c.converged)
    if (head.others, head.evaluated) != (others, len(pool)):
        problems.append(f"says {head.others} other converged plans of {head.evaluated}, "
                        f"there are {others} of {len(pool)}")


def _check_compared(c: Compared, met: Mapping[str, Any], alt: Mapping[str, Any] | None,
                    problems: list[str]) -> None:
    key = KEYS[c.metric]
    if c.value != met[key]:
        problems.append(f"{c.metric}: says {c.value}, measured {met[key]}")
    if c.metric == "observation" and c.steps != int(met["observation_steps"]):
        problems.append(f"observation: says {c.steps} steps, it observes "
                        f"{int(met['observation_steps'])}")
    if alt is None:
        if c.next_value is not None or c.diff is not None:
            problems.append(f"{c.metric}: a comparison without a next plan")
        return
    if c.next_value is None or c.diff is None:
        problems.append(f"{c.metric}: comparison with {NEXT} missing")
        return
    if c.next_value != float(alt[key]):
        problems.append(f"{c.metric}: says {NEXT} has {c.next_value}, it has {alt[key]}")
    want = 0.0 if tied(float(met[key]), float(alt[key])) else float(met[key]) - float(alt[key])
    if c.diff != want:
        problems.append(f"{c.metric}: says a difference of {c.diff:g}, measured {want:g}")
    if c.metric == "observation" and c.next_steps != int(alt["observation_steps"]):
        problems.append(f"observation: says {NEXT} observes {c.next_steps} steps, it "
                        f"observes {int(alt['observation_steps'])}")


def _check_binding(e: Explanation, cands: Sequence[Candidate[Any]], chosen: int,
                   conv: list[int], intent: Sequence[str], problems: list[str]) -> None:
    bands = {m: b for t in e.of(TieBands) for m, b in t.bands}
    scores = [c.metrics for c in cands]
    for b in e.of(Binding):
        limits = [x.limit for x in e.of(Excluded)]
        binds = [k for k in limits if strict_best(scores, intent, bands=bands, among=[
            i for i in conv if all(x.limit == k for x in cands[i].misses)]) != chosen]
        if list(b.limits) != binds:
            problems.append(f"says {list(b.limits)} bind the chosen plan, {binds} do")
