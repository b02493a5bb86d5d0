"""Rollouts for the reasoning dataset: candidate decisions per input, each run through the
frozen waypoint generator and the SCP.

Two candidate sets (`RolloutsConfig.candidate_set`):
- "grid" (the default): the scenario's admissible grid,
  every admissible sequence x `tf_grid` N values spread evenly over its N range
  (`scenario.admissibility.tf_grid`; median 12 candidates), so the label of an intent is
  the best over the whole admissible set, not over a random draw the model never sees;
- "random" (the paper, "Reasoning model": M = 4 random candidates), described next.

Scenario i of seed is `sampling.sample_scenario(seed, i, mission)`. Its M distinct
random candidates (b_seq, t_f) come from `seeds.stream_rng(seed, i, seeds.CANDIDATES)`:
the sequence uniform over `admissible_sequences(mission, domain of x0)`, then N uniform
over the integers of that sequence's t_f range (`tf_range_s`, in steps of dt), redrawn
until the pair is new (the same sequence with another t_f is allowed: some domains have
only two sequences). Each candidate is `Plan(source="heuristic", reasoning="candidate k")`
-> waypointer -> `data.case.solve_case`, giving its status and the four intent metrics. The
`heuristic` waypointer draws candidate k's waypoints from [seed, i, seeds.CANDIDATE_WAYPOINTS, k];
`neural` is the frozen learned model, passed in by the caller as a picklable factory
(`learning.waypoints.load_neural_waypointer`; data/ does not import learning/), its
weights' hash part of the config.

The rollouts do not depend on the intent, so one row per scenario holds all M
candidates; `learning.reasoning.examples` derives the (input, target) pairs of every
intent ordering from them without solving again.

Storage is the generic sharded engine of `data.shards` (`TableSpec` + `generate_shards`):
a spec (Arrow schema, deterministic columns) and a task function.
"""

from __future__ import annotations

from collections.abc import Callable, Iterable
from pathlib import Path
from typing import Any, Final, Literal

import numpy as np
import pyarrow as pa
from pydantic import ConfigDict, Field

from .. import seeds
from ..errors import InputError
from ..scenario.admissibility import TF_GRID, start_sequences, tf_grid, x0_domain
from ..scenario.context import ScenarioContext
from ..scenario.heuristics import heuristic_waypoints
from ..scenario.missions import SequenceSpec
from ..scenario.sampling import sample_scenario
from ..schemas import DEFAULT_CHIEF, SCENARIO_SCHEMA, Mission, Plan, Scenario, Waypoints
from ..seeds import stream_rng
from ..vocab import STATUSES
from .case import UNEXPECTED_ERRORS_KEY, CaseWaypointer, solve_case
from .config import ScpConfig, default_scp_settings
from .shards import ShardedReport, TableSpec, generate_shards, read_sharded

ROLLOUTS_SCHEMA: Final = "intentguide.reasoning-rollouts/1"
M_CANDIDATES = 4
DEFAULT_SHARD_SIZE = 50
CANDIDATE_SETS = ("grid", "random")
WAYPOINTER_NAMES = ("neural", "heuristic")
_MAX_DRAWS = 1000
"""Bound on candidate draws; every start domain has at least 29 distinct pairs."""


# --- config --------------------------------------------------------------------------
class RolloutsConfig(ScpConfig):
    """What the rollouts depend on: scenarios, seed, shard size, mission, the candidate
    set (grid with its N values per sequence, or M random), waypointer (and its weights'
    hash), all SCP settings. Workers and backend are not part of it."""

    model_config = ConfigDict(extra="forbid", frozen=True, populate_by_name=True)

    schema_: Literal["intentguide.reasoning-rollouts/1"] = Field(ROLLOUTS_SCHEMA,
                                                                 alias="schema")
    scenarios: int = Field(ge=1)
    seed: int = Field(ge=0)
    shard_size: int = Field(DEFAULT_SHARD_SIZE, ge=1)
    mission: Mission | None = None
    candidate_set: Literal["grid", "random"] = "random"
    candidates: int = Field(M_CANDIDATES, ge=1, description="M of the random set")
    tf_grid: int = Field(TF_GRID, ge=1, description="N values per sequence of the grid")
    waypointer: Literal["neural", "heuristic"] = "neural"
    waypointer_sha256: str | None = Field(None, description="hash of the neural "
                                          "waypointer's files (None for heuristic)")
    scp: dict[str, Any] = Field(default_factory=default_scp_settings)


# --- columns -------------------------------------------------------------------------
_F, _I, _S = pa.float64(), pa.int64(), pa.string()
ROLLOUT_FIELDS: tuple[tuple[str, pa.DataType], ...] = (
    ("index", _I), ("seed", _I), ("mission", _S), ("chief_mean_anomaly_deg", _F),
    ("r_koz_m", _F), ("beta", _F), ("dt_s", _F), ("x0_roe_m", pa.list_(_F)), ("domain", _S),
    ("cand_b_seq", pa.list_(pa.list_(_S))), ("cand_tf_s", pa.list_(_F)),
    ("cand_status", pa.list_(_S)), ("cand_iterations", pa.list_(_I)),
    ("cand_fuel_mps", pa.list_(_F)), ("cand_time_s", pa.list_(_F)),
    ("cand_observation", pa.list_(_F)), ("cand_observation_steps", pa.list_(_I)),
    ("cand_safety_margin_m", pa.list_(_F)), ("cand_diagnosis", pa.list_(_S)),
)
ROLLOUT_TIMING_FIELDS: tuple[tuple[str, pa.DataType], ...] = (("cand_wall_s", pa.list_(_F)),)
ROLLOUTS_SPEC = TableSpec(
    pa.schema([pa.field(n, t) for n, t in ROLLOUT_FIELDS + ROLLOUT_TIMING_FIELDS],
              metadata={"schema": ROLLOUTS_SCHEMA}),
    tuple(n for n, _ in ROLLOUT_FIELDS))
CANDIDATE_METRICS = ("fuel_mps", "time_s", "observation", "observation_steps",
                     "safety_margin_m")


# --- candidates and rollouts ---------------------------------------------------------
def candidate_rng(seed: int, index: int) -> np.random.Generator:
    return stream_rng(seed, index, seeds.CANDIDATES)


def sample_candidates(scenario: Scenario, rng: np.random.Generator, m: int = M_CANDIDATES
                      ) -> list[tuple[SequenceSpec, int]]:
    """m distinct (sequence, N steps) pairs, admissible from x0 (module docstring)."""
    ctx = ScenarioContext.of(scenario)
    dt = ctx.dt_s
    specs = start_sequences(scenario)[1]
    ranges = [tuple(round(v / dt) for v in ctx.tf_range_s(s)) for s in specs]
    if sum(hi - lo + 1 for lo, hi in ranges) < m:
        raise InputError("candidates", f"only {sum(hi - lo + 1 for lo, hi in ranges)} "
                         f"distinct candidates exist for this scenario, {m} asked")
    out: list[tuple[SequenceSpec, int]] = []
    seen: set[tuple[tuple[str, ...], int]] = set()
    for _ in range(_MAX_DRAWS):
        j = int(rng.integers(len(specs)))
        lo, hi = ranges[j]
        n = int(rng.integers(lo, hi + 1))
        if (specs[j].b_seq, n) not in seen:
            seen.add((specs[j].b_seq, n))
            out.append((specs[j], n))
            if len(out) == m:
                return out
    raise RuntimeError("candidate sampling did not find distinct pairs")  # unreachable


CandidateWaypointer = Callable[[Scenario, Plan, int], Waypoints]
"""waypoints(scenario, plan, k) of candidate k."""


def heuristic_candidate_waypointer(seed: int, index: int) -> CandidateWaypointer:
    def wp(scenario: Scenario, plan: Plan, k: int) -> Waypoints:
        rng = stream_rng(seed, index, seeds.CANDIDATE_WAYPOINTS, k)
        return heuristic_waypoints(scenario, plan, rng)
    return wp


def rollout_scenario(seed: int, index: int, config: RolloutsConfig,
                     waypointer: CandidateWaypointer) -> dict[str, Any]:
    """The row of scenario `index`: its fields and its M candidates with their outcomes
    (`data.case.solve_case`: a candidate whose waypointer or solve raises is recorded as
    `solver_error` with the exception in its diagnosis, as datagen does)."""
    row, _ = _rollout(seed, index, config, waypointer)
    return row


def _of_candidate(waypointer: CandidateWaypointer, k: int) -> CaseWaypointer:
    def wp(scenario: Scenario, plan: Plan) -> Waypoints:
        return waypointer(scenario, plan, k)
    return wp


def _rollout(seed: int, index: int, config: RolloutsConfig, waypointer: CandidateWaypointer
             ) -> tuple[dict[str, Any], int]:
    """(row, number of candidates that raised an unexpected exception)."""
    scenario = sample_scenario(seed, index, config.mission)
    dt = scenario.dt_s
    cands = (tf_grid(scenario, config.tf_grid) if config.candidate_set == "grid" else
             sample_candidates(scenario, candidate_rng(seed, index), config.candidates))
    settings = config.settings()
    cols: dict[str, list[Any]] = {k: [] for k in (
        "b_seq", "tf_s", "status", "iterations", *CANDIDATE_METRICS, "diagnosis", "wall_s")}
    unexpected = 0
    for k, (spec, n) in enumerate(cands):
        plan = Plan.model_validate({"schema": "intentguide.plan/1", "tf_s": n * dt,
                                    "b_seq": list(spec.b_seq), "source": "heuristic",
                                    "reasoning": f"candidate {k}"})
        cols["b_seq"].append(list(spec.b_seq))
        cols["tf_s"].append(float(n * dt))
        res = solve_case(scenario, plan, _of_candidate(waypointer, k), settings)
        unexpected += res.unexpected
        m = res.metrics or {}
        cols["status"].append(res.status)
        cols["iterations"].append(res.iterations)
        for c in CANDIDATE_METRICS:
            v = None if res.raised else m.get(c)
            cols[c].append(None if v is None else (int(v) if c == "observation_steps"
                                                   else float(v)))
        cols["diagnosis"].append(res.diagnosis)
        cols["wall_s"].append(res.wall_s)
    row = {"index": int(index), "seed": int(seed), "mission": scenario.mission,
           "chief_mean_anomaly_deg": float(scenario.chief.mean_anomaly_deg),
           "r_koz_m": float(scenario.r_koz_m), "beta": float(scenario.beta), "dt_s": dt,
           "x0_roe_m": [float(v) for v in scenario.x0_roe_m], "domain": x0_domain(scenario),
           **{f"cand_{k}": v for k, v in cols.items()}}
    return row, unexpected


NeuralWaypointerFactory = Callable[[], Any]
"""Picklable no-argument callable giving the neural waypointer (an object with
`.waypoints(scenario, plan)`), called in each worker; e.g.
`functools.partial(learning.waypoints.load_neural_waypointer, model_dir)`."""


def run_rollout_chunk(seed: int, indices: list[int], config_json: dict[str, Any],
                      neural: NeuralWaypointerFactory | None) -> list[dict[str, Any]]:
    """Task function of the backends (top level, picklable arguments)."""
    config = RolloutsConfig.model_validate(config_json)
    rows = []
    for i in indices:
        if config.waypointer == "heuristic" or neural is None:
            wp = heuristic_candidate_waypointer(seed, i)
        else:
            net = neural()

            def wp(scenario: Scenario, plan: Plan, k: int, net: Any = net) -> Waypoints:
                return net.waypoints(scenario, plan)
        row, unexpected = _rollout(seed, i, config, wp)
        rows.append({**row, UNEXPECTED_ERRORS_KEY: unexpected})
    return rows


def rollout_summary(table: pa.Table) -> dict[str, Any]:
    """Statistics of a shard: candidates by status, scenarios with no converged one."""
    status = table.column("cand_status").to_pylist()
    out: dict[str, Any] = {f"candidates_{s}": sum(r.count(s) for r in status)
                           for s in STATUSES}
    out["scenarios"] = table.num_rows
    out["scenarios_without_converged"] = sum("converged" not in r for r in status)
    return out


def generate_rollouts(out_dir: str | Path, config: RolloutsConfig, *,
                      neural_waypointer: NeuralWaypointerFactory | None = None,
                      backend: str = "local",
                      workers: int = 1, address: str | None = None, force: bool = False,
                      progress: Callable[[int, int], None] | None = None) -> ShardedReport:
    """Generate (or finish) the rollouts of `config` in out_dir (module docstring)."""
    if config.waypointer == "neural" and config.waypointer_sha256 is None:
        raise InputError("config.waypointer_sha256", "is required for the neural waypointer "
                         "(use `waypointer_sha256(model_dir)`)")
    if config.waypointer == "neural" and neural_waypointer is None:
        raise InputError("waypointer", "neural needs the learned waypointer (pass "
                         "`neural_waypointer`, e.g. learning.waypoints.load_neural_waypointer)")
    cfg = config.to_json()
    return generate_shards(
        out_dir, schema_name=ROLLOUTS_SCHEMA, config_json=cfg, count=config.scenarios,
        shard_size=config.shard_size, spec=ROLLOUTS_SPEC, task_fn=run_rollout_chunk,
        task_args=lambda idx: (config.seed, idx, cfg, neural_waypointer), summarize=rollout_summary,
        backend=backend, workers=workers, address=address, force=force, progress=progress,
        count_key="scenarios")


# --- reading back --------------------------------------------------------------------
def read_rollouts(out_dir: str | Path, field_name: str = "data_dir"
                  ) -> tuple[pa.Table, dict[str, Any]]:
    return read_sharded(out_dir, ROLLOUTS_SPEC, field_name)


def candidates_of(row: dict[str, Any]) -> list[dict[str, Any]]:
    """The M candidates of a rollout row as ranking dicts {b_seq, tf_s, status, metrics}."""
    out = []
    for k in range(len(row["cand_status"])):
        metrics = {c: row[f"cand_{c}"][k] for c in CANDIDATE_METRICS}
        ok = all(metrics[c] is not None for c in CANDIDATE_METRICS)
        out.append({"b_seq": list(row["cand_b_seq"][k]), "tf_s": row["cand_tf_s"][k],
                    "status": row["cand_status"][k], "metrics": metrics if ok else None})
    return out


def scenario_from_row(row: dict[str, Any], intent: Iterable[str] | None = None) -> Scenario:
    chief = dict(DEFAULT_CHIEF)
    chief["mean_anomaly_deg"] = row["chief_mean_anomaly_deg"]
    return Scenario.model_validate({
        "schema": SCENARIO_SCHEMA, "chief": chief, "x0_roe_m": list(row["x0_roe_m"]),
        "r_koz_m": row["r_koz_m"], "beta": row["beta"], "dt_s": row["dt_s"],
        "mission": row["mission"], "intent": list(intent) if intent is not None else None})
