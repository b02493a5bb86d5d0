"""Heuristic baselines: random admissible plans and waypoints (the checks they pass are
in `admissibility`).

- Heuristic reasoning (paper, "End-to-end evaluation"): a random admissible behaviour
  sequence from the domain holding x0, for the scenario's mission (any mission if none),
  with durations uniform in the phase windows and N <= N_MAX = 100 steps.
- Heuristic waypoints (paper, "Performance of waypoint generation"): each
  waypoint uniform in its target domain (Table 1); durations uniform integers in the phase
  windows summing to the plan's N. The E/I sign of x0 is kept along the sequence, because
  flipping it means passing through zero R/N separation (unsafe); it is drawn afresh only
  after a V-bar axis domain (c, e), where the separation is already near zero.

Durations are drawn exactly uniformly over the admissible integer tuples by counting the
tuples (a small dynamic programme over at most 3 behaviours and 100 steps) instead of by
rejection: the same distribution, with no retry loop and no fallback.
"""

from __future__ import annotations

from collections.abc import Sequence
from functools import lru_cache

import numpy as np

from ..astro.constants import N_MAX
from ..schemas import Plan, Scenario, Waypoints
from .admissibility import check_plan, start_sequences
from .context import ScenarioContext
from .domains import DOMAIN_BOXES, domain_scale, ei_sign
from .domains import sample_in_domain as _sample_in_domain


@lru_cache(maxsize=512)
def _counts(windows: tuple[tuple[int, int], ...], total_max: int) -> np.ndarray:
    """c[k, s] = number of integer tuples for behaviours k.. (in their windows) summing to s."""
    K = len(windows)
    c = np.zeros((K + 1, total_max + 1), dtype=float)
    c[K, 0] = 1.0
    for k in range(K - 1, -1, -1):
        lo, hi = windows[k]
        for d in range(lo, min(hi, total_max) + 1):
            c[k, d:] += c[k + 1, : total_max + 1 - d]
    c.flags.writeable = False
    return c


def sample_durations(rng: np.random.Generator, windows: Sequence[tuple[int, int]],
                     total: int | None = None, cap: int = N_MAX) -> list[int]:
    """Integers d_k in windows[k], uniform over all such tuples with sum == total
    (or, if total is None, with sum <= cap). ValueError if there is none."""
    top = cap if total is None else total
    if top < 0:
        raise ValueError("no duration tuple fits")
    c = _counts(tuple((int(a), int(b)) for a, b in windows), top)
    if total is None:
        w = c[0].copy()
    else:
        w = np.zeros(top + 1)
        w[top] = c[0, top]
    if w.sum() <= 0:
        raise ValueError(f"no duration tuple in windows {list(windows)} "
                         + (f"sums to {total}" if total is not None else f"fits in {cap}"))
    remaining = int(rng.choice(top + 1, p=w / w.sum()))
    out = []
    for k, (lo, hi) in enumerate(windows):
        ds = np.arange(lo, min(hi, remaining) + 1)
        wk = c[k + 1, remaining - ds]
        d = int(rng.choice(ds, p=wk / wk.sum()))
        out.append(d)
        remaining -= d
    assert remaining == 0
    return out


def heuristic_plan(scenario: Scenario, rng: np.random.Generator) -> Plan:
    """Heuristic reasoning: a uniformly random admissible sequence from x0's domain for the
    scenario's mission, durations uniform in the windows with N <= 100, tf_s = N dt."""
    ctx = ScenarioContext.of(scenario)
    dt = ctx.dt_s
    start, specs = start_sequences(scenario)
    spec = specs[int(rng.integers(len(specs)))]
    steps = sample_durations(rng, ctx.windows(spec))
    what = "any mission" if scenario.mission is None else f"the {scenario.mission} mission"
    return Plan.model_validate({
        "schema": "intentguide.plan/1",
        "reasoning": (f"Random admissible behaviour sequence from domain {start!r} for "
                      f"{what} (heuristic baseline)."),
        "tf_s": sum(steps) * dt, "b_seq": list(spec.b_seq), "source": "heuristic"})


def heuristic_waypoints(scenario: Scenario, plan: Plan, rng: np.random.Generator
                        ) -> Waypoints:
    """Heuristic waypoints for an admissible plan (see the module docstring)."""
    spec = check_plan(scenario, plan)
    ctx = ScenarioContext.of(scenario)
    dt = ctx.dt_s
    steps = sample_durations(rng, ctx.windows(spec), total=round(plan.tf_s / dt))
    scale = domain_scale(scenario.r_koz_m)
    sign = ei_sign(np.asarray(scenario.x0_roe_m), scale)
    wps = []
    for k, b in enumerate(spec.b_seq):
        if not DOMAIN_BOXES[spec.domains[k]].safe:
            sign = 1 if rng.random() < 0.5 else -1  # free after a V-bar axis domain
        target = spec.domains[k + 1]
        roe = _sample_in_domain(rng, target, sign if DOMAIN_BOXES[target].safe else None,
                                scale)
        wps.append({"behavior": b, "domain": target, "roe_m": [float(v) for v in roe],
                    "steps": steps[k]})
    return Waypoints.model_validate({"schema": "intentguide.waypoints/1", "dt_s": dt,
                                     "waypoints": wps, "source": "heuristic"})
