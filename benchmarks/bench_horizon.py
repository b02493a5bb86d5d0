"""Passive safety over long horizons: the horizon table and the day checks.

`--part table` (docs/BENCHMARKS.md, section bench_horizon): heuristic plans of freshly
seeded scenarios (the paper's distribution, seed --seed), solved through heuristic and
neural waypoints, pinned and with waypoint regions, for each horizon of --horizons, in the
separation model (and the paper's one-orbit pinned problem beside it): success (converged
and verified: dynamics, waypoints, the dense chance constraint), median fuel, SCP solve
wall time median / p90, the solve's peak traced memory, and, for the first --mc-plans
converged plans of each cell, the nonlinear-truth Monte Carlo (--draws per burn, after
each burn and with it missed) keep-out entries.

`--part pipeline` (section bench_horizon_pipeline): the shipped learned stages end to end
(`plan`'s pipeline: neural reasoner with the K = 8 search, neural waypointer, regions) on
--cases fresh scenarios at --horizons, with --missed-burn-safe: converged and verified
(with the truth) per mission, plan wall time; then the nonlinear-truth Monte Carlo of up
to --mc-plans converged plans (--draws per burn, after each burn and with each missed).

    OMP_NUM_THREADS=1 .venv/bin/python -m benchmarks.bench_horizon --part table \
        --cases 40 --horizons 1,3,8,16 --record
    OMP_NUM_THREADS=1 .venv/bin/python -m benchmarks.bench_horizon --part pipeline \
        --cases 60 --horizons 16 --mc-plans 20 --draws 2000 --record
"""

from __future__ import annotations

import argparse
import collections
import time
import tracemalloc
from concurrent.futures import ProcessPoolExecutor
from typing import Any

import numpy as np

from benchmarks._record import machine, record, today
from intentguide.eval.e2e import wilson

SEED = 27182


def _case(seed: int, i: int):
    from intentguide.scenario.heuristics import heuristic_plan
    from intentguide.scenario.sampling import sample_scenario
    from intentguide.schemas import Scenario

    sc = Scenario.model_validate(sample_scenario(seed, i))
    pl = heuristic_plan(sc, np.random.default_rng([seed, i, 1]))
    return sc, pl


def _waypoints(sc, pl, kind: str, seed: int, i: int):
    if kind == "heuristic":
        from intentguide.scenario.heuristics import heuristic_waypoints
        return heuristic_waypoints(sc, pl, np.random.default_rng([seed, i, 2]))
    from intentguide.pipeline import make_waypointer
    return make_waypointer("neural", 0).waypoints(sc, pl)


def truth_mc(sol, draws: int, seed: int, missed: bool) -> tuple[int, int]:
    """(entries, draws) of the nonlinear-truth Monte Carlo after every burn (and, with
    missed, with every burn missed) over the solution's horizon."""
    from intentguide.safety.covariance import MIN_IMPULSE_MPS
    from intentguide.safety.montecarlo import truth_drift_hits
    from intentguide.scenario.context import chief_elements
    from intentguide.scp.certify import koz_of

    sc = sol.scenario
    chief = chief_elements(sc)
    t, x, u = sol.t_s, sol.roe_m, sol.dv_rtn_mps
    J = t.size
    burns = np.flatnonzero(np.linalg.norm(u, axis=1) > MIN_IMPULSE_MPS)
    sel = np.concatenate([burns, [J - 1]])
    us = np.zeros((sel.size, 3))
    us[:-1] = u[burns]
    tau = np.linspace(0.0, sc.drift_orbits * chief.period_s,
                      int(np.ceil(100 * sc.drift_orbits)) + 1)
    rng = np.random.default_rng(seed)
    burn_only = sol.result.safety_model != "paper"
    hit, _ = truth_drift_hits(chief, t[sel], x[sel], us, sel < J - 1, koz_of(sc), sc.beta,
                              tau, draws, rng, burn_only, method="nonlinear")
    n = hit.size
    k = int(hit.sum())
    if missed and burns.size:
        hm, _ = truth_drift_hits(chief, t[burns], x[burns], np.zeros((burns.size, 3)),
                                 np.zeros(burns.size, bool), koz_of(sc), sc.beta, tau, draws,
                                 rng, burn_only, method="nonlinear")
        n += hm.size
        k += int(hm.sum())
    return k, n


def _table_job(args) -> list[dict[str, Any]]:
    seed, i, horizons, draws, mc_first = args
    from intentguide.metrics.trajectory import solution_trajectory
    from intentguide.scp.api import solve
    from intentguide.scp.solver import PAPER_SETTINGS, SCPSettings
    from intentguide.scp.verify import verify

    sc0, pl = _case(seed, i)
    rows = []
    cells = [(h, wk, reg, "separation") for h in horizons for wk in ("heuristic", "neural")
             for reg in ("none", "learned")]
    cells += [(1.0, wk, "none", "paper") for wk in ("heuristic", "neural")]
    for h, wk, reg, model in cells:
        sc = sc0.model_copy(update={"drift_orbits": float(h)})
        try:
            wps = _waypoints(sc, pl, wk, seed, i)
        except Exception as exc:  # a plan the waypointer cannot serve: a failed case
            rows.append({"i": i, "h": h, "wk": wk, "reg": reg, "model": model, "ok": False,
                         "status": f"waypoints: {type(exc).__name__}"})
            continue
        cfg = (PAPER_SETTINGS if model == "paper" else SCPSettings(waypoint_regions=reg))
        t0 = time.perf_counter()
        sol = solve(sc, wps, pl, cfg)
        wall = time.perf_counter() - t0
        peak = 0
        if i < 3:  # the memory of the same solve, traced (tracing slows it: not timed)
            tracemalloc.start()
            solve(sc, wps, pl, cfg)
            peak = tracemalloc.get_traced_memory()[1]
            tracemalloc.stop()
        ok = sol.status == "converged" and verify(solution_trajectory(sol), truth=False).passed
        row = {"i": i, "h": h, "wk": wk, "reg": reg, "model": model, "ok": bool(ok),
               "status": sol.status, "fuel": sol.result.fuel_mps, "wall": wall,
               "peak_mb": peak / 2**20, "mc": None}
        if ok and i < mc_first:
            row["mc"] = truth_mc(sol, draws, 1000 + i, missed=False)
        rows.append(row)
    return rows


def _pct(v: list[float], q: float) -> float:
    return float(np.percentile(v, q)) if v else float("nan")


def part_table(a) -> str:
    horizons = [float(h) for h in a.horizons.split(",")]
    jobs = [(a.seed, i, horizons, a.draws, a.mc_plans) for i in range(a.cases)]
    t0 = time.perf_counter()
    with ProcessPoolExecutor(a.workers) as ex:
        rows = [r for rs in ex.map(_table_job, jobs) for r in rs]
    wall = time.perf_counter() - t0
    groups = collections.defaultdict(list)
    for r in rows:
        groups[(r["model"], r["h"], r["wk"], r["reg"])].append(r)
    lines = ["| model | horizon [orbits] | waypoints | pinned / region | success (95 % CI) | "
             "median fuel [m/s] | fuel / its 1-orbit fuel, median (cases) | "
             "solve median / p90 [s] | peak traced memory [MB] (first 3) | "
             "truth MC entries / draws |", "|---|---|---|---|---|---|---|---|---|---|"]
    order = sorted(groups, key=lambda k: (k[0] != "paper", k[1], k[2], k[3] != "none"))
    for key in order:
        g = groups[key]
        ok = [r for r in g if r["ok"]]
        lo, hi = wilson(len(ok), len(g))
        walls = [r["wall"] for r in g if "wall" in r]
        mcs = [r["mc"] for r in g if r.get("mc")]
        mc = (f"{sum(k for k, _ in mcs)} / {sum(n for _, n in mcs):,}" if mcs else "-")
        # the fuel cost of the horizon: the same case at this horizon and at one orbit
        one = {r["i"]: r["fuel"] for r in groups.get((key[0], 1.0, key[2], key[3]), [])
               if r["ok"]}
        ratios = [r["fuel"] / one[r["i"]] for r in ok if r["i"] in one and one[r["i"]] > 0]
        paired = f"{_pct(ratios, 50):.2f} ({len(ratios)})" if ratios else "-"
        lines.append(
            f"| {key[0]} | {key[1]:g} | {key[2]} | {'pinned' if key[3] == 'none' else 'region'}"
            f" | {len(ok)}/{len(g)} = {100 * len(ok) / len(g):.1f} % ({lo:.0f}-{hi:.0f}) | "
            f"{_pct([r['fuel'] for r in ok], 50):.4f} | {paired} | {_pct(walls, 50):.3f} / "
            f"{_pct(walls, 90):.3f} | {max(r.get('peak_mb', 0.0) for r in g):.0f} | {mc} |")
    return "\n".join([
        "## Passive-safety horizons, 1 to 16 orbits (`benchmarks/bench_horizon.py`)", "",
        f"Recorded {today()} on {machine()}; {a.workers} worker processes; {wall:.0f} s.",
        "", f"Command: `OMP_NUM_THREADS=1 python -m benchmarks.bench_horizon --part table "
        f"--cases {a.cases} --horizons {a.horizons} --seed {a.seed} --draws {a.draws} "
        f"--mc-plans {a.mc_plans} --record`", "",
        f"{a.cases} heuristic plans of seed {a.seed} (the paper's distribution; every mission),"
        " each solved per cell; success = converged and verified (dynamics, waypoints, the "
        "dense chance constraint of the cell's model, no truth); the truth Monte Carlo "
        f"covers the first {a.mc_plans} cases' converged plans, {a.draws} draws per burn. "
        "The fuel of a longer horizon is compared case by case with the same case at one "
        "orbit (same model, waypoints and regions; cases that succeed at both).",
        "", *lines])


def _pipeline_job(args) -> dict[str, Any]:
    seed, i, h, missed = args
    from intentguide.pipeline import (
        SCPStageSolver,
        make_reasoner,
        make_waypointer,
        parse_intent,
        run_pipeline,
    )
    from intentguide.scenario.sampling import sample_scenario
    from intentguide.schemas import Scenario
    from intentguide.scp.solver import SCPSettings

    sc = Scenario.model_validate(sample_scenario(seed, i)).model_copy(
        update={"drift_orbits": h})
    t0 = time.perf_counter()
    res = run_pipeline(sc, parse_intent(None, sc), make_reasoner("neural", 0),
                       make_waypointer("neural", 0),
                       SCPStageSolver(SCPSettings(missed_burn_safe=missed)), verify=True,
                       search=8, workers=1)
    wall = time.perf_counter() - t0
    ok = res.status == "converged" and res.verification is not None and \
        res.verification.passed
    why = ""
    if not ok and res.status != "converged":
        diag = res.trajectory.result.diagnosis
        why = res.status + (f": {diag}" if diag else "")
    elif not ok:
        bad = [c.name for c in (res.verification.checks if res.verification else [])
               if not c.passed]
        why = "not verified: " + ("; ".join(bad) or "verification not run")
    return {"i": i, "h": h, "mission": sc.mission, "ok": bool(ok), "status": res.status,
            "wall": wall, "sol": res.trajectory.solution if ok else None, "why": why}


def part_pipeline(a) -> str:
    horizons = [float(h) for h in a.horizons.split(",")]
    lines = []
    t0 = time.perf_counter()
    mc_rows = []
    detail: list[str] = []
    failed: list[str] = []  # the failures of the missions that can be safe that long
    for h in horizons:
        jobs = [(a.seed, i, h, True) for i in range(a.cases)]
        with ProcessPoolExecutor(a.workers) as ex:
            rows = list(ex.map(_pipeline_job, jobs))
        per = collections.defaultdict(list)
        for r in rows:
            per[r["mission"]].append(r["ok"])
        ok = sum(r["ok"] for r in rows)
        lo, hi = wilson(ok, len(rows))
        parts = ", ".join(f"{m} {sum(v)}/{len(v)}" for m, v in sorted(per.items()))
        walls = [r["wall"] for r in rows]
        lines.append(f"| {h:g} | {ok}/{len(rows)} = {100 * ok / len(rows):.1f} % "
                     f"({lo:.0f}-{hi:.0f}) | {parts} | {_pct(walls, 50):.1f} / "
                     f"{_pct(walls, 90):.1f} |")
        failed.extend(f"scenario {r['i']} ({r['mission']}, {h:g} orbits): {r['why'][:160]}"
                      for r in rows if not r["ok"] and r["mission"] != "ducking")
        sols = [r for r in rows if r["sol"] is not None][:a.mc_plans]
        for j, r in enumerate(sols):
            k, n = truth_mc(r["sol"], a.draws, 5000 + j, missed=True)
            mc_rows.append((h, k, n))
            if k:
                detail.append(f"scenario {r['i']} ({r['mission']}, "
                              f"{', '.join(r['sol'].plan.b_seq)}): {k} of {n:,} draws")
    wall = time.perf_counter() - t0
    mc = collections.defaultdict(lambda: [0, 0, 0])
    for h, k, n in mc_rows:
        mc[h][0] += 1
        mc[h][1] += k
        mc[h][2] += n
    mc_lines = [f"| {h:g} | {v[0]} | {v[1]} / {v[2]:,} |" for h, v in sorted(mc.items())]
    return "\n".join([
        "## Passive safety for a day: the learned stages end to end "
        "(`benchmarks/bench_horizon.py --part pipeline`)", "",
        f"Recorded {today()} on {machine()}; {a.workers} worker processes; {wall:.0f} s.",
        "", f"Command: `OMP_NUM_THREADS=1 python -m benchmarks.bench_horizon --part pipeline "
        f"--cases {a.cases} --horizons {a.horizons} --seed {a.seed} --draws {a.draws} "
        f"--mc-plans {a.mc_plans} --record`", "",
        f"The shipped learned stages (`plan`'s pipeline, K = 8, waypoint regions, "
        f"--missed-burn-safe) on {a.cases} scenarios of seed {a.seed}; success = converged "
        "and verified with the nonlinear truth.", "",
        "| horizon [orbits] | success (95 % CI) | by mission | plan wall median / p90 [s] |",
        "|---|---|---|---|", *lines, "",
        f"Nonlinear-truth Monte Carlo of converged plans ({a.draws} draws per burn, after "
        "each burn and with each burn missed, 3-D range at 100 epochs per orbit):", "",
        "| horizon [orbits] | plans | keep-out entries / draws |", "|---|---|---|", *mc_lines,
        *(["", "Plans with entries: " + "; ".join(detail) + "."] if detail else []),
        *(["", "Failures other than ducking (no ducking plan can be passively safe for a "
           "day: docs/CONCEPTS.md): " + "; ".join(failed) + "."] if failed else [])])


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--part", choices=("table", "pipeline"), default="table")
    ap.add_argument("--cases", type=int, default=40)
    ap.add_argument("--horizons", default="1,3,8,16")
    ap.add_argument("--seed", type=int, default=SEED)
    ap.add_argument("--draws", type=int, default=500)
    ap.add_argument("--mc-plans", type=int, default=5)
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--record", action="store_true")
    a = ap.parse_args()
    text = part_table(a) if a.part == "table" else part_pipeline(a)
    print(text)
    if a.record:
        record("bench_horizon" if a.part == "table" else "bench_horizon_pipeline", text)


if __name__ == "__main__":
    main()
