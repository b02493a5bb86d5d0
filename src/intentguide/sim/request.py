"""A simulation as one request (the console's `/api/simulate`): a JSON body checked
strictly (a string or a boolean where a number is expected is an error, not coerced), the
runs flown in this process, the summary and the range envelope as JSON."""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from ..errors import InputError
from ..limits import MAX_SIM_RUNS_API
from ..scp.trajectory import Trajectory
from .engine import simulate
from .figure import _nominal_range, range_matrix
from .flown import flown_plan
from .settings import SimSettings
from .summary import describe, runs_table, summary

ENVELOPE_PERCENTILES = (0, 5, 50, 95, 100)
REQUEST_KEYS = ("trajectory", "runs", "seed", "replan", "missed_burn", "thrust_scale_sigma",
                "nav_bias_sigma", "safe_mode", "error_scale", "replan_waypoints")


def _int(data: dict[str, Any], key: str, default: int, lo: int, hi: int) -> int:
    v = data.get(key, default)
    if isinstance(v, bool) or not isinstance(v, int) or not lo <= v <= hi:
        raise InputError(key, f"expected an integer in [{lo}, {hi:,}] (got {v!r})")
    return v


def _num(data: dict[str, Any], key: str, default: float) -> float:
    v = data.get(key, default)
    if isinstance(v, bool) or not isinstance(v, int | float) or not math.isfinite(v):
        raise InputError(key, f"expected a finite number (got {v!r})")
    return float(v)


def _settings(data: dict[str, Any]) -> SimSettings:
    for key in ("replan", "safe_mode", "replan_waypoints"):
        v = data.get(key)
        if v is not None and not isinstance(v, str):
            raise InputError(key, f"expected a string (got {v!r})")
    mb = data.get("missed_burn")
    if mb is not None and mb != "random" and (isinstance(mb, bool) or not isinstance(mb, int)):
        raise InputError("missed_burn", f"expected a burn index, 'random' or null (got {mb!r})")
    return SimSettings(replan=data.get("replan") or "every-burn", missed_burn=mb,
                       thrust_scale_sigma=_num(data, "thrust_scale_sigma", 0.0),
                       nav_bias_sigma=_num(data, "nav_bias_sigma", 0.0),
                       safe_mode=data.get("safe_mode"),
                       error_scale=_num(data, "error_scale", 1.0),
                       replan_waypoints=data.get("replan_waypoints") or "domains")


def simulate_request(data: Any) -> dict[str, Any]:
    """{"trajectory": {...}, "runs": N, "seed": S, "replan", "missed_burn",
    "thrust_scale_sigma", "nav_bias_sigma", "safe_mode", "error_scale"} -> {"simulation":
    simulation.json's summary, "envelope": the true range over time (t_h and the
    percentiles ENVELOPE_PERCENTILES over runs), "nominal": the plan's linear range,
    "r_koz_m" (an ellipsoid's smallest semi-axis), "koz_semi_axes_rtn_m", "worst_run_seed":
    the worst run's seed as a decimal string}.
    InputError naming the key on bad input."""
    if not isinstance(data, dict):
        raise InputError("body", "expected a JSON object")
    for key in data:
        if key not in REQUEST_KEYS:
            raise InputError(str(key), f"unknown key (expected some of "
                             f"{', '.join(REQUEST_KEYS)})")
    traj = data.get("trajectory")
    if not isinstance(traj, dict):
        raise InputError("trajectory", "expected a trajectory object (intentguide.trajectory/1)")
    runs = _int(data, "runs", 20, 1, MAX_SIM_RUNS_API)
    seed = _int(data, "seed", 0, 0, 2**63 - 1)
    flown = flown_plan(Trajectory.from_json(traj))
    cfg = _settings(data)
    if isinstance(cfg.missed_burn, int) and cfg.missed_burn >= len(flown.burn_nodes):
        raise InputError("missed_burn", f"the plan has {len(flown.burn_nodes)} burns "
                         f"(got {cfg.missed_burn})")
    sim = simulate(flown, cfg, runs, seed)
    doc = summary(runs_table(sim), describe(sim))
    doc["figure"] = None
    t, rng = range_matrix(sim)
    alive = np.any(np.isfinite(rng), axis=0)
    pct = np.nanpercentile(rng[:, alive], ENVELOPE_PERCENTILES, axis=0)
    tn, rn = _nominal_range(sim)
    return {"simulation": doc,
            "envelope": {"t_h": (t[alive] / 3600.0).tolist(),
                         **{f"p{q}": row.tolist() for q, row in
                            zip(ENVELOPE_PERCENTILES, pct, strict=True)}},
            "nominal": {"t_h": (tn / 3600.0).tolist(), "range_m": rn.tolist()},
            "r_koz_m": float(flown.koz.scale_m),
            "koz_semi_axes_rtn_m": [float(a) for a in flown.koz.semi_axes_rtn_m],
            # a run seed is a 64-bit integer, which a JavaScript number rounds: the worst
            # run's seed as text, for `simulate --replay-seed`
            "worst_run_seed": str(doc["worst_run"]["seed"])}
