"""What the scenario model admits for one scenario, as data (verb `describe`): the domains
a-e with their Table-1 bounds and x0's distance to each, x0's domain under the x0 tolerance
(`domains.X0_TOL_M`), the chief period, dt and the N_max cap, and every admissible sequence
of the mission from x0's domain with its phase windows and t_f range (Tables 3-4), or the
real cause when there is none (`admissibility.start_sequences`)."""

from __future__ import annotations

from typing import Any

import numpy as np

from ..errors import InputError
from ..schemas import Scenario
from .admissibility import start_sequences
from .context import ScenarioContext
from .domains import (
    DOMAIN_TOL_M,
    X0_TOL_M,
    DomainBox,
    boxes,
    distances,
    domain_of,
    domain_scale,
    ei_sign,
)
from .missions import N_MAX


def _v_ranges(box: DomainBox) -> list[list[float]]:
    """The allowed ranges of v = dey = diy [m] of a domain box (both E/I signs if safe)."""
    if not box.safe:
        return [list(box.ei_m)]
    return [list(box.v_range(1)), list(box.v_range(-1))]


def describe_scenario(scenario: Scenario, tol_m: float = X0_TOL_M) -> dict[str, Any]:
    """The describe record of `scenario` (module docstring); never raises for a valid
    Scenario: a start state with no admissible sequence gets `sequences` [] and
    `no_sequence` the one-line cause."""
    x0 = np.asarray(scenario.x0_roe_m, float)
    scale = domain_scale(scenario.r_koz_m)
    d = distances(x0, scale)
    name, nearest, dist = domain_of(x0, tol_m, scale)
    ctx = ScenarioContext.of(scenario)
    seqs: list[dict[str, Any]] = []
    cause = None
    try:
        _, specs = start_sequences(scenario, tol_m)
    except InputError as err:
        specs, cause = [], str(err)
    for spec in specs:
        lo, hi = ctx.n_range(spec)
        seqs.append({"mission": spec.mission, "b_seq": list(spec.b_seq),
                     "domains": list(spec.domains),
                     "windows_steps": [list(w) for w in ctx.windows(spec)],
                     "steps": [lo, hi], "tf_min_s": lo * ctx.dt_s, "tf_max_s": hi * ctx.dt_s})
    return {
        "domains": [{"name": b.name, "safe": b.safe, "dlambda_m": list(b.dlambda_m),
                     "dey_diy_m": _v_ranges(b), "da_dex_dix_m": 0.0,
                     "x0_distance_m": float(d[k])}
                    for k, b in enumerate(boxes(scale).values())],
        "domain_scale": scale,
        "x0": {"roe_m": [float(v) for v in x0], "domain": name, "nearest": nearest,
               "distance_m": float(dist), "tol_m": float(tol_m),
               "waypoint_tol_m": DOMAIN_TOL_M, "ei_sign": ei_sign(x0, scale)},
        "mission": scenario.mission, "chief_period_s": ctx.period_s, "dt_s": ctx.dt_s,
        "n_max": N_MAX, "sequences": seqs, "no_sequence": cause,
    }
