"""How far the learned stages generalise: the learned and the heuristic
stages on shifted scenario distributions, one table row per shift.

Case i of row r (seed S): the scenario `sample_scenario(S, i)` (the training sampler),
then the row's shift (SHIFTS): the chief's altitude, inclination or eccentricity (dt_s
then derived from the chief period with the paper's steps per orbit,
`scenario.inputs.STEPS_PER_ORBIT`, so the phase windows stay within N_max), a fixed
r_koz or beta, or x0 moved off its domain by the start-state tolerance (5 m along a
random unit direction of (da, dex, dix), the directions orthogonal to every domain; main
has no start-state tolerance yet, START_OFFSET_M). Inclination 0 is singular for qnsROE:
that row is NEAR_EQUATORIAL_I_DEG. The "paper" row is the unshifted training distribution;
the "broad" row draws its scenarios from the broadened sampler (`sample_scenario(S, i,
distribution="broad")`: every orbit, r_koz and beta range at once, starts clear of the
keep-out zone), the distribution the shipped waypointer was also trained on (other seeds).

Per case:
- waypointers on the same plan: the heuristic plan of stream EVAL_PLAN of (S, i) (as
  `eval.waypoints`), the heuristic waypoints (stream EVAL_HEURISTIC_WAYPOINTS) and the
  shipped neural waypointer's, each solved by the SCP stage; a converged trajectory is
  checked by `scp.verify` (truth propagation, no Monte Carlo);
- decision: each reasoner (heuristic, neural) through the decision stage with `search`
  proposals on the neural waypointer; its chosen trajectory (none: a loss) is compared
  on the intent's top metric with the three pool candidates of `eval.e2e` that differ from
  it (`data.reasoning.sample_candidates`, stream 3 of (S, i), solved on the neural
  waypointer): "top-metric win" is `metrics.ranking.wins_metric`.
A plan or decision the scenario rules out (InputError, e.g. x0 in no domain) is a failed
case with status "inadmissible". A case whose start is not clear of the keep-out zone
(x0 or its one-orbit free drift inside it, `safety.start.check_start_clear`: `plan`
refuses such a start; the r_koz rows shift r_koz under a drawn x0, scaled by
the growth of the domains, `domains.domain_scale`: x0 keeps its place relative to its
box) is not a
planning problem: every status is "start_unsafe" and the rates leave it out (counted per
row as `start_unsafe`).

Columns per row: SCP success per waypointer (over all cases), the fraction of converged
trajectories passing verify, the neural/heuristic fuel ratio (median) and the reward
difference (mean, neural - heuristic) over the cases both converge, and the decision's
top-metric win per reasoner; rates with 95 % Wilson intervals (`eval.e2e.wilson`).
Cases run in resumable shards (`data.shards`); outputs: generalisation.json, .md,
per_case.parquet.
"""

from __future__ import annotations

import math
import statistics
from collections.abc import Sequence
from dataclasses import dataclass
from functools import lru_cache
from pathlib import Path
from typing import Any

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq

from .. import VERSION_STRING, seeds
from ..astro.constants import R_E_M
from ..astro.elements import KeplerElements
from ..data.case import UNEXPECTED_ERRORS_KEY
from ..data.reasoning import candidate_rng, sample_candidates
from ..data.shards import TableSpec, generate_shards, read_sharded
from ..decision.evaluate import DecisionEngine
from ..decision.stage import decide
from ..errors import InputError
from ..learning.distribution import out_of_distribution
from ..limits import DEFAULT_SEARCH
from ..metrics.compute import REWARD_LAMBDA, reward
from ..metrics.ranking import wins_metric
from ..pipeline.overrides import check_waypoints_override
from ..pipeline.run import verify_measured
from ..pipeline.stages import (
    HeuristicReasoner,
    SCPStageSolver,
    StageEvaluator,
    make_reasoner,
    make_waypointer,
)
from ..safety.start import check_start_clear
from ..scenario.context import chief_elements
from ..scenario.domains import domain_scale
from ..scenario.heuristics import heuristic_plan, heuristic_waypoints
from ..scenario.inputs import STEPS_PER_ORBIT
from ..scenario.sampling import sample_scenario
from ..schemas import (
    Plan,
    Scenario,
    json_safe,
    write_bytes_atomic,
    write_json_atomic,
)
from ..scp.solver import PAPER_SETTINGS
from ..seeds import stream_rng
from .e2e import _plan, _rate, models_sha256

SCHEMA = "intentguide.generalisation-eval/1"
DEFAULT_SEED = 1515
DEFAULT_CASES = 200
START_OFFSET_M = 5.0
"""Distance [m] of the off-centre row's x0 from its domain, inside the start-state
tolerance `domains.X0_TOL_M`."""
OFFSET_STREAM = 15
"""Stream of (seed, i) drawing the off-centre row's offset direction."""
NEAR_EQUATORIAL_I_DEG = 0.5
"""The "inclination 0" row's inclination [deg]: qnsROE are singular at i = 0 (dix, diy
scale with sin i; `Scenario` refuses i = 0), so the row is near-equatorial."""
WP_TOL_SUCCESS_PCT = 95.0
"""A learned waypointer below this SCP success on a row degrades."""
WAYPOINTERS = ("heuristic", "neural")
REASONERS = ("heuristic", "neural")


@dataclass(frozen=True)
class Shift:
    """One row: the changes to the sampled scenario (None: unchanged)."""

    label: str
    altitude_km: float | None = None
    i_deg: float | None = None
    e: float | None = None
    r_koz_m: float | None = None
    beta: float | None = None
    x0_offset_m: float | None = None
    distribution: str = "paper"
    """The sampler's distribution the row's scenarios come from (before the shift)."""


SHIFTS: dict[str, Shift] = {s.label: s for s in (
    Shift("paper"),
    Shift("alt_400km", altitude_km=400.0), Shift("alt_700km", altitude_km=700.0),
    Shift("alt_1200km", altitude_km=1200.0),
    Shift("inc_0.5deg", i_deg=NEAR_EQUATORIAL_I_DEG), Shift("inc_51.6deg", i_deg=51.6),
    Shift("inc_97.8deg", i_deg=97.8),
    Shift("ecc_0.001", e=0.001), Shift("ecc_0.01", e=0.01),
    Shift("rkoz_10m", r_koz_m=10.0), Shift("rkoz_60m", r_koz_m=60.0),
    Shift("rkoz_100m", r_koz_m=100.0),
    Shift("beta_3", beta=3.0),
    Shift("x0_off_5m", x0_offset_m=START_OFFSET_M),
    Shift("broad", distribution="broad"),
)}
ROWS = tuple(SHIFTS)


def shifted_scenario(seed: int, index: int, row: str) -> Scenario:
    """Case `index` of row `row` (module docstring)."""
    s = SHIFTS[row]
    sc = sample_scenario(seed, index, distribution=s.distribution)
    upd: dict[str, Any] = {}
    chief = sc.chief.model_dump()
    if s.altitude_km is not None:
        chief["a_m"] = R_E_M + 1e3 * s.altitude_km
    if s.i_deg is not None:
        chief["i_deg"] = s.i_deg
    if s.e is not None:
        chief["e"] = s.e
    if chief != sc.chief.model_dump():
        kep = KeplerElements.from_degrees(**chief)
        upd["chief"] = sc.chief.model_copy(update=chief)
        upd["dt_s"] = kep.period_s / STEPS_PER_ORBIT  # scenario.inputs: derived dt_s
    if s.r_koz_m is not None:  # x0 moves with the domains (`domains.domain_scale`)
        upd["r_koz_m"] = s.r_koz_m
        grow = domain_scale(s.r_koz_m) / domain_scale(sc.r_koz_m)
        upd["x0_roe_m"] = [float(v) * grow for v in sc.x0_roe_m]
    if s.beta is not None:
        upd["beta"] = s.beta
    if s.x0_offset_m is not None:
        d = stream_rng(seed, index, OFFSET_STREAM).normal(size=3)
        x0 = np.asarray(sc.x0_roe_m, float)
        x0[[0, 2, 4]] += s.x0_offset_m * d / np.linalg.norm(d)
        upd["x0_roe_m"] = [float(v) for v in x0]
    out = sc.model_copy(update=upd)
    return Scenario.model_validate(out.model_dump(mode="json", by_alias=True))


# --- stages ----------------------------------------------------------------------------
@lru_cache(maxsize=2)
def _neural(kind: str) -> Any:
    return (make_reasoner if kind == "reasoner" else make_waypointer)("neural", 0)


def _solver() -> Any:
    """The SCP stage on the paper's problem (pinned waypoints, the paper's safety row)."""
    return SCPStageSolver(PAPER_SETTINGS)


START_UNSAFE = "start_unsafe"
"""Status of every column of a case whose start is not clear (module docstring)."""


def _failed(status: str) -> dict[str, Any]:
    return {"status": status, "metrics": None, "verified": None}


def _solve(scenario: Scenario, plan: Plan, wps: Any, verify: bool) -> dict[str, Any]:
    try:
        if callable(wps):
            wps = wps(scenario, plan)
        check_waypoints_override(scenario, plan, wps)
    except InputError:
        return _failed("inadmissible")
    sol = _solver().solve(scenario, wps, plan)
    ok = None
    if verify and sol.status == "converged":
        ok = verify_measured(sol).passed
    return {"status": sol.status, "metrics": sol.metrics, "verified": ok}


def _reward(m: dict[str, Any] | None) -> float | None:
    """R = -lambda fuel + R_o (`metrics.compute.reward`, recomputed from the metrics)."""
    if not m:
        return None
    return reward(float(m["fuel_mps"]), float(m["observation"]), REWARD_LAMBDA)


def evaluate_case(seed: int, row: str, case: int, search: int) -> dict[str, Any]:
    """The table row of case `case` of shift `row` (module docstring)."""
    sc = shifted_scenario(seed, case, row)
    intent = list(sc.intent or [])
    out: dict[str, Any] = {"row": row, "case": case, "mission": sc.mission, "intent": intent,
                           "ood": sorted({f"{o.stage}:{o.feature}"
                                          for o in out_of_distribution(sc)})}
    try:
        check_start_clear(sc, chief_elements(sc.chief))
    except InputError:
        for w in WAYPOINTERS:
            out.update({f"wp_{w}__status": START_UNSAFE, f"wp_{w}__verified": None,
                        f"wp_{w}__fuel_mps": None, f"wp_{w}__reward": None})
        for r in REASONERS:
            out.update({f"dec_{r}__status": START_UNSAFE, f"dec_{r}__top1": False})
        return out
    try:
        plan = heuristic_plan(sc, stream_rng(seed, case, seeds.EVAL_PLAN))
    except InputError:
        plan = None
    for w in WAYPOINTERS:
        if plan is None:
            res = _failed("inadmissible")
        elif w == "heuristic":
            rng = stream_rng(seed, case, seeds.EVAL_HEURISTIC_WAYPOINTS)
            res = _solve(sc, plan, heuristic_waypoints(sc, plan, rng), verify=True)
        else:
            res = _solve(sc, plan, _neural("waypointer").waypoints, verify=True)
        m = res["metrics"] or {}
        out.update({f"wp_{w}__status": res["status"], f"wp_{w}__verified": res["verified"],
                    f"wp_{w}__fuel_mps": m.get("fuel_mps"),
                    f"wp_{w}__reward": _reward(res["metrics"])})
    # decision stage with search, on the neural waypointer
    nwp = _neural("waypointer")
    try:
        pool = [(tuple(spec.b_seq), n) for spec, n in
                sample_candidates(sc, candidate_rng(seed, case))]
    except InputError:
        pool = []
    solved: dict[tuple[tuple[str, ...], int], dict[str, Any]] = {}
    engine = DecisionEngine(StageEvaluator(nwp, _solver()), 1)
    for r in REASONERS:
        reasoner = (_neural("reasoner") if r == "neural"
                    else HeuristicReasoner(int(seed) * seeds.E2E_STAGE_SEED_STRIDE + case))
        try:
            dec = decide(sc, intent, reasoner, engine, search)
        except InputError:
            dec = None
        win = False
        status = "inadmissible" if dec is None else dec.status
        if dec is not None and dec.chosen is not None:
            key = (tuple(dec.plan.b_seq), int(round(dec.plan.tf_s / sc.dt_s)))
            alts = []
            for c in [c for c in pool if c != key][:3]:
                if c not in solved:
                    solved[c] = _solve(sc, _plan(c[0], c[1], sc.dt_s, ""), nwp.waypoints,
                                       verify=False)
                alts.append(solved[c])
            win = bool(alts) and wins_metric(dec.trajectory, alts, intent[0])
        out.update({f"dec_{r}__status": status, f"dec_{r}__top1": win})
    return out


def run_cases(seed: int, indices: list[int], rows: Sequence[str], search: int
              ) -> list[dict[str, Any]]:
    """Task function (top level, picklable): the rows of global indices i, case-major:
    case i // len(rows) of row rows[i % len(rows)], so the first n cases of every row are
    the same items whatever the total count (a run extends a shorter one)."""
    out = []
    for i in indices:
        r = evaluate_case(seed, rows[i % len(rows)], i // len(rows), search)
        out.append({"index": i, **r, UNEXPECTED_ERRORS_KEY: 0})
    return out


_WP_FIELDS = (("status", pa.string()), ("verified", pa.bool_()), ("fuel_mps", pa.float64()),
              ("reward", pa.float64()))
_SCHEMA = pa.schema(
    [("index", pa.int64()), ("row", pa.string()), ("case", pa.int64()),
     ("mission", pa.string()), ("intent", pa.list_(pa.string())),
     ("ood", pa.list_(pa.string()))]
    + [(f"wp_{w}__{n}", t) for w in WAYPOINTERS for n, t in _WP_FIELDS]
    + [(f"dec_{r}__{n}", t) for r in REASONERS
       for n, t in (("status", pa.string()), ("top1", pa.bool_()))])
SPEC = TableSpec(_SCHEMA, tuple(_SCHEMA.names))
"""Every column is a function of the config (no timings are kept)."""


# --- aggregation -------------------------------------------------------------------------
def summarize(table: pa.Table) -> dict[str, Any]:
    """Per row: the module docstring's columns, from the per-case table only."""
    d = table.to_pylist()
    out: dict[str, Any] = {}
    for row in dict.fromkeys(r["row"] for r in d):
        g_all = [r for r in d if r["row"] == row]
        g = [r for r in g_all if r["wp_heuristic__status"] != START_UNSAFE]
        s: dict[str, Any] = {"cases": len(g), "start_unsafe": len(g_all) - len(g),
                             "ood": sorted({f for r in g_all for f in r["ood"]}),
                             "inadmissible": sum(r["wp_heuristic__status"] == "inadmissible"
                                                 for r in g)}
        for w in WAYPOINTERS:
            conv = [r for r in g if r[f"wp_{w}__status"] == "converged"]
            s[f"wp_{w}_scp_success"] = _rate([r[f"wp_{w}__status"] == "converged" for r in g])
            s[f"wp_{w}_verified"] = _rate([bool(r[f"wp_{w}__verified"]) for r in conv])
        both = [r for r in g if r["wp_neural__status"] == r["wp_heuristic__status"]
                == "converged"]
        ratios = [r["wp_neural__fuel_mps"] / r["wp_heuristic__fuel_mps"] for r in both
                  if r["wp_heuristic__fuel_mps"] > 0]
        s["fuel_ratio_median"] = statistics.median(ratios) if ratios else math.nan
        s["reward_diff_mean"] = (statistics.fmean(r["wp_neural__reward"]
                                                  - r["wp_heuristic__reward"] for r in both)
                                 if both else math.nan)
        s["both_converged"] = len(both)
        for r_ in REASONERS:
            s[f"dec_{r_}_top1"] = _rate([bool(r[f"dec_{r_}__top1"]) for r in g])
            s[f"dec_{r_}_scp_success"] = _rate([r[f"dec_{r_}__status"] == "converged"
                                                for r in g])
        s["degrades"] = degradation(s)
        out[row] = s
    return out


def degradation(s: dict[str, Any]) -> list[str]:
    """Which learned stage degrades on a row (below WP_TOL_SUCCESS_PCT or the heuristic); a row
    whose every case is inadmissible (no plan can be formed) is no stage's degradation."""
    if s["cases"] == 0:
        return ["no clear start"]
    if s["inadmissible"] == s["cases"]:
        return ["all inadmissible"]
    out = []
    wn, wh = s["wp_neural_scp_success"], s["wp_heuristic_scp_success"]
    if wn["pct"] < WP_TOL_SUCCESS_PCT or wn["pct"] < wh["pct"]:
        out.append("waypointer")
    if s["dec_neural_top1"]["pct"] < s["dec_heuristic_top1"]["pct"]:
        out.append("reasoner")
    return out


def _fmt(v: dict[str, Any]) -> str:
    if not v["n"]:
        return "n/a"
    lo, hi = (max(x, 0.0) for x in v["ci95"])  # no "-0" from round-off
    return f"{v['pct']:.0f} [{lo:.0f}, {hi:.0f}]"


def _num(v: float, spec: str) -> str:
    return "n/a" if not math.isfinite(v) else format(v, spec)


def _ood_cell(ood: Sequence[str]) -> str:
    """"stage:feature" entries as "W: f1, f2; R: f3" (W waypointer, R reasoner)."""
    by: dict[str, list[str]] = {}
    for e in ood:
        stage, _, feat = e.partition(":")
        by.setdefault(stage, []).append(feat)
    return "; ".join(f"{stage[0].upper()}: {', '.join(f)}" for stage, f in sorted(
        by.items(), key=lambda kv: kv[0] != "waypointer")) or "-"


def markdown(summary: dict[str, Any], meta: dict[str, Any]) -> str:
    lines = [f"Generalisation: {meta['cases']} cases per row, seed {meta['seed']}, search "
             f"{meta['search']}, {meta['version']}. Rates % [95 % Wilson interval]. WP: "
             "waypointer (H heuristic, N neural) on the same heuristic plan; verified: of the "
             "converged; fuel N/H: median ratio, reward N-H: mean difference, both over the "
             "cases both converge; top-1 win: the decision's chosen trajectory beats the "
             "three pool alternatives on the intent's top metric (H/N reasoner, search "
             "on the neural waypointer). OOD features: outside the training ranges of the "
             "shipped waypointer (W) and reasoner (R), `learning.distribution`.", "",
             "| row | cases (unsafe starts left out) | OOD features | WP H SCP | WP N SCP "
             "| WP H verified | WP N verified | fuel N/H | reward N-H | top-1 win H "
             "| top-1 win N | degrades |",
             "|" + "---|" * 12]
    for row, s in summary.items():
        n = f"{s['cases']}" + (f" (+{s['start_unsafe']})" if s.get("start_unsafe") else "")
        cells = [row, n, _ood_cell(s["ood"]),
                 _fmt(s["wp_heuristic_scp_success"]), _fmt(s["wp_neural_scp_success"]),
                 _fmt(s["wp_heuristic_verified"]), _fmt(s["wp_neural_verified"]),
                 _num(s["fuel_ratio_median"], ".2f"), _num(s["reward_diff_mean"], "+.2f"),
                 _fmt(s["dec_heuristic_top1"]), _fmt(s["dec_neural_top1"]),
                 ", ".join(s["degrades"]) or "-"]
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"


def evaluate_generalisation(cases: int, seed: int, out: str | Path,
                            rows: Sequence[str] = ROWS, search: int = DEFAULT_SEARCH,
                            workers: int = 1, backend: str = "local", shard_cases: int = 5,
                            force: bool = False, progress: Any = None) -> dict[str, Any]:
    """Run (resumably) and aggregate; returns {"meta", "rows"} (also written to out/).

    A shard holds `shard_cases` cases of every row. The case count is not part of the
    run's config: a rerun with more cases keeps the shards of the shorter run."""
    if isinstance(cases, bool) or cases < 1:
        raise InputError("cases", "must be at least 1")
    if search < 1:
        raise InputError("search", "must be a positive integer")
    if shard_cases < 1:
        raise InputError("shard_cases", "must be a positive integer")
    bad = [r for r in rows if r not in SHIFTS]
    if bad or not rows:
        raise InputError("rows", f"unknown row {bad[0] if bad else ''!r} (expected some of "
                         f"{', '.join(ROWS)})")
    rows = list(dict.fromkeys(rows))
    out_dir = Path(out)

    config = {"seed": seed, "rows": rows, "search": search, "shard_cases": shard_cases,
              "model_sha256": models_sha256({})}
    rep = generate_shards(out_dir / "cases", schema_name=SCHEMA, config_json=config,
                          count=cases * len(rows), shard_size=shard_cases * len(rows),
                          spec=SPEC, task_fn=run_cases,
                          task_args=lambda idx: (seed, idx, rows, search),
                          summarize=lambda t: {"cases": t.num_rows}, backend=backend,
                          workers=workers, force=force, progress=progress)
    if not rep.complete:
        raise InputError("out_dir", "evaluation interrupted; rerun the command to resume")
    table, manifest = read_sharded(out_dir / "cases", SPEC, "out_dir")
    summary = summarize(table)
    meta = {"cases": cases, "seed": seed, "search": search, "rows": rows,
            "version": VERSION_STRING, "content_hash": manifest.get("content_hash"),
            "start_offset_m": START_OFFSET_M}
    buf = pa.BufferOutputStream()
    pq.write_table(table, buf, compression="zstd")
    write_bytes_atomic(out_dir / "per_case.parquet", buf.getvalue().to_pybytes())
    write_json_atomic(out_dir / "generalisation.json",  # NaN (no case to rate) -> null
                      json_safe({"meta": meta, "rows": summary}))
    write_bytes_atomic(out_dir / "generalisation.md", markdown(summary, meta).encode())
    return {"meta": meta, "rows": summary}
