"""What an intent means for the decision (docs/CONCEPTS.md, "Limits"):

- before solving (`AnswerFilter`): the admissible answers (behaviour sequence, N) of a
  scenario that the intent allows: N dt <= max_tf_s, N <= max_tf_steps, the end domain in
  the terminal domain or side, every required behaviour in the sequence and no forbidden
  one, no waypoint in a forbidden domain (x0's own domain is where the plan starts, not a
  waypoint), at most max_phases behaviours. The reasoners propose only from these (the
  neural one's constrained decoding masks the others). `allowed_answers` refuses an intent
  that leaves none, naming the limit and the smallest value that admits an answer;
- after solving (`misses`): the measured limits of a converged plan, each with how much
  it misses: fuel_mps <= max_dv_mps, safety_margin_m >= min_margin_m, the smallest range
  (safety_margin_m + r_koz_m) >= min_range_m, observation_steps >= min_observation_steps.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from typing import Any

from ..errors import InputError
from ..scenario.admissibility import start_sequences
from ..scenario.context import ScenarioContext
from ..scenario.missions import SequenceSpec
from ..schemas import Scenario
from .model import Intent

PLAN_RULES: tuple[str, ...] = ("limits.max_tf_s", "limits.max_tf_steps", "terminal",
                               "required_behaviors", "forbidden_behaviors",
                               "forbidden_domains", "max_phases")


def broken_rules(intent: Intent, spec: SequenceSpec, n_steps: int, dt_s: float) -> list[str]:
    """The intent's rules (PLAN_RULES names) that the answer (spec, N) breaks."""
    out = []
    lim = intent.limits
    if lim.max_tf_s is not None and n_steps * dt_s > lim.max_tf_s * (1 + 1e-12):
        out.append("limits.max_tf_s")
    if lim.max_tf_steps is not None and n_steps > lim.max_tf_steps:
        out.append("limits.max_tf_steps")
    end = intent.terminal.domains()
    if end is not None and spec.domains[-1] not in end:
        out.append("terminal")
    if any(b not in spec.b_seq for b in intent.required_behaviors):
        out.append("required_behaviors")
    if any(b in spec.b_seq for b in intent.forbidden_behaviors):
        out.append("forbidden_behaviors")
    if any(d in intent.forbidden_domains for d in spec.domains[1:]):
        out.append("forbidden_domains")
    if intent.max_phases is not None and len(spec.b_seq) > intent.max_phases:
        out.append("max_phases")
    return out


@dataclass(frozen=True)
class AnswerFilter:
    """The answers an intent allows (module docstring); `key` identifies it (a cache key
    of the constrained decoder's trie)."""

    intent: Intent
    dt_s: float

    def __call__(self, spec: SequenceSpec, n_steps: int) -> bool:
        return not broken_rules(self.intent, spec, n_steps, self.dt_s)

    @property
    def key(self) -> str:
        i = self.intent
        return repr((i.limits.max_tf_s, i.limits.max_tf_steps, i.terminal.domains(),
                     tuple(i.required_behaviors), tuple(i.forbidden_behaviors),
                     tuple(i.forbidden_domains), i.max_phases, self.dt_s))


Admit = Callable[[SequenceSpec, int], bool]
"""An answer filter: (sequence, N) -> allowed."""


def with_mission(scenario: Scenario, intent: Intent) -> Scenario:
    """The scenario with the intent's mission, when it names one."""
    if intent.mission is None or intent.mission == scenario.mission:
        return scenario
    return scenario.model_copy(update={"mission": intent.mission})


@dataclass
class Pruning:
    """The admissible answers of a scenario before and after the intent's rules, and how
    many each rule excluded (an answer can break several)."""

    total: int
    allowed: int
    excluded: dict[str, int]

    def note(self) -> str:
        if not self.excluded:
            return ""
        parts = ", ".join(f"{k} excluded {v}" for k, v in self.excluded.items() if v)
        return (f"the intent allows {self.allowed} of the {self.total} admissible answers "
                f"(sequence, t_f) ({parts})")


def allowed_answers(scenario: Scenario, intent: Intent) -> tuple[AnswerFilter, Pruning]:
    """The intent's answer filter for the scenario (its mission set) and the pruning it
    makes; InputError naming the rule when no admissible answer is left, with the smallest
    value that admits one (max_tf_s, max_tf_steps, max_phases) or what is admissible."""
    _, specs = start_sequences(scenario)
    ctx = ScenarioContext.of(scenario)
    dt = ctx.dt_s
    answers = [(s, n) for s in specs for n in range(ctx.n_range(s)[0], ctx.n_range(s)[1] + 1)]
    broken = [broken_rules(intent, s, n, dt) for s, n in answers]
    excluded = {r: sum(r in b for b in broken) for r in PLAN_RULES}
    allowed = sum(not b for b in broken)
    prune = Pruning(len(answers), allowed, {k: v for k, v in excluded.items() if v})
    if allowed == 0:
        raise _nothing_left(intent, answers, broken, dt, scenario)
    return AnswerFilter(intent, dt), prune


def _nothing_left(intent: Intent, answers: Sequence[tuple[SequenceSpec, int]],
                  broken: Sequence[list[str]], dt: float, scenario: Scenario) -> InputError:
    """The InputError of an intent that leaves no admissible answer (allowed_answers)."""
    mission = scenario.mission or "any mission"
    # the rule that alone decides it: every answer that keeps the other rules breaks it
    for rule in PLAN_RULES:
        rest = [(a, b) for a, b in zip(answers, broken, strict=True) if set(b) == {rule}]
        if not rest:
            continue
        if rule == "limits.max_tf_s":
            n = min(s_n[1] for s_n, _ in rest)
            return InputError("intent.limits.max_tf_s", f"no admissible {mission} plan is "
                              f"that short: the shortest one the intent allows takes "
                              f"{n * dt:g} s ({n * dt / 3600:.4g} h); give at least that")
        if rule == "limits.max_tf_steps":
            n = min(s_n[1] for s_n, _ in rest)
            return InputError("intent.limits.max_tf_steps", f"no admissible {mission} plan "
                              f"is that short: the shortest one the intent allows takes {n} "
                              "steps; give at least that")
        if rule == "max_phases":
            k = min(len(s_n[0].b_seq) for s_n, _ in rest)
            return InputError("intent.max_phases", f"every admissible {mission} plan the "
                              f"intent allows has more phases: the fewest is {k}")
        ends = sorted({s_n[0].domains[-1] for s_n, _ in rest})
        if rule == "terminal":
            return InputError("intent.terminal", f"no admissible {mission} plan ends there: "
                              f"they end in domain {', '.join(ends)}")
        return InputError(f"intent.{rule}", f"no admissible {mission} plan from x0's domain "
                          "meets it")
    firsts = sorted({r for b in broken for r in b[:1]})
    return InputError(f"intent.{firsts[0]}", "no admissible plan meets the intent's rules "
                      f"together ({', '.join(firsts)} and the others exclude every answer)")


# --- measured limits ------------------------------------------------------------------
@dataclass(frozen=True)
class Miss:
    """A measured limit that a plan does not meet: its value and the limit."""

    limit: str
    value: float
    bound: float

    @property
    def by(self) -> float:
        return abs(self.value - self.bound)

    @property
    def relative(self) -> float:
        return self.by / abs(self.bound) if self.bound else self.by

    def text(self) -> str:
        rel = ">" if is_upper(self.limit) else "<"
        return (f"{self.limit} by {self.by:.3g}{MEASURED_UNITS[self.limit]} "
                f"({self.value:.4g} {rel} {self.bound:.4g})")


MEASURED_UNITS = {"max_dv_mps": " m/s", "min_margin_m": " m", "min_range_m": " m",
                  "min_observation_steps": " steps"}
"""The unit of each measured limit, as printed after its number."""


def is_upper(limit: str) -> bool:
    """Whether a limit is an upper bound (max_...), else a lower one (min_...)."""
    return limit.startswith("max")


def bound_text(limit: str, bound: float) -> str:
    """A measured limit and its bound, e.g. "max_dv_mps <= 0.03 m/s"."""
    return f"{limit} {'<=' if is_upper(limit) else '>='} {bound:g}{MEASURED_UNITS[limit]}"


def measured(metrics: Mapping[str, Any], r_koz_m: float) -> dict[str, float]:
    """The measured quantity of each measured limit (module docstring)."""
    return {"max_dv_mps": float(metrics["fuel_mps"]),
            "min_margin_m": float(metrics["safety_margin_m"]),
            "min_range_m": float(metrics["safety_margin_m"]) + float(r_koz_m),
            "min_observation_steps": float(metrics.get("observation_steps", 0))}


def misses(intent: Intent, metrics: Mapping[str, Any], r_koz_m: float) -> list[Miss]:
    """The measured limits a converged plan misses (empty: it meets every one)."""
    got = measured(metrics, r_koz_m)
    out = []
    for k, bound in intent.measured_limits().items():
        v = got[k]
        bad = v > bound if is_upper(k) else v < bound
        if bad:
            out.append(Miss(k, v, float(bound)))
    return out
