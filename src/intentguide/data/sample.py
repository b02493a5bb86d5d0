"""One dataset sample: a randomised scenario, the heuristic plan and waypoints, the SCP
rollout, its metrics and reward (the paper's (X, y, R)), plus status and solver statistics.

Sample i of seed depends only on (seed, i): the scenario comes from
`sampling.sample_scenario(seed, i, mission)` and the heuristic plan and waypoints from one
generator `np.random.default_rng(np.random.SeedSequence([seed, i, 1]))`.

A solve that does not converge is kept with its status (its metrics are those of the
returned iterate). A solve that raises is recorded too, as `solver_error` with the
exception in `diagnosis`: it would raise again on every rerun, so dropping it would make
the dataset impossible to finish, and a hole would bias the data toward easy cases.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from ..metrics import reward
from ..scenario.heuristics import heuristic_plan, heuristic_waypoints
from ..scenario.sampling import sample_scenario
from ..scp.api import solve
from .config import DETERMINISTIC_COLUMNS, NONDETERMINISTIC_COLUMNS, DatagenConfig

SAMPLE_STREAM = 1
"""Third word of the SeedSequence of the heuristic plan and waypoints of a sample."""

_METRIC_COLUMNS = ("fuel_mps", "time_s", "observation", "observation_steps",
                   "safety_margin_m")


def sample_rng(seed: int, index: int) -> np.random.Generator:
    return np.random.default_rng(np.random.SeedSequence([int(seed), int(index), SAMPLE_STREAM]))


def generate_sample(seed: int, index: int, config: DatagenConfig) -> dict[str, Any]:
    """The row of sample `index` (columns: config.DETERMINISTIC_COLUMNS, then
    config.NONDETERMINISTIC_COLUMNS, the solver's timings)."""
    scenario = sample_scenario(seed, index, config.mission)
    rng = sample_rng(seed, index)
    plan = heuristic_plan(scenario, rng)
    wps = heuristic_waypoints(scenario, plan, rng)
    row: dict[str, Any] = {
        "index": int(index), "seed": int(seed), "mission": scenario.mission,
        "chief_mean_anomaly_deg": float(scenario.chief.mean_anomaly_deg),
        "r_koz_m": float(scenario.r_koz_m), "beta": float(scenario.beta),
        "x0_roe_m": [float(v) for v in scenario.x0_roe_m],
        "intent": list(scenario.intent or []), "b_seq": list(plan.b_seq),
        "tf_s": float(plan.tf_s), "n_steps": round(plan.tf_s / scenario.dt_s),
        "wp_roe_m": [float(v) for w in wps.waypoints for v in w.roe_m],
        "wp_steps": [int(w.steps) for w in wps.waypoints],
        "wp_domains": [w.domain for w in wps.waypoints],
    }
    try:
        traj, res = solve(scenario, wps, plan, config.settings())
    except Exception as exc:  # recorded, not dropped: see the module docstring
        row.update({"status": "solver_error", "iterations": 0, "max_violation": math.nan,
                    "diagnosis": f"exception: {type(exc).__name__}: {exc}"[:500],
                    "wall_s": math.nan, "time_conic_s": math.nan,
                    "time_linearize_s": math.nan, "reward": None})
        row.update(dict.fromkeys(_METRIC_COLUMNS))
        return _ordered(row)
    m = traj.get("metrics") or {}
    row.update({
        "status": res.status, "iterations": int(res.iterations),
        **{k: m.get(k) for k in _METRIC_COLUMNS},
        "reward": (reward(m["fuel_mps"], m["observation"], config.reward_lambda)
                   if m else None),
        "max_violation": float(res.max_violation), "diagnosis": res.diagnosis,
        "wall_s": float(res.wall_s), "time_conic_s": float(res.time_conic_s),
        "time_linearize_s": float(res.time_linearize_s)})
    return _ordered(row)


def _ordered(row: dict[str, Any]) -> dict[str, Any]:
    return {k: row[k] for k in DETERMINISTIC_COLUMNS + NONDETERMINISTIC_COLUMNS}


def run_chunk(seed: int, indices: list[int], config_json: dict[str, Any]
              ) -> list[dict[str, Any]]:
    """Task function of every backend: the rows of `indices` (a plain, picklable top-level
    function taking JSON-ready arguments, so any worker process can run it)."""
    config = DatagenConfig.model_validate(config_json)
    return [generate_sample(seed, i, config) for i in indices]
