"""Operator overrides: a behaviour sequence (or a whole plan) in place of the reasoner,
waypoints in place of the waypointer, each checked against the scenario model.

- `plan_from_behaviors`: the operator gives b_seq; the sequence is checked first (the
  error names the offending behaviour as `behaviors[k]`), then t_f is set to the
  midpoint of the sequence's admissible range, N = (N_min + N_max) // 2 steps with
  N_max capped at N_MAX = 100. The midpoint is deterministic (no seed needed to
  reproduce it) and leaves the waypointer the most room for its durations.
- `check_plan_override` / `check_waypoints_override`: the checks of
  `scenario.heuristics` (admissibility; count, behaviours, domains, steps of waypoints).
"""

from __future__ import annotations

from collections.abc import Sequence

from ..errors import InputError
from ..scenario.admissibility import check_plan, check_waypoints
from ..scenario.context import ScenarioContext
from ..scenario.domains import domain_scale
from ..scenario.missions import check_sequence
from ..schemas import PLAN_SCHEMA, Plan, Scenario, Waypoints


def _renamed(err: InputError, old: str, new: str) -> InputError:
    field = new + err.field[len(old):] if err.field.startswith(old) else err.field
    return InputError(field, err.expected)


def parse_behaviors(text: str) -> list[str]:
    """'b1,b2,...' as a list (InputError `behaviors` if empty)."""
    names = [b.strip() for b in text.split(",")]
    if not text.strip() or any(not b for b in names):
        raise InputError("behaviors", f"expected comma-separated behaviour names, got "
                         f"{text!r}")
    return names


def plan_from_behaviors(scenario: Scenario, b_seq: Sequence[str],
                        field: str = "behaviors") -> Plan:
    """The operator's plan for b_seq (module docstring); InputError naming `field[k]`."""
    ctx = ScenarioContext.of(scenario)
    dt = ctx.dt_s
    try:
        spec = check_sequence(list(b_seq), scenario.x0_roe_m, scenario.mission,
                              period_s=ctx.period_s, dt_s=dt,
                              scale=domain_scale(scenario.r_koz_m))
    except InputError as err:
        raise _renamed(err, "plan.b_seq", field) from None
    lo, hi = ctx.n_range(spec)
    n = (lo + hi) // 2
    return Plan.model_validate({
        "schema": PLAN_SCHEMA, "source": "operator", "b_seq": list(b_seq), "tf_s": n * dt,
        "reasoning": (f"operator override: behaviours {', '.join(b_seq)}; t_f at the "
                      f"midpoint of the admissible {lo}-{hi} steps")})


def check_plan_override(scenario: Scenario, plan: Plan) -> None:
    """Admissibility of an operator's plan file (fields `plan.b_seq[k]`, `plan.tf_s`)."""
    check_plan(scenario, plan)


def check_waypoints_override(scenario: Scenario, plan: Plan, waypoints: Waypoints,
                             plan_from_reasoner: bool = False,
                             warnings: list[str] | None = None) -> None:
    """Waypoints against the plan (fields `waypoints.waypoints[k].domain|steps|...`).
    If the plan came from the reasoner, the message says how to give a matching one. With
    `warnings` (an operator's waypoints), one outside its domain's box is a warning there."""
    try:
        check_waypoints(scenario, plan, waypoints, warnings=warnings)
    except InputError as err:
        if plan_from_reasoner and err.field.startswith("waypoints"):
            raise InputError(err.field, f"{err.expected} (the plan came from the reasoner: "
                             f"{', '.join(plan.b_seq)}; give `behaviors` or `plan` matching "
                             f"the waypoints)") from None
        raise
