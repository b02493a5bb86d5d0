"""The operator's intent as a file, `intentguide.intent/1` (interfaces.md, "Intent JSON"):
a priority of one to four metrics (the omitted ones follow in the default order), limits,
tie bands, a mission, a terminal domain or side, required and forbidden behaviours,
forbidden domains, a largest number of phases and the words it was said in.

`Intent.from_json` validates strictly (JSON types as they are, unknown keys refused, one
InputError naming the field); `Intent.to_json` writes every key, null where unset."""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any, Final, Literal

from pydantic import BaseModel, ConfigDict, Field, ValidationError, model_validator

from ..errors import InputError
from ..schemas import Behavior, Domain, Finite, Metric, Mission, error_line, require_schema
from ..vocab import METRICS

INTENT_SCHEMA: Final = "intentguide.intent/1"
DEFAULT_ORDER: tuple[str, ...] = METRICS
"""The order the metrics a priority omits follow in (fuel, time, observation,
safety_margin)."""
SIDES: tuple[str, ...] = ("+v", "-v", "center")
SIDE_DOMAINS: dict[str, tuple[str, ...]] = {"+v": ("b", "c"), "-v": ("d", "e"),
                                            "center": ("a",)}
"""The Table-1 domains on each side of the chief: ahead on +V-bar, behind on -V-bar,
around the chief."""
MEASURED_LIMITS: tuple[str, ...] = ("max_dv_mps", "min_margin_m", "min_range_m",
                                    "min_observation_steps")
"""Limits known only after solving (filters of the evaluated plans)."""
PLAN_LIMITS: tuple[str, ...] = ("max_tf_s", "max_tf_steps")
"""Limits known before solving (they prune the admissible answers)."""
TIE_KEYS: tuple[str, ...] = tuple(f"{m}_rel" for m in METRICS)


class _Closed(BaseModel):
    model_config = ConfigDict(extra="forbid", allow_inf_nan=False)


class Limits(_Closed):
    """Hard limits; None = no limit. Times in s or steps of the scenario's dt, delta-v in
    m/s, distances in m (min_margin_m beyond the keep-out zone, min_range_m to the target)."""

    max_tf_s: Finite | None = Field(None, gt=0.0)
    max_tf_steps: int | None = Field(None, ge=1)
    max_dv_mps: Finite | None = Field(None, gt=0.0)
    min_margin_m: Finite | None = Field(None, ge=0.0)
    min_range_m: Finite | None = Field(None, gt=0.0)
    min_observation_steps: int | None = Field(None, ge=1)

    def given(self) -> dict[str, float]:
        """The limits that are set, in declaration order."""
        return {k: v for k, v in self.model_dump().items() if v is not None}


class Ties(_Closed):
    """Tie bands: values of a metric within this fraction of the best value count as equal
    in the lexicographic selection, so the next metric decides."""

    fuel_rel: Finite | None = Field(None, ge=0.0, le=1.0)
    time_rel: Finite | None = Field(None, ge=0.0, le=1.0)
    observation_rel: Finite | None = Field(None, ge=0.0, le=1.0)
    safety_margin_rel: Finite | None = Field(None, ge=0.0, le=1.0)

    def band(self, metric: str) -> float:
        v = getattr(self, f"{metric}_rel")
        return 0.0 if v is None else float(v)


class Terminal(_Closed):
    """Where the plan ends: a domain, or a side of the chief."""

    domain: Domain | None = None
    side: Literal["+v", "-v", "center"] | None = None

    @model_validator(mode="after")
    def _consistent(self) -> Terminal:
        if self.domain is not None and self.side is not None \
                and self.domain not in SIDE_DOMAINS[self.side]:
            raise ValueError(f"domain {self.domain!r} is not on side {self.side!r} (that "
                             f"side holds {', '.join(SIDE_DOMAINS[self.side])})")
        return self

    def domains(self) -> tuple[str, ...] | None:
        """The end domains it allows; None = any."""
        if self.domain is not None:
            return (self.domain,)
        return None if self.side is None else SIDE_DOMAINS[self.side]


class Intent(_Closed):
    """What the operator asked for (module docstring)."""

    schema_: Literal["intentguide.intent/1"] = Field(INTENT_SCHEMA, alias="schema")
    priority: list[Metric] = Field(min_length=1, max_length=4)
    limits: Limits = Field(default_factory=lambda: Limits.model_validate({}))
    ties: Ties = Field(default_factory=lambda: Ties.model_validate({}))
    mission: Mission | None = None
    terminal: Terminal = Field(default_factory=lambda: Terminal.model_validate({}))
    required_behaviors: list[Behavior] = Field(default_factory=list)
    forbidden_behaviors: list[Behavior] = Field(default_factory=list)
    forbidden_domains: list[Domain] = Field(default_factory=list)
    max_phases: int | None = Field(None, ge=1, le=3)
    text: str | None = None

    model_config = ConfigDict(extra="forbid", allow_inf_nan=False, populate_by_name=True)

    @model_validator(mode="after")
    def _consistent(self) -> Intent:
        if len(set(self.priority)) != len(self.priority):
            raise ValueError("priority: each metric at most once")
        both = sorted(set(self.required_behaviors) & set(self.forbidden_behaviors))
        if both:
            raise ValueError(f"forbidden_behaviors: {both[0]!r} is also required")
        if self.max_phases is not None and len(set(self.required_behaviors)) > self.max_phases:
            raise ValueError(f"max_phases: {self.max_phases} is fewer than the "
                             f"{len(set(self.required_behaviors))} required behaviours")
        end = self.terminal.domains()
        if end is not None and set(end) <= set(self.forbidden_domains):
            raise ValueError(f"terminal: every end domain it allows ({', '.join(end)}) is "
                             "forbidden")
        return self

    # --- reading and writing ----------------------------------------------------------
    @classmethod
    def from_json(cls, data: Any, prefix: str = "intent") -> Intent:
        """A validated intent from its JSON object (strict JSON types; InputError naming
        the field, e.g. `intent.limits.max_dv_mps`)."""
        if not isinstance(data, Mapping):
            raise InputError(prefix, "expected an intent object "
                             f"({{\"schema\": \"{INTENT_SCHEMA}\", \"priority\": [...]}})")
        require_schema(dict(data), cls, prefix)
        try:
            return cls.model_validate(dict(data), strict=True)
        except ValidationError as err:
            raise _field_error(prefix, err) from None

    def to_json(self) -> dict[str, Any]:
        """The file's object, every key present (null where unset), `text` last."""
        d = self.model_dump(by_alias=True)
        return {"schema": d["schema"], "priority": d["priority"], "limits": d["limits"],
                "ties": {k: v for k, v in d["ties"].items() if v is not None},
                "mission": d["mission"], "terminal": d["terminal"],
                "required_behaviors": d["required_behaviors"],
                "forbidden_behaviors": d["forbidden_behaviors"],
                "forbidden_domains": d["forbidden_domains"], "max_phases": d["max_phases"],
                "text": d["text"]}

    # --- what it means ----------------------------------------------------------------
    @property
    def order(self) -> list[str]:
        """The full ranking of the four metrics: the priority, then the omitted metrics in
        the default order."""
        return list(self.priority) + [m for m in DEFAULT_ORDER if m not in self.priority]

    def restricts_plans(self) -> bool:
        """Whether anything known before solving narrows the admissible answers."""
        lim = self.limits
        return any((lim.max_tf_s is not None, lim.max_tf_steps is not None,
                    self.terminal.domains() is not None, bool(self.required_behaviors),
                    bool(self.forbidden_behaviors), bool(self.forbidden_domains),
                    self.max_phases is not None))

    def measured_limits(self) -> dict[str, float]:
        """The limits checked on a solved plan's metrics."""
        return {k: v for k, v in self.limits.given().items() if k in MEASURED_LIMITS}

    def has_ties(self) -> bool:
        return any(self.ties.band(m) > 0.0 for m in METRICS)

    def is_plain(self) -> bool:
        """Only an order of the metrics: no limit, tie band, mission or restriction (the
        decision is then exactly the strict lexicographic one of the metric list)."""
        return (not self.restricts_plans() and not self.measured_limits()
                and not self.has_ties() and self.mission is None)


def _field_error(prefix: str, err: ValidationError) -> InputError:
    """One InputError naming the field; a model-level rule names the key its message
    starts with (`priority: ...` -> `intent.priority`)."""
    first = err.errors()[0]
    if first["type"] == "value_error":
        msg = first["msg"].replace("Value error, ", "")
        key, sep, rest = msg.partition(": ")
        loc = ".".join(str(p) for p in first["loc"])
        if sep and key.isidentifier():
            return InputError(".".join(p for p in (prefix, loc, key) if p), rest)
        return InputError(".".join(p for p in (prefix, loc) if p), msg)
    return error_line(prefix, err)


def plain_intent(order: list[str]) -> Intent:
    """The intent of a metric order alone (`--intent a,b,c,d`, a scenario's intent)."""
    return Intent.model_validate({"priority": list(order)})
