"""One dataset sample: a randomised scenario, the heuristic plan and waypoints, the SCP
rollout, its metrics and reward (the paper's (X, y, R)), plus status and solver statistics.

Sample i of seed depends only on (seed, i): the scenario comes from
`sampling.sample_scenario(seed, i, mission)` and the heuristic plan and waypoints from one
generator `seeds.stream_rng(seed, i, seeds.SAMPLE_HEURISTIC)`.

A solve that does not converge is kept with its status (its metrics are those of the
returned iterate). A solve that raises is recorded too (`data.case.solve_case`), as
`solver_error` with the exception in `diagnosis`: it would raise again on every rerun, so
dropping it would make the dataset impossible to finish, and a hole would bias the data
toward easy cases. The task rows' `_unexpected_errors` key feeds the run's error-rate
guard and is not stored.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from .. import seeds
from ..metrics import reward
from ..scenario.heuristics import heuristic_plan, heuristic_waypoints
from ..scenario.sampling import sample_scenario
from ..seeds import stream_rng
from .case import UNEXPECTED_ERRORS_KEY, solve_case
from .config import (
    NONDETERMINISTIC_COLUMNS,
    DatagenConfig,
    broad_columns,
    deterministic_columns,
)

_METRIC_COLUMNS = ("fuel_mps", "time_s", "observation", "observation_steps",
                   "safety_margin_m")


def sample_rng(seed: int, index: int) -> np.random.Generator:
    return stream_rng(seed, index, seeds.SAMPLE_HEURISTIC)


def generate_sample(seed: int, index: int, config: DatagenConfig) -> dict[str, Any]:
    """The row of sample `index` (columns: config.DETERMINISTIC_COLUMNS, then
    config.NONDETERMINISTIC_COLUMNS, the solver's timings)."""
    return _sample(seed, index, config)[0]


def _sample(seed: int, index: int, config: DatagenConfig) -> tuple[dict[str, Any], bool]:
    """(row, whether its solve raised an unexpected exception)."""
    scenario = sample_scenario(seed, index, config.mission, config.distribution)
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
    if config.distribution == "broad":
        row.update(broad_columns(scenario.chief.model_dump(), scenario.dt_s))
    res = solve_case(scenario, plan, lambda _s, _p: wps, config.settings())
    m = res.metrics or {}
    row.update({
        "status": res.status, "iterations": res.iterations or 0,
        **{k: m.get(k) for k in _METRIC_COLUMNS},
        "reward": (reward(m["fuel_mps"], m["observation"], config.reward_lambda)
                   if m else None),
        "max_violation": res.max_violation, "diagnosis": res.diagnosis,
        "wall_s": math.nan if res.raised else res.wall_s, "time_conic_s": res.time_conic_s,
        "time_linearize_s": res.time_linearize_s})
    return _ordered(row, config.distribution), res.unexpected


def _ordered(row: dict[str, Any], distribution: str = "paper") -> dict[str, Any]:
    return {k: row[k] for k in deterministic_columns(distribution) + NONDETERMINISTIC_COLUMNS}


def run_chunk(seed: int, indices: list[int], config_json: dict[str, Any]
              ) -> list[dict[str, Any]]:
    """Task function of every backend: the rows of `indices` (a plain, picklable top-level
    function taking JSON-ready arguments, so any worker process can run it)."""
    config = DatagenConfig.model_validate(config_json)
    rows = []
    for i in indices:
        row, unexpected = _sample(seed, i, config)
        rows.append({**row, UNEXPECTED_ERRORS_KEY: int(unexpected)})
    return rows
