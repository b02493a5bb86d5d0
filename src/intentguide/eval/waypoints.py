"""The paper's waypoint-generation table (Table wyp_gen_summary) and reward histogram.

`evaluate_waypoints(cases, seed, out, model_dirs)`: test case i of `seed` is
`sampling.sample_scenario(seed, i)` with the heuristic plan drawn from
SeedSequence([seed, i, seeds.EVAL_PLAN]); the same plan goes to every method. Waypoints come
from the heuristic (SeedSequence([seed, i, seeds.EVAL_HEURISTIC_WAYPOINTS])) and from each learned
model's deterministic mean prediction; each set is solved with `scp.api.solve`.

Per method: SCP success [%] (status converged over all cases); reward mean and std
(population std) over the converged cases, as in the paper; max waypoint error, the
distance [m] of the worst waypoint of a case to its target domain box, reported as the
percentage of cases at 0 m (<= ZERO_ERROR_M, float round-off), < 5 m and < 10 m.

The seed must differ from the seed of the models' training dataset (InputError
otherwise): sample i of a dataset is sample_scenario(dataset seed, i), so equal seeds
would test on training cases. Outputs in `out`: waypoints_eval.json, waypoints_eval.md
(the table in the paper's layout with the paper's numbers beside ours), per_case.parquet
(one row per case and method) and reward_hist.png (the supplement's reward histogram).
"""

from __future__ import annotations

import io
import math
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from datetime import UTC, datetime
from pathlib import Path
from typing import Any

import numpy as np

from .. import VERSION_STRING, seeds
from ..data.backends import make_backend
from ..data.case import UNEXPECTED_ERRORS_KEY, ErrorRateGuard, solve_case
from ..errors import InputError
from ..learning.waypoints import load_neural_waypointer, shipped_model_dir
from ..metrics import REWARD_LAMBDA
from ..scenario.admissibility import check_plan
from ..scenario.domains import distance_to_domain, domain_scale
from ..scenario.heuristics import heuristic_plan, heuristic_waypoints
from ..scenario.sampling import sample_scenario
from ..schemas import Plan, Scenario, Waypoints, write_bytes_atomic, write_json_atomic
from ..seeds import stream_rng

EVAL_SCHEMA = "intentguide.waypoints-eval/1"
DEFAULT_SEED = 777
ZERO_ERROR_M = 1e-9
"""A waypoint error at or below this counts as 0 m (float round-off)."""
ERROR_THRESHOLDS_M = (5.0, 10.0)
METHODS = ("unweighted", "weighted", "heuristic")
LEARNED = ("unweighted", "weighted")

PAPER_TABLE: dict[str, dict[str, float]] = {
    "unweighted": {"scp_success_pct": 90.8, "reward_mean": -2.99, "reward_std": 0.95,
                   "wp_error_0m_pct": 62.4, "wp_error_lt5m_pct": 83.8,
                   "wp_error_lt10m_pct": 89.4},
    "weighted": {"scp_success_pct": 90.6, "reward_mean": -2.91, "reward_std": 0.96,
                 "wp_error_0m_pct": 56.4, "wp_error_lt5m_pct": 81.6,
                 "wp_error_lt10m_pct": 98.8},
    "heuristic": {"scp_success_pct": 72.2, "reward_mean": -3.28, "reward_std": 1.14,
                  "wp_error_0m_pct": 100.0, "wp_error_lt5m_pct": 100.0,
                  "wp_error_lt10m_pct": 100.0},
}
"""The paper's Table wyp_gen_summary (500 test cases)."""

ProgressFn = Callable[[int, int], None]


def case_plan(seed: int, index: int) -> tuple[Scenario, Plan]:
    """Test case `index` of `seed`: the scenario and the heuristic plan all methods share."""
    scenario = sample_scenario(seed, index)
    rng = stream_rng(seed, index, seeds.EVAL_PLAN)
    return scenario, heuristic_plan(scenario, rng)


def max_waypoint_error_m(scenario: Scenario, plan: Plan, wps: Waypoints) -> float:
    """Largest distance [m] of a waypoint to the target domain the plan assigns it."""
    spec = check_plan(scenario, plan)
    scale = domain_scale(scenario.r_koz_m)
    return max(float(distance_to_domain(np.asarray(w.roe_m), spec.domains[k + 1], scale))
               for k, w in enumerate(wps.waypoints))


def _solve_row(scenario: Scenario, plan: Plan, wps: Waypoints) -> dict[str, Any]:
    res = solve_case(scenario, plan, lambda _s, _p: wps)
    m = res.metrics or {}
    return {"status": res.status, "iterations": res.iterations or 0,
            "reward": m.get("reward") if res.status == "converged" else None,
            "fuel_mps": m.get("fuel_mps"), "observation": m.get("observation"),
            "safety_margin_m": m.get("safety_margin_m"), "diagnosis": res.diagnosis,
            "wall_s": res.wall_s, UNEXPECTED_ERRORS_KEY: int(res.unexpected)}


def evaluate_case(seed: int, index: int, waypointers: dict[str, Any]) -> list[dict[str, Any]]:
    """Rows (one per method) of test case `index`; waypointers: learned name -> object with
    `.waypoints(scenario, plan)`."""
    scenario, plan = case_plan(seed, index)
    rng = stream_rng(seed, index, seeds.EVAL_HEURISTIC_WAYPOINTS)
    sets = {name: w.waypoints(scenario, plan) for name, w in waypointers.items()}
    sets["heuristic"] = heuristic_waypoints(scenario, plan, rng)
    rows = []
    for method, wps in sets.items():
        row = {"case": index, "method": method, "mission": scenario.mission,
               "b_seq": ",".join(plan.b_seq), "n_steps": round(plan.tf_s / scenario.dt_s),
               "r_koz_m": scenario.r_koz_m, "beta": scenario.beta,
               "max_wp_error_m": max_waypoint_error_m(scenario, plan, wps),
               "wp_steps": ",".join(str(w.steps) for w in wps.waypoints)}
        row.update(_solve_row(scenario, plan, wps))
        rows.append(row)
    return rows


# --- running ---------------------------------------------------------------------------
def run_chunk(seed: int, indices: list[int], model_dirs: dict[str, str]
              ) -> list[dict[str, Any]]:
    """Task function of the backends (top level, picklable): the rows of `indices`; each
    process loads the models once (`learning.waypoints.load_neural_waypointer`)."""
    wpts = {name: load_neural_waypointer(str(d)) for name, d in model_dirs.items()}
    return [r for i in indices for r in evaluate_case(seed, i, wpts)]


def run_cases(seed: int, indices: Sequence[int], model_dirs: dict[str, str], workers: int = 1,
              progress: ProgressFn | None = None, chunk: int = 5) -> list[dict[str, Any]]:
    """Rows of every case in `indices`, in case order, on the local backend (`data.backends`:
    W > 1 spawned single-threaded processes, with its Ctrl-C and orphan handling)."""
    total, done = len(indices), 0
    rows: list[dict[str, Any]] = []
    if progress:
        progress(0, total)
    parts = [list(indices[a:a + chunk]) for a in range(0, total, chunk)]
    with make_backend("local", workers) as be:
        for got in be.run(run_chunk, [(seed, part, model_dirs) for part in parts]):
            rows += got
            done += len({r["case"] for r in got})
            if progress:
                progress(done, total)
    return _ordered(rows)


def _ordered(rows: list[dict[str, Any]]) -> list[dict[str, Any]]:
    """Rows in (case, method) order, checked by the error-rate guard (`data.case`)."""
    ErrorRateGuard("waypoint evaluation").add(rows)
    return sorted(rows, key=lambda r: (r["case"], METHODS.index(r["method"])))


# --- statistics ----------------------------------------------------------------------
def summarize(rows: Sequence[dict[str, Any]], method: str) -> dict[str, Any]:
    """The table's numbers of one method (module docstring)."""
    mine = [r for r in rows if r["method"] == method]
    n = len(mine)
    conv = [r for r in mine if r["status"] == "converged"]
    rew = np.array([r["reward"] for r in conv if r["reward"] is not None], float)
    err = np.array([r["max_wp_error_m"] for r in mine], float)
    status: dict[str, int] = {}
    for r in mine:
        status[r["status"]] = status.get(r["status"], 0) + 1

    def pct(k: int) -> float:
        return 100.0 * k / n if n else math.nan

    return {"cases": n, "converged": len(conv), "scp_success_pct": pct(len(conv)),
            "reward_mean": float(rew.mean()) if rew.size else None,
            "reward_std": float(rew.std()) if rew.size else None,
            "reward_count": int(rew.size),
            "wp_error_0m_pct": pct(int((err <= ZERO_ERROR_M).sum())),
            "wp_error_lt5m_pct": pct(int((err < ERROR_THRESHOLDS_M[0]).sum())),
            "wp_error_lt10m_pct": pct(int((err < ERROR_THRESHOLDS_M[1]).sum())),
            "wp_error_max_m": float(err.max()) if err.size else None,
            "status": status}


def add_common_rewards(rows: Sequence[dict[str, Any]], summary: dict[str, dict[str, Any]]
                       ) -> None:
    """Add `reward_mean_common` / `reward_std_common` / `common_cases` to each method's
    summary: the reward over the cases that every method solved (a paired comparison; the
    table's reward is over each method's own converged cases, as in the paper)."""
    by_case: dict[int, dict[str, Any]] = {}
    for r in rows:
        by_case.setdefault(r["case"], {})[r["method"]] = r
    common = [c for c, d in by_case.items() if set(d) >= set(summary)
              and all(d[m]["status"] == "converged" and d[m]["reward"] is not None
                      for m in summary)]
    for m, s in summary.items():
        v = np.array([by_case[c][m]["reward"] for c in common], float)
        s["common_cases"] = len(common)
        s["reward_mean_common"] = float(v.mean()) if v.size else None
        s["reward_std_common"] = float(v.std()) if v.size else None


def _f(v: float | None, fmt: str) -> str:
    return "-" if v is None or (isinstance(v, float) and math.isnan(v)) else format(v, fmt)


def markdown_table(summary: dict[str, dict[str, Any]], meta: dict[str, Any]) -> str:
    """The paper's layout, each method's column beside the paper's value."""
    methods = [m for m in METHODS if m in summary]
    head = "| | " + " | ".join(f"{m} (ours) | {m} (paper)" for m in methods) + " |"
    sep = "|---|" + "---:|---:|" * len(methods)
    lines = [head, sep]

    def row(label: str, ours: list[str], paper: list[str]) -> None:
        cells = [f"{o} | {p}" for o, p in zip(ours, paper, strict=True)]
        lines.append(f"| {label} | " + " | ".join(cells) + " |")

    ss = [summary[m] for m in methods]
    pp = [PAPER_TABLE[m] for m in methods]
    row("SCP success [%]", [_f(s["scp_success_pct"], ".1f") for s in ss],
        [f"{p['scp_success_pct']:.1f}" for p in pp])
    row("Reward mean / std.",
        [f"{_f(s['reward_mean'], '.2f')} ± {_f(s['reward_std'], '.2f')}" for s in ss],
        [f"{p['reward_mean']:.2f} ± {p['reward_std']:.2f}" for p in pp])
    if all("reward_mean_common" in s for s in ss):
        row("Reward, cases all methods solve",
            [f"{_f(s['reward_mean_common'], '.2f')} ± {_f(s['reward_std_common'], '.2f')}"
             for s in ss], ["-"] * len(ss))
    for key, label in (("wp_error_0m_pct", "max. waypoint error 0 m [%]"),
                       ("wp_error_lt5m_pct", "max. waypoint error < 5 m [%]"),
                       ("wp_error_lt10m_pct", "max. waypoint error < 10 m [%]")):
        row(label, [_f(s[key], ".1f") for s in ss], [f"{p[key]:.1f}" for p in pp])
    notes = [
        "",
        f"{meta['cases']} test cases, seed {meta['seed']} (scenario.sampling), the same "
        "heuristic plan for every method; deterministic mean predictions.",
        "Reward statistics over each method's converged cases (population std), as in the "
        "paper; the row below them is over the cases every method solved "
        f"({next(iter(summary.values())).get('common_cases', '-')} cases). Our reward is "
        f"R = -{meta['reward_lambda']:g} fuel_mps + R_o (metrics.REWARD_LAMBDA); the paper "
        "does not state its lambda, so only the ordering of rewards compares, not their "
        "values.",
        "Max. waypoint error: distance of a case's worst waypoint to its target domain box; "
        f"0 m means <= {ZERO_ERROR_M:g} m.",
    ]
    if meta.get("command"):
        notes.append(f"Command: `{meta['command']}`")
    return "\n".join(lines + notes) + "\n"


def reward_histogram(rows: Sequence[dict[str, Any]], path: Path) -> None:
    """Overlaid histograms of the converged cases' rewards per method (supplement figure)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    data = {m: np.array([r["reward"] for r in rows if r["method"] == m
                         and r["status"] == "converged" and r["reward"] is not None], float)
            for m in METHODS}
    data = {m: v for m, v in data.items() if v.size}
    fig, ax = plt.subplots(figsize=(7.0, 4.0))
    if data:
        allv = np.concatenate(list(data.values()))
        bins: Any = np.linspace(allv.min(), allv.max(), 41) if np.ptp(allv) > 0 else 10
        for m, v in data.items():
            ax.hist(v, bins=bins, alpha=0.45, label=f"{m} (n={v.size}, mean {v.mean():.2f})")
        ax.legend()
    ax.set_xlabel("reward R(y; X)")
    ax.set_ylabel("test cases")
    ax.set_title("Reward of converged test cases by waypoint generator")
    fig.tight_layout()
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=120)
    plt.close(fig)
    write_bytes_atomic(path, buf.getvalue())


# --- the job -------------------------------------------------------------------------
@dataclass
class WaypointsEvalReport:
    out_dir: Path
    summary: dict[str, dict[str, Any]]
    rows: list[dict[str, Any]]
    result: dict[str, Any]


def default_model_dirs() -> dict[str, str]:
    return {m: str(shipped_model_dir(f"waypointer-{m}")) for m in LEARNED}


def _model_info(model_dirs: dict[str, str], seed: int) -> dict[str, Any]:
    """Model identities for the report; InputError if a model's dataset seed equals seed."""
    from ..learning.waypoints.artefacts import load_model  # lazy: torch

    info = {}
    for name, d in model_dirs.items():
        lm = load_model(d)
        ds = lm.card.get("dataset") or {}
        ds_seed = (ds.get("config") or {}).get("seed")
        for part in ds.get("parts") or [ds]:
            p_seed = (part.get("config") or {}).get("seed")
            if p_seed is not None and int(p_seed) == int(seed):
                raise InputError("seed", f"{seed} is the seed of one of {name}'s training "
                                 "datasets; test cases must be independent, use another seed")
        info[name] = {"dir": str(d), "variant": lm.config.train.variant,
                      "dataset_manifest_sha256": ds.get("manifest_sha256"),
                      "dataset_seed": ds_seed, "dataset_rows": ds.get("rows"),
                      "val_loss": (lm.card.get("metrics") or {}).get("val_loss")}
    return info


def evaluate_waypoints(cases: int = 500, seed: int = DEFAULT_SEED,
                       out: str | Path = "out/eval-waypoints",
                       model_dirs: dict[str, str] | None = None, workers: int = 1,
                       progress: ProgressFn | None = None, command: str | None = None
                       ) -> WaypointsEvalReport:
    """Run the evaluation and write its four outputs (module docstring)."""
    for name, v, lo in (("cases", cases, 1), ("seed", seed, 0), ("workers", workers, 1)):
        if isinstance(v, bool) or not isinstance(v, int) or v < lo:
            raise InputError(name, f"must be an integer >= {lo} (got {v!r})")
    dirs = default_model_dirs() if model_dirs is None else dict(model_dirs)
    unknown = sorted(set(dirs) - set(LEARNED))
    if unknown:
        raise InputError("model_dirs", f"unknown method(s) {', '.join(unknown)} (expected "
                         f"{', '.join(LEARNED)})")
    models = _model_info(dirs, seed)
    out_dir = Path(out)
    if out_dir.exists() and not out_dir.is_dir():
        raise InputError("out_dir", f"{str(out_dir)!r} is a file, expected a directory")
    t0 = time.perf_counter()
    rows = run_cases(seed, list(range(cases)), dirs, workers, progress)
    wall = time.perf_counter() - t0
    summary = {m: summarize(rows, m) for m in METHODS if any(r["method"] == m for r in rows)}
    add_common_rewards(rows, summary)
    meta = {"cases": cases, "seed": seed, "reward_lambda": REWARD_LAMBDA, "command": command}
    result = {"schema": EVAL_SCHEMA, **meta, "models": models, "methods": summary,
              "paper": PAPER_TABLE, "zero_error_m": ZERO_ERROR_M, "workers": workers,
              "wall_s": round(wall, 3), "version": VERSION_STRING,
              "created": datetime.now(UTC).strftime("%Y-%m-%dT%H:%M:%SZ")}
    out_dir.mkdir(parents=True, exist_ok=True)
    _write_parquet(out_dir / "per_case.parquet", rows)
    reward_histogram(rows, out_dir / "reward_hist.png")
    write_bytes_atomic(out_dir / "waypoints_eval.md",
                       ("# Waypoint generation (paper Table wyp_gen_summary)\n\n"
                        + markdown_table(summary, meta)).encode())
    write_json_atomic(out_dir / "waypoints_eval.json", result)
    return WaypointsEvalReport(out_dir, summary, rows, result)


def _write_parquet(path: Path, rows: list[dict[str, Any]]) -> None:
    import pyarrow as pa
    import pyarrow.parquet as pq

    buf = io.BytesIO()
    pq.write_table(pa.Table.from_pylist(rows), buf, compression="zstd")
    write_bytes_atomic(path, buf.getvalue())
