"""End-to-end evaluation: the paper's four pipelines (Table "rages_e2e", K = 1), the
decision stage's searches, an exhaustive ceiling and two reference rows, each in two
readings of a win.

Per test input i of seed S: the scenario `sample_scenario(S, i)` with its intent; the
reference pool P of M = 4 distinct admissible candidates (b_seq, t_f) from x0's domain
(`data.reasoning.sample_candidates` with the rng of stream 3 of (S, i)).

Each row chooses ONE plan from its selection set; the selection is the decision stage's
(`decision.stage.decide` / `decision.select.strict_best`), with the paper's R_o
(the "paper" observation reading, the formula the wins are counted with; the decision's
operator choice is recorded beside it, `operator_differs`):
- heuristic/{heuristic,neural}, neural/{heuristic,neural} (the paper's pipelines, K = 1):
  the reasoner's single plan (`reasoner.plan`) through that waypointer;
- neural+search/neural: the neural reasoner's top K = SEARCH_K (as shipped, `plan
  --search` default) admissible answers by log-likelihood, each solved, strict best;
- heuristic+search/neural: K = SEARCH_K distinct random admissible plans of the
  heuristic reasoner (its rank 0 is the heuristic/neural plan), strict best: the same
  search without the model, so the difference isolates the reasoner's value;
- exhaustive/neural: every admissible sequence x GRID_TF_VALUES t_f values spread evenly
  over that sequence's N range (`grid_answers`), plus P; strict best: the ceiling of any
  selection that ranks by the intent (not the full dt grid, median 80 answers, which
  would cost about 7x the solves of this table);
- oracle/neural: the strict best of P (the ceiling of a selection restricted to P);
- random/neural: a uniformly random member of P (stream 5 of (S, i)): the floor.

Comparison set (what wins are counted against), the same for every row so rows compare:
the first three members of P that differ from the row's chosen (b_seq, N), solved through
the row's waypointer and the same SCP, as in the paper (for a chosen plan inside P: the
other three). Every (waypointer, b_seq, N) of a case is solved once (`_CaseCache`) and
shared by all rows; the solve is intent-free.

Readings (interfaces.md, "Metrics"): a plan wins metric m when it is converged and beats
every converged member of its comparison set on m (non-converged members count as
beaten),
- strict (primary, the paper's "outperform"): by any amount (`wins_strict`);
- tolerance ("wins by a meaningful margin"): by more than `metrics.ranking.TOLERANCES`
  (`metrics.ranking.wins_metric`).
The rows' choices are the same in both readings; only the counting differs.

Metrics per row:
- feasibility: the decision is an admissible sequence (`scenario.admissibility.check_plan`);
- SCP success: the chosen trajectory converged;
- intent-reasoning match k/2: how many of the intent's top two metrics are among the (up
  to two) metrics named by the reason (`learning.reasoning.style.extract_metrics`, the
  paper's keyword lists, order of appearance); the search rows' reason is the decision
  stage's checked reason; rows without a reason (exhaustive, oracle, random) match 0/2;
- reason-trajectory dual / single win: on the metrics the reason names, the chosen
  trajectory wins both / exactly one ("n/a" for a reason naming no metric);
- intent-trajectory dual / single win: the same on the intent's top two metrics;
  top-metric win = dual + single (at least one of the two), top-1 win = the first.
Rates carry 95 % Wilson intervals. Rows are written in resumable shards (`data.shards`),
then aggregated into Markdown, JSON, a per-case Parquet file (with P's neural-waypointer
outcomes, so the wins can be recomputed) and a figure.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import replace
from functools import lru_cache
from pathlib import Path
from typing import Any

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq

from .. import VERSION_STRING, seeds
from ..data.case import UNEXPECTED_ERRORS_KEY, CaseResult, solve_case
from ..data.reasoning import candidate_rng, sample_candidates
from ..data.shards import TableSpec, generate_shards, read_sharded
from ..decision.evaluate import DecisionEngine
from ..decision.select import oriented, scored, strict_best
from ..decision.stage import decide
from ..errors import InputError
from ..learning.reasoning import NeuralReasoner
from ..learning.reasoning.model import reasoner_sha256
from ..learning.reasoning.style import extract_metrics
from ..learning.waypoints import NeuralWaypointer, waypointer_sha256
from ..limits import DEFAULT_SEARCH
from ..metrics.ranking import TOLERANCES, converged, wins_metric
from ..pipeline.stages import HeuristicReasoner, HeuristicWaypointer, make_reasoner, make_waypointer
from ..scenario.admissibility import check_plan, tf_grid
from ..scenario.sampling import sample_scenario
from ..schemas import (
    PLAN_SCHEMA,
    Plan,
    Scenario,
    json_safe,
    write_bytes_atomic,
    write_json_atomic,
)
from ..scp.solver import PAPER_SETTINGS, SCPSettings
from ..seeds import stream_rng

SCHEMA = "intentguide.e2e-eval/2"
REASONERS = ("heuristic", "neural")
WAYPOINTERS = ("heuristic", "neural")
PIPELINES = tuple(f"{r}/{w}" for r in REASONERS for w in WAYPOINTERS)
SEARCHES = ("neural+search/neural", "heuristic+search/neural")
REFERENCES = ("exhaustive/neural", "oracle/neural", "random/neural")
ROWS = PIPELINES + SEARCHES + REFERENCES
READINGS = ("strict", "tolerance")
SEARCH_K = DEFAULT_SEARCH
"""K of the search rows: the shipped `plan --search` default (`limits.DEFAULT_SEARCH`)."""
GRID_TF_VALUES = 6
"""t_f values per sequence of the exhaustive grid (module docstring)."""
PAPER = {  # paper Table rages_e2e: heur/heur, heur/neural, neural/heur, neural/neural
    "feasibility": (None, None, 100.0, 100.0), "scp_success": (75.2, 91.6, 65.2, 90.2),
    "match_2": (None, None, 52.4, 52.4), "match_1": (None, None, 47.6, 47.6),
    "match_0": (None, None, 0.0, 0.0), "rt_dual": (5.0, 12.4, 3.8, 20.4),
    "rt_single": (38.6, 41.4, 25.4, 45.6), "it_dual": (7.4, 13.0, 3.6, 18.0),
    "it_single": (35.6, 42.2, 24.4, 44.0), "it_top": (43.0, 55.2, 28.0, 62.0),
    "it_top1": (None, None, None, None)}
"""it_top = it_dual + it_single of the paper's cells (the paper gives no top-1 rate)."""

_WIN_FIELDS = ("rt_top1", "rt_top2", "it_top1", "it_top2")
_FIELDS: tuple[tuple[str, pa.DataType], ...] = (
    ("b_seq", pa.list_(pa.string())), ("tf_s", pa.float64()), ("feasible", pa.bool_()),
    ("status", pa.string()), ("fuel_mps", pa.float64()), ("time_s", pa.float64()),
    ("observation", pa.float64()), ("observation_steps", pa.int64()),
    ("safety_margin_m", pa.float64()),
    ("reason", pa.string()), ("named", pa.list_(pa.string())), ("match", pa.int64()),
    ("evaluated", pa.int64()), ("operator_differs", pa.bool_()),
    *[(n, pa.bool_()) for n in _WIN_FIELDS], *[(f"{n}_tol", pa.bool_()) for n in _WIN_FIELDS])
_POOL_FIELDS: tuple[tuple[str, pa.DataType], ...] = (
    ("pool_b_seq", pa.list_(pa.list_(pa.string()))), ("pool_tf_s", pa.list_(pa.float64())),
    ("pool_status", pa.list_(pa.string())), ("pool_fuel_mps", pa.list_(pa.float64())),
    ("pool_time_s", pa.list_(pa.float64())), ("pool_observation", pa.list_(pa.float64())),
    ("pool_safety_margin_m", pa.list_(pa.float64())))
"""P's outcomes through the neural waypointer, in pool order."""


def _col(row: str, name: str) -> str:
    return f"{row.replace('/', '_')}__{name}"


SPEC = TableSpec(
    schema=pa.schema([("index", pa.int64()), ("mission", pa.string()),
                      ("intent", pa.list_(pa.string())), *_POOL_FIELDS]
                     + [(_col(r, n), t) for r in ROWS for n, t in _FIELDS]),
    deterministic=("index", "mission", "intent", *[n for n, _ in _POOL_FIELDS],
                   *[_col(r, n) for r in ROWS for n, _ in _FIELDS]))


# --- stages ----------------------------------------------------------------------------
@lru_cache(maxsize=4)
def _neural(kind: str, model_dir: str | None) -> Any:
    if model_dir is None:
        return (make_reasoner if kind == "reasoner" else make_waypointer)("neural", 0)
    if kind == "reasoner":
        return NeuralReasoner(model_dir)
    return NeuralWaypointer(model_dir)


def _stage(kind: str, name: str, seed: int, index: int, model_dirs: dict[str, str | None]
           ) -> Any:
    if name == "neural":
        return _neural(kind, model_dirs.get(kind))
    stage_seed = int(seed) * seeds.E2E_STAGE_SEED_STRIDE + int(index)
    return (HeuristicReasoner if kind == "reasoner" else HeuristicWaypointer)(stage_seed)


Key = tuple[tuple[str, ...], int]
"""(b_seq, N steps) of a candidate."""


class _CaseCache:
    """A `decision.evaluate.CaseEvaluator` over the one case runner (`data.case.solve_case`)
    for one scenario and waypointer: each (b_seq, N) is solved once, whatever the intent
    or the row that asks (a waypointer that cannot serve the plan is a failed solve)."""

    def __init__(self, waypointer: Any, dt_s: float, settings: SCPSettings | None = None
                 ) -> None:
        self.waypointer, self.dt_s, self.settings = waypointer, dt_s, settings
        self.solved: dict[Key, dict[str, Any]] = {}
        self.outcomes: dict[Key, CaseResult] = {}

    def key(self, plan: Plan) -> Key:
        return tuple(plan.b_seq), int(round(plan.tf_s / self.dt_s))

    def __call__(self, scenario: Scenario, plan: Plan) -> CaseResult:
        k = self.key(plan)
        if k not in self.solved:
            res = solve_case(scenario, plan, self.waypointer.waypoints, self.settings)
            self.outcomes[k] = res
            self.solved[k] = {"status": res.status, "metrics": json_safe(res.metrics),
                              "solver": {"diagnosis": res.diagnosis,
                                         "max_violation": res.max_violation},
                              "unexpected": res.unexpected}
        return self.outcomes[k]

    def get(self, scenario: Scenario, key: Key) -> dict[str, Any]:
        plan = _plan(key[0], key[1], self.dt_s, "")
        self(scenario, plan)
        return self.solved[self.key(plan)]


def grid_answers(scenario: Scenario, per_sequence: int = GRID_TF_VALUES) -> list[Key]:
    """The exhaustive row's grid: every admissible sequence x `per_sequence` N values
    spread evenly (rounded, distinct) over the sequence's admissible N range
    (`scenario.admissibility.tf_grid`, the grid of the reasoning labels)."""
    return [(tuple(spec.b_seq), n) for spec, n in tf_grid(scenario, per_sequence)]


def _metric_fields(res: dict[str, Any]) -> dict[str, Any]:
    m = res.get("metrics") or {}
    return {"status": res["status"], "fuel_mps": m.get("fuel_mps"), "time_s": m.get("time_s"),
            "observation": m.get("observation"),
            "observation_steps": m.get("observation_steps"),
            "safety_margin_m": m.get("safety_margin_m")}


def match_count(named: Sequence[str], intent: Sequence[str]) -> int:
    """How many of the intent's top two metrics the reason names (0, 1 or 2)."""
    return len(set(named[:2]) & set(intent[:2]))


def wins_strict(chosen: Any, alternatives: Sequence[Any], metric: str) -> bool:
    """The strict reading: chosen is converged and strictly better than every converged
    alternative on `metric` (paper's R_o, `decision.select.oriented`)."""
    if not converged(chosen):
        return False
    v = oriented(chosen["metrics"], metric, "paper")
    return all(v > oriented(a["metrics"], metric, "paper") for a in alternatives
               if converged(a))


WIN_RULES = {"strict": wins_strict, "tolerance": wins_metric}
"""reading -> win(chosen, alternatives, metric)."""


def reason_wins(chosen: dict[str, Any], alts: Sequence[dict[str, Any]], named: Sequence[str],
                reading: str = "strict") -> tuple[bool | None, bool | None]:
    """Wins on the first and second metric the reason names (None where it names none)."""
    win = WIN_RULES[reading]
    out: list[bool | None] = [None, None]
    for k, m in enumerate(named[:2]):
        out[k] = win(chosen, alts, m)
    return out[0], out[1]


def intent_wins(chosen: dict[str, Any] | None, alts: Sequence[dict[str, Any]],
                intent: Sequence[str], reading: str = "strict") -> tuple[bool, bool]:
    """Wins on the intent's first and second metric."""
    if chosen is None:
        return False, False
    win = WIN_RULES[reading]
    return win(chosen, alts, intent[0]), win(chosen, alts, intent[1])


def comparison_set(pool: Sequence[Key], chosen: Key) -> list[Key]:
    """The first three members of the reference pool that differ from the chosen plan."""
    return [c for c in pool if c != chosen][:3]


def _plan(b_seq: Sequence[str], n: int, dt: float, reason: str) -> Plan:
    return Plan.model_validate({"schema": PLAN_SCHEMA, "reasoning": reason, "tf_s": n * dt,
                                "b_seq": list(b_seq), "source": "heuristic"})


def settings_for(regions: str) -> SCPSettings:
    """The SCP settings of an evaluation: the paper's problem, with the waypoint stages'
    waypoints pinned ("none", the paper's) or free to move inside their domain boxes
    ("learned"; the same safety row, so only the waypoints differ)."""
    if regions not in ("none", "learned"):
        raise InputError("waypoint_regions", f"{regions!r} is not one of none, learned")
    return replace(PAPER_SETTINGS, waypoint_regions=regions)


def evaluate_case(seed: int, index: int, model_dirs: dict[str, str | None],
                  regions: str = "none") -> dict[str, Any]:
    """The row of test input `index` (module docstring)."""
    return _evaluate_case(seed, index, model_dirs, regions)[0]


def _evaluate_case(seed: int, index: int, model_dirs: dict[str, str | None],
                   regions: str = "none") -> tuple[dict[str, Any], int]:
    """(row, number of solves that raised an unexpected exception)."""
    settings = settings_for(regions)
    sc = sample_scenario(seed, index)
    intent = list(sc.intent or [])
    dt = sc.dt_s
    pool: list[Key] = [(tuple(spec.b_seq), n) for spec, n in
                       sample_candidates(sc, candidate_rng(seed, index))]
    row: dict[str, Any] = {"index": index, "mission": sc.mission, "intent": intent}
    caches = {w: _CaseCache(_stage("waypointer", w, seed, index, model_dirs), dt, settings)
              for w in WAYPOINTERS}
    neural = caches["neural"]

    def fill(name: str, w: str, key: Key, feasible: bool, reason: str, evaluated: int,
             operator_differs: bool = False) -> None:
        cache = caches[w]
        chosen = cache.get(sc, key) if feasible else None
        alts = [cache.get(sc, c) for c in comparison_set(pool, key)]
        named = extract_metrics(reason)
        vals: dict[str, Any] = {
            "b_seq": list(key[0]), "tf_s": key[1] * dt, "feasible": feasible,
            "reason": reason, "named": named, "match": match_count(named, intent),
            "evaluated": evaluated, "operator_differs": operator_differs,
            **_metric_fields(chosen or {"status": "infeasible_plan", "metrics": None})}
        for reading, sfx in (("strict", ""), ("tolerance", "_tol")):
            rt = reason_wins(chosen, alts, named, reading) if chosen else (None, None)
            it = intent_wins(chosen, alts, intent, reading)
            vals.update({f"rt_top1{sfx}": rt[0], f"rt_top2{sfx}": rt[1],
                         f"it_top1{sfx}": it[0], f"it_top2{sfx}": it[1]})
        for k, v in vals.items():
            row[_col(name, k)] = v

    # the paper's pipelines, K = 1
    for r in REASONERS:
        plan = _stage("reasoner", r, seed, index, model_dirs).plan(sc, intent)
        key = neural.key(plan)
        try:
            check_plan(sc, plan)
            feasible = True
        except InputError:
            feasible = False
        for w in WAYPOINTERS:
            fill(f"{r}/{w}", w, key, feasible, plan.reasoning, 1)
    # the searches: the decision stage on the shared neural-waypointer cache
    engine = DecisionEngine(neural, workers=1)
    for name, r in zip(SEARCHES, ("neural", "heuristic"), strict=True):
        d = decide(sc, intent, _stage("reasoner", r, seed, index, model_dirs), engine,
                   SEARCH_K)
        k = d.chosen_paper if d.chosen_paper is not None else d.attempt
        fill(name, "neural", neural.key(d.candidates[k].plan), True, d.reason,
             len(d.candidates), d.chosen is not None and d.chosen != d.chosen_paper)
    # the references, selected by the decision stage's strict_best
    grid = grid_answers(sc)
    grid += [c for c in pool if c not in grid]
    for name, cands in (("exhaustive/neural", grid), ("oracle/neural", pool)):
        res = [neural.get(sc, c) for c in cands]
        best = strict_best(scored(res), intent, "paper")
        op = strict_best(scored(res), intent, "operator")
        fill(name, "neural", cands[0 if best is None else best], True, "", len(cands),
             op is not None and op != best)
    pick = int(stream_rng(seed, index, seeds.E2E_RANDOM_PICK).integers(len(pool)))
    fill("random/neural", "neural", pool[pick], True, "", 1)
    pres = [neural.get(sc, c) for c in pool]
    row.update({"pool_b_seq": [list(c[0]) for c in pool],
                "pool_tf_s": [c[1] * dt for c in pool],
                **{f"pool_{k}": [_metric_fields(r)[k] for r in pres]
                   for k in ("status", "fuel_mps", "time_s", "observation",
                             "safety_margin_m")}})
    unexpected = sum(bool(v.get("unexpected")) for c in caches.values()
                     for v in c.solved.values())
    return row, unexpected


def run_cases(seed: int, indices: list[int], model_dirs: dict[str, str | None],
              regions: str = "none") -> list[dict[str, Any]]:
    rows = []
    for i in indices:
        row, unexpected = _evaluate_case(seed, i, model_dirs, regions)
        rows.append({**row, UNEXPECTED_ERRORS_KEY: unexpected})
    return rows


# --- aggregation -------------------------------------------------------------------------
def wilson(k: int, n: int, z: float = 1.96) -> tuple[float, float]:
    """95 % Wilson score interval of k successes in n trials (percent)."""
    if n == 0:
        return (math.nan, math.nan)
    p = k / n
    d = 1 + z * z / n
    c = (p + z * z / (2 * n)) / d
    h = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / d
    return (100 * (c - h), 100 * (c + h))


def _rate(flags: Sequence[bool]) -> dict[str, Any]:
    n, k = len(flags), int(sum(bool(f) for f in flags))
    lo, hi = wilson(k, n)
    return {"pct": 100 * k / n if n else math.nan, "k": k, "n": n, "ci95": [lo, hi]}


def _reason_flags(top1: bool, top2: bool | None) -> tuple[bool, bool]:
    """(dual, single) reason-trajectory win; a reason naming one metric can only have a
    single win."""
    if top2 is None:
        return False, bool(top1)
    return bool(top1 and top2), bool(top1) != bool(top2)


def summarize(table: pa.Table, reading: str = "strict") -> dict[str, Any]:
    """Rates per row of ROWS in one reading, computed from the per-case table only."""
    if reading not in READINGS:
        raise InputError("reading", f"expected one of {', '.join(READINGS)}")
    sfx = "" if reading == "strict" else "_tol"
    d = table.to_pydict()
    out: dict[str, Any] = {}
    for r in ROWS:
        g = {n: d[_col(r, n)] for n, _ in _FIELDS}
        t1, t2 = g[f"it_top1{sfx}"], g[f"it_top2{sfx}"]
        n = len(g["status"])
        rt_cases = [i for i in range(n) if g[f"rt_top1{sfx}"][i] is not None]
        rt = [_reason_flags(g[f"rt_top1{sfx}"][i], g[f"rt_top2{sfx}"][i]) for i in rt_cases]
        out[r] = {
            "cases": n,
            "evaluated_median": float(np.median(g["evaluated"])) if n else math.nan,
            "operator_differs": int(sum(bool(v) for v in g["operator_differs"])),
            "feasibility": _rate(g["feasible"]),
            "scp_success": _rate([s == "converged" for s in g["status"]]),
            "match_2": _rate([m == 2 for m in g["match"]]),
            "match_1": _rate([m == 1 for m in g["match"]]),
            "match_0": _rate([m == 0 for m in g["match"]]),
            "rt_dual": _rate([d for d, _ in rt]) if rt else None,
            "rt_single": _rate([x for _, x in rt]) if rt else None,
            "it_dual": _rate([a and b for a, b in zip(t1, t2, strict=True)]),
            "it_single": _rate([a != b for a, b in zip(t1, t2, strict=True)]),
            "it_top": _rate([a or b for a, b in zip(t1, t2, strict=True)]),
            "it_top1": _rate(t1),
        }
    return out


LABELS = (("feasibility", "feasible"), ("scp_success", "SCP success"),
          ("match_2", "match 2/2"), ("match_1", "match 1/2"), ("match_0", "match 0/2"),
          ("rt_dual", "reason-traj dual"), ("rt_single", "reason-traj single"),
          ("it_dual", "intent-traj dual"), ("it_single", "intent-traj single"),
          ("it_top", "top-metric (dual + single)"), ("it_top1", "top-1"))
"""(key, column header) of the strict table; the tolerance table shows the win columns."""
WIN_KEYS = ("rt_dual", "rt_single", "it_dual", "it_single", "it_top", "it_top1")
PAPER_NAMES = dict(zip(PIPELINES, ("H/H", "H/N", "N/H", "N/N"), strict=True))


def _fmt(v: dict[str, Any] | None, ci: bool = True) -> str:
    if v is None or not v["n"]:
        return "n/a"
    s = f"{v['pct']:.1f}"
    return s + (f" [{v['ci95'][0]:.1f}, {v['ci95'][1]:.1f}]" if ci else "")


def _table(summary: dict[str, Any], keys: Sequence[str], paper: bool) -> list[str]:
    label = dict(LABELS)
    lines = ["| row (reasoning/waypoints) | evaluated | " + " | ".join(label[k] for k in keys)
             + " |", "|---|---|" + "---|" * len(keys)]
    for r in ROWS:
        s = summary[r]
        lines.append(f"| {r} | {s['evaluated_median']:g} | "
                     + " | ".join(_fmt(s[k]) for k in keys) + " |")
    if paper:
        for j, r in enumerate(PIPELINES):
            cells = ["--" if PAPER[k][j] is None else f"{PAPER[k][j]:.1f}" for k in keys]
            lines.append(f"| paper {PAPER_NAMES[r]} | 1 | " + " | ".join(cells) + " |")
    return lines


def markdown(summaries: dict[str, Any], meta: dict[str, Any]) -> str:
    """Both readings as Markdown tables (rows = pipelines, cells = rate % [95 % Wilson])."""
    tol = ", ".join(f"{m} {v:g}" for m, v in zip(
        ("fuel [m/s]", "time [s]", "observation", "safety margin [m]"),
        (TOLERANCES[m] for m in ("fuel", "time", "observation", "safety_margin")),
        strict=True))
    part = (f" (indices {meta.get('indices')}: the finished shards of an unfinished "
            f"{meta.get('cases_asked')}-input run)" if meta.get("partial") else "")
    head = (f"End-to-end evaluation: {meta['cases']} test inputs{part}, seed {meta['seed']}, "
            f"{meta['version']}, search K = {meta.get('search_k', SEARCH_K)}, exhaustive "
            f"grid {meta.get('grid_tf_values', GRID_TF_VALUES)} t_f values per sequence. "
            "Cells: rate % with the 95 % Wilson interval; evaluated: median number of "
            "candidates solved to make the row's choice. Wins are counted against the "
            "three reference-pool candidates other than the chosen plan.")
    lines = [head, "", "Strict reading (primary: a win beats every converged alternative, "
             "no tolerance):", ""]
    lines += _table(summaries["strict"], [k for k, _ in LABELS], paper=True)
    lines += ["", f"Tolerance reading (wins by a meaningful margin: {tol}):", ""]
    lines += _table(summaries["tolerance"], WIN_KEYS, paper=False)
    return "\n".join(lines) + "\n"


def figure(summaries: dict[str, Any], path: Path) -> None:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    keys = [("strict", "it_dual", "intent dual\n(strict)"),
            ("tolerance", "it_dual", "intent dual\n(tolerance)"),
            ("strict", "it_top", "top-metric\n(strict)"),
            ("strict", "it_top1", "top-1\n(strict)"),
            ("strict", "scp_success", "SCP success")]
    fig, ax = plt.subplots(figsize=(12, 4.8))
    width = 0.8 / len(ROWS)
    for j, r in enumerate(ROWS):
        xs, ys, lo, hi = [], [], [], []
        for i, (reading, k, _) in enumerate(keys):
            v = summaries[reading][r][k]
            if v is None or not v["n"]:
                continue
            xs.append(i + (j - len(ROWS) / 2 + 0.5) * width)
            ys.append(v["pct"])
            lo.append(max(v["pct"] - v["ci95"][0], 0.0))   # rounding can cross zero
            hi.append(max(v["ci95"][1] - v["pct"], 0.0))
        ax.bar(xs, ys, width, yerr=[lo, hi], capsize=2, label=r)
    ax.set_xticks(range(len(keys)), [lab for _, _, lab in keys])
    ax.set_ylabel("rate [%] (95 % Wilson interval)")
    ax.legend(ncol=3, fontsize=8)
    ax.grid(axis="y", alpha=0.3)
    fig.tight_layout()
    tmp = path.with_name(f".{path.name}.tmp.png")
    fig.savefig(tmp, dpi=120)
    plt.close(fig)
    tmp.replace(path)


def _ranges(indices: Sequence[int]) -> str:
    """'0-24, 50-74' of sorted integer indices."""
    out: list[str] = []
    for i in sorted(indices):
        if out and int(out[-1].split("-")[-1]) == i - 1:
            out[-1] = f"{out[-1].split('-')[0]}-{i}"
        else:
            out.append(str(i))
    return ", ".join(out)


def models_sha256(model_dirs: dict[str, str | None]) -> dict[str, str]:
    """The content hashes of the reasoner and waypointer directories (None: shipped), part
    of a resumable evaluation's config: results of other weights are never resumed."""
    return {"reasoner": reasoner_sha256(model_dirs.get("reasoner")),
            "waypointer": waypointer_sha256(model_dirs.get("waypointer"))}


def evaluate_e2e(cases: int, seed: int, out: str | Path, workers: int = 1,
                 backend: str = "local", model_dirs: dict[str, str | None] | None = None,
                 shard_size: int = 25, force: bool = False, progress: Any = None,
                 partial: bool = False, waypoint_regions: str = "none") -> dict[str, Any]:
    """Run (resumably) and aggregate; returns the summary dict (also written to out/).
    partial: run nothing, aggregate the finished shards of an unfinished run of the same
    config (the tables say how many of the `cases` inputs they cover). waypoint_regions
    "learned": every solve lets the waypoint stages' waypoints move inside their domain
    boxes (`settings_for`; recorded in the config, absent for the paper's "none")."""
    if cases < 1:
        raise InputError("cases", "must be at least 1")
    regions = settings_for(waypoint_regions).waypoint_regions
    dirs = dict(model_dirs or {})
    out_dir = Path(out)
    config = {"cases": cases, "seed": seed, "shard_size": shard_size,
              "search_k": SEARCH_K, "grid_tf_values": GRID_TF_VALUES,
              "model_dirs": {k: dirs.get(k) for k in ("reasoner", "waypointer")},
              "model_sha256": models_sha256(dirs)}
    if waypoint_regions != "none":
        config["waypoint_regions"] = waypoint_regions
    if partial:
        table, manifest = read_sharded(out_dir / "cases", SPEC, "out_dir",
                                       require_complete=False)
        if manifest.get("config") != config:
            raise InputError("out_dir", f"{str(out_dir)!r} holds a run with a different "
                             "config; give the same cases, seed and models")
    else:
        rep = generate_shards(out_dir / "cases", schema_name=SCHEMA, config_json=config,
                              count=cases, shard_size=shard_size, spec=SPEC,
                              task_fn=run_cases, task_args=lambda idx: (seed, idx, dirs, regions),
                              summarize=lambda t: {"cases": t.num_rows}, backend=backend,
                              workers=workers, force=force, progress=progress)
        if not rep.complete:
            raise InputError("out_dir", "evaluation interrupted; rerun the command to resume")
        table, manifest = read_sharded(out_dir / "cases", SPEC, "out_dir")
    summary = {reading: summarize(table, reading) for reading in READINGS}
    meta = {"cases": table.num_rows, "cases_asked": cases, "partial": partial,
            "indices": _ranges(table.column("index").to_pylist()), "seed": seed,
            "version": VERSION_STRING, "search_k": SEARCH_K, "grid_tf_values": GRID_TF_VALUES,
            "content_hash": manifest.get("content_hash"), "model_dirs": config["model_dirs"],
            "waypoint_regions": waypoint_regions}
    buf = pa.BufferOutputStream()
    pq.write_table(table, buf, compression="zstd")
    write_bytes_atomic(out_dir / "per_case.parquet", buf.getvalue().to_pybytes())
    write_json_atomic(out_dir / "e2e_eval.json", {"meta": meta, "rows": summary,
                                                  "paper": PAPER})
    write_bytes_atomic(out_dir / "e2e_eval.md", markdown(summary, meta).encode())
    figure(summary, out_dir / "e2e_wins.png")
    return {"meta": meta, "rows": summary}

