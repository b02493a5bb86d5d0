"""SCP benchmark (the safe trajectory optimizer).

On heuristic cases from a fixed seed (all three missions), one core: success rate, median
and p90 wall time per full solve, iterations, fuel, time split between linearisation and
conic solves; side by side in the same run with the same algorithm on cvxpy, (a) rebuilding
the cvxpy problem every SCP iteration (the baseline) and (b) cvxpy DPP parameters. With
--verify, every converged solution of the default backend is checked by scp.verify
(finer drift grid, nonlinear truth, Monte Carlo). The same run reports the default
backend without the dense check-and-tighten pass (the cost of the dense guarantee).

Passive-safety sections (each recorded in its own block of docs/BENCHMARKS.md):
--horizons 1,2,3,5: SCP success, fuel and time for each passive-safety horizon on the same
cases; --mc-timing: the safety report's Monte Carlo time per plan against the draws N.

    OMP_NUM_THREADS=1 .venv/bin/python -m benchmarks.bench_scp --cases 200 --verify --record
    OMP_NUM_THREADS=1 .venv/bin/python -m benchmarks.bench_scp --cases 200 \
        --horizons 1,2,3,5 --record
    OMP_NUM_THREADS=1 .venv/bin/python -m benchmarks.bench_scp --cases 40 --mc-timing --record
"""

from __future__ import annotations

import argparse
import collections
import os
import sys
import time

import numpy as np

from benchmarks._record import machine, record, today
from intentguide.eval.e2e import wilson
from intentguide.metrics.trajectory import measure
from intentguide.scenario.heuristics import heuristic_plan, heuristic_waypoints
from intentguide.scenario.sampling import sample_scenario
from intentguide.scp.api import solve, transfer_problem
from intentguide.scp.solver import SCPSettings, SCPSolver

SEED = 20261213
DEFAULT_BACKENDS = "clarabel,cvxpy-rebuild,cvxpy-dpp"


def cases(n: int, seed: int = SEED):
    for i in range(n):
        sc = sample_scenario(seed, i)
        rng = np.random.default_rng([seed, i, 1])
        pl = heuristic_plan(sc, rng)
        yield i, sc, pl, heuristic_waypoints(sc, pl, rng)


def load() -> str:
    return "load average " + " / ".join(f"{v:.1f}" for v in os.getloadavg())


def run_backend(items, backend: str, drift_orbits: float = 1.0, dense: bool = True
                ) -> list[dict]:
    out = []
    for i, sc, _pl, wp in items:
        p = transfer_problem(sc, wp)
        p.drift_orbits = drift_orbits
        t0 = time.perf_counter()
        # the paper's problem (its safety row, pinned waypoints), as recorded
        res = SCPSolver(p, SCPSettings(backend=backend, dense_check=dense,
                                       safety_model="paper")).solve()
        wall = time.perf_counter() - t0
        out.append({"i": i, "mission": sc.mission, "status": res.status, "wall": wall,
                    "it": res.iterations, "fuel": res.fuel_mps, "lin": res.time_linearize_s,
                    "conic": res.time_conic_s, "diag": res.diagnosis,
                    "warm_safe": res.warm_start_safe, "dense": res.time_dense_s,
                    "tight": res.dense_tightened})
    return out


def pct(a, q):
    return float(np.percentile(np.asarray(a, float), q)) if len(a) else float("nan")


def summary(rows: list[dict]) -> dict:
    wall = [r["wall"] for r in rows]
    it = [r["it"] for r in rows if r["it"] > 0] or [0]   # cases that ran the SCP loop
    ok = [r for r in rows if r["status"] == "converged"]
    tot = sum(wall)
    return {"n": len(rows), "success": len(ok) / len(rows), "median_ms": 1e3 * pct(wall, 50),
            "p10_ms": 1e3 * pct(wall, 10), "p90_ms": 1e3 * pct(wall, 90),
            "max_ms": 1e3 * max(wall), "it_median": pct(it, 50), "it_p90": pct(it, 90),
            "fuel_median": pct([r["fuel"] for r in ok], 50),
            "lin_share": sum(r["lin"] for r in rows) / tot,
            "conic_share": sum(r["conic"] for r in rows) / tot,
            "warm_safe": sum(r["warm_safe"] for r in rows) / len(rows)}


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--cases", type=int, default=200)
    ap.add_argument("--seed", type=int, default=SEED)
    ap.add_argument("--backends", default=DEFAULT_BACKENDS)
    ap.add_argument("--verify", action="store_true")
    ap.add_argument("--mc", type=int, default=2000)
    ap.add_argument("--record", action="store_true")
    ap.add_argument("--horizons", default="", help="e.g. 1,2,3,5: the horizon table only")
    ap.add_argument("--mc-timing", action="store_true", help="Monte Carlo time per plan only")
    args = ap.parse_args()
    items = list(cases(args.cases, args.seed))
    if args.horizons:
        return horizon_table(items, [float(h) for h in args.horizons.split(",")], args)
    if args.mc_timing:
        return mc_timing(items, args)
    # warm the per-chief drift-grid cache and imports so no backend pays them
    for _i, sc, _pl, wp in items[:20]:
        SCPSolver(transfer_problem(sc, wp)).solve()
    results = {}
    t0 = time.perf_counter()
    nodense = run_backend(items, "clarabel", dense=False)
    print(f"clarabel without dense pass: {time.perf_counter() - t0:.1f} s", file=sys.stderr)
    for b in args.backends.split(","):
        t0 = time.perf_counter()
        results[b] = run_backend(items, b)
        print(f"{b}: {time.perf_counter() - t0:.1f} s", file=sys.stderr)
    S = {b: summary(r) for b, r in results.items()}
    base = "clarabel"
    lines = [f"Command: `OMP_NUM_THREADS=1 .venv/bin/python -m benchmarks.bench_scp --cases "
             f"{args.cases}"
             f"{'' if args.backends == DEFAULT_BACKENDS else ' --backends ' + args.backends}"
             f"{' --verify' if args.verify else ''}"
             f"{f' --mc {args.mc}' if args.verify else ''} --record` "
             f"(seed {args.seed}, heuristic plans and waypoints, all three missions)",
             f"Machine: {machine()}. Date: {today()}. At the start: {load()} (the 2 cores "
             "are shared; times scale with the load).", "",
             "| backend | success | median ms | p10-p90 ms | max ms | SCP iterations median / p90 "
             "| median fuel m/s | linearise share | conic share |",
             "|---|---|---|---|---|---|---|---|---|"]
    for b, s in S.items():
        lines.append(f"| {b} | {100 * s['success']:.1f} % | {s['median_ms']:.1f} | "
                     f"{s['p10_ms']:.1f}-{s['p90_ms']:.1f} | {s['max_ms']:.0f} | "
                     f"{s['it_median']:.0f} / {s['it_p90']:.0f} | {s['fuel_median']:.4f} | "
                     f"{100 * s['lin_share']:.0f} % | {100 * s['conic_share']:.0f} % |")
    nd = summary(nodense)
    lines.append(f"| clarabel, dense pass off | {100 * nd['success']:.1f} % | "
                 f"{nd['median_ms']:.1f} | {nd['p10_ms']:.1f}-{nd['p90_ms']:.1f} | "
                 f"{nd['max_ms']:.0f} | {nd['it_median']:.0f} / {nd['it_p90']:.0f} | "
                 f"{nd['fuel_median']:.4f} | {100 * nd['lin_share']:.0f} % | "
                 f"{100 * nd['conic_share']:.0f} % |")
    lines.append("")
    tight = sum(r["tight"] for r in results[base])
    dense_share = sum(r["dense"] for r in results[base]) / sum(r["wall"] for r in results[base])
    lines.append(f"The dense guarantee: the clarabel row includes the dense "
                 f"check-and-tighten pass ({100 * dense_share:.0f} % of its time; "
                 f"{tight} of {len(items)} cases needed tightening rounds); the row "
                 f"'dense pass off' is the same solver without it (tau = 0 and the "
                 f"time-based process noise included in both). Median time ratio "
                 f"{S[base]['median_ms'] / nd['median_ms']:.2f}x, success "
                 f"{100 * S[base]['success']:.1f} % vs {100 * nd['success']:.1f} %.")
    lines.append("")
    lines.append(f"Solved at the convex warm start (no SCP iteration): "
                 f"{100 * S[base]['warm_safe']:.0f} % of cases; iterations are counted over "
                 f"the cases that ran the SCP loop.")
    for b in results:
        if b == base:
            continue
        a, c = results[base], results[b]
        same = sum(x["status"] == y["status"] for x, y in zip(a, c, strict=True))
        both = [(x, y) for x, y in zip(a, c, strict=True)
                if x["status"] == y["status"] == "converged"]
        fuel_ok = sum(abs(x["fuel"] - y["fuel"]) <= 1e-3 * max(y["fuel"], 1e-9) for x, y in both)
        speed = np.median([y["wall"] / x["wall"] for x, y in zip(a, c, strict=True)])
        lines.append(f"- vs {b}: same status on {same}/{len(a)} cases; fuel within 0.1 % on "
                     f"{fuel_ok}/{len(both)} jointly converged; speed-up: ratio of medians "
                     f"{S[b]['median_ms'] / S[base]['median_ms']:.1f}x, median per-case ratio "
                     f"{speed:.1f}x, p90 ratio {S[b]['p90_ms'] / S[base]['p90_ms']:.1f}x.")
    fails = [r for r in results[base] if r["status"] != "converged"]
    kinds = collections.Counter(
        ("proven infeasible: a pinned state's drift enters the KOZ"
         if "< r_koz" in r["diag"] else
         "proven infeasible: pinned state inside r_koz + 3 sigma at the smallest covariance")
        if r["diag"].startswith("structurally") else
        r["status"] + ": " + r["diag"][:60] for r in fails)
    proven = sum(r["diag"].startswith("structurally") for r in fails)
    lines.append("")
    lines.append(f"Failures of {base} ({len(fails)}), by diagnosis: "
                 + ("; ".join(f"{k}: {v}" for k, v in kinds.most_common()) or "none") + ".")
    n_conv = len(results[base]) - len(fails)
    lo, hi = wilson(n_conv, len(results[base]))
    lines.append(f"Success of {base}: {n_conv}/{len(results[base])} = "
                 f"{100 * n_conv / len(results[base]):.1f} %, 95 % Wilson interval "
                 f"[{lo:.1f}, {hi:.1f}] % (the target 90 % is a rate of the "
                 "heuristic's distribution; 200 cases measure it to about +-4.5 points).")
    lines.append(f"Cases without a proof of infeasibility: {len(results[base]) - proven}; "
                 f"converged: {n_conv} ({100 * n_conv / max(len(results[base]) - proven, 1):.1f}"
                 " %). The proof (`SCPSolver.pinned_certificate`): the post-impulse state one "
                 "step before a waypoint is pinned, an impulse does not move the position that "
                 "scales the navigation covariance, and the execution covariance is smallest at "
                 "zero impulse, so c(z, u = 0) > 0 means no solver can satisfy the constraint.")
    by_m = collections.defaultdict(list)
    for r in results[base]:
        by_m[r["mission"]].append(r["status"] == "converged")
    lines.append("Success by mission: " + ", ".join(
        f"{m} {100 * np.mean(v):.1f} % (n={len(v)})" for m, v in sorted(by_m.items())) + ".")
    if args.verify:
        from intentguide.pipeline.run import verify_measured
        n_ok = n_pass = 0
        worst_mc = 0.0
        failed = collections.Counter()
        t0 = time.perf_counter()
        for (i, sc, pl, wp), r in zip(items, results[base], strict=True):
            if r["status"] != "converged":
                continue
            rep = verify_measured(measure(solve(sc, wp, pl)), mc=args.mc, seed=i)
            n_ok += 1
            n_pass += rep.passed
            for c in rep.checks:
                if not c.passed:
                    failed[c.name] += 1
                if c.name.startswith("Monte Carlo"):
                    worst_mc = max(worst_mc, c.value)
        lines.append("")
        lines.append(f"Verification (`intentguide verify --mc {args.mc}` on every converged "
                     f"solution): {n_pass}/{n_ok} pass ({time.perf_counter() - t0:.0f} s). "
                     f"Worst per-node Monte-Carlo violation probability {worst_mc:.2e} "
                     f"(design risk 1.35e-03 per drift sample). Failed checks: "
                     + (", ".join(f"{k} x{v}" for k, v in failed.items()) or "none") + ".")
    body = "## SCP solver (bench_scp.py)\n\n" + "\n".join(lines)
    print(body)
    if args.record:
        record("bench_scp", body)


def horizon_table(items, horizons: list[float], args) -> None:
    """SCP success, fuel and time per passive-safety horizon, the same cases for each."""
    for _i, sc, _pl, wp in items[:10]:            # warm imports and grid caches
        SCPSolver(transfer_problem(sc, wp)).solve()
    lines = [f"Command: `OMP_NUM_THREADS=1 .venv/bin/python -m benchmarks.bench_scp --cases "
             f"{args.cases} --horizons {args.horizons} --record` (seed {args.seed}, "
             "heuristic plans and waypoints, backend clarabel, dense pass on)",
             f"Machine: {machine()}. Date: {today()}. At the start: {load()}.", "",
             "| horizon [orbits] | optimizer samples | success | 95 % Wilson | median fuel "
             "m/s (all converged) | median ms | p90 ms | max ms | tightened | wall s |",
             "|---|---|---|---|---|---|---|---|---|---|"]
    conv_sets = {}
    proven = {}
    for h in horizons:
        t0 = time.perf_counter()
        rows = run_backend(items, "clarabel", drift_orbits=h)
        wall = time.perf_counter() - t0
        s = summary(rows)
        n_ok = sum(r["status"] == "converged" for r in rows)
        lo, hi = wilson(n_ok, len(rows))
        conv_sets[h] = {r["i"]: r["fuel"] for r in rows if r["status"] == "converged"}
        proven[h] = {r["i"] for r in rows if r["diag"].startswith("structurally")}
        lines.append(f"| {h:g} | {int(np.ceil(50 * h)) + 1} | {100 * s['success']:.1f} % | "
                     f"[{lo:.1f}, {hi:.1f}] % | {s['fuel_median']:.4f} | "
                     f"{s['median_ms']:.1f} | {s['p90_ms']:.1f} | {s['max_ms']:.0f} | "
                     f"{sum(r['tight'] for r in rows)} | {wall:.0f} |")
        print(lines[-1], file=sys.stderr)
    common = set.intersection(*[set(v) for v in conv_sets.values()])
    h0 = horizons[0]
    lines.append("")
    lines.append(f"Cases converged at every horizon: {len(common)}; their median fuel: "
                 + ", ".join(f"{h:g} orbit(s) {np.median([conv_sets[h][i] for i in common]):.4f}"
                             f" m/s" for h in horizons) + " (fuel rises with the horizon: "
                 "longer drifts and a process-noise covariance growing as tau^3 along-track "
                 "ask for larger separations).")
    lost = set(conv_sets[h0]) - set(conv_sets[horizons[-1]])
    lines.append(f"Cases converged at {h0:g} orbit but not at {horizons[-1]:g}: {len(lost)}, "
                 f"of which {len(lost & proven[horizons[-1]])} are proven infeasible before "
                 "any solve (a waypoint-pinned state whose own drift is not passively safe "
                 "for that long). Proven infeasible per horizon: " + ", ".join(
                     f"{h:g}: {len(proven[h])}" for h in horizons) + ".")
    body = "## SCP passive-safety horizon (bench_scp.py --horizons)\n\n" + "\n".join(lines)
    print(body)
    if args.record:
        record("bench_scp_horizon", body)


def mc_timing(items, args) -> None:
    """Safety report time per plan: linear arcs, truth arcs, Monte Carlo for N draws."""
    from intentguide.metrics.trajectory import solution_trajectory
    from intentguide.scp.certify import trajectory_safety
    trajs = []
    for _i, sc, pl, wp in items:
        sol = solve(sc, wp, pl)
        if sol.status == "converged":
            trajs.append(solution_trajectory(sol))
    trajectory_safety(trajs[0], mc=10)            # imports, caches
    ns = (0, 100, 200, 500, 1000, 2000)
    rows = {n: [] for n in ns}
    truth_s, lin_s, burns = [], [], []
    for traj in trajs:
        for n in ns:
            rep = trajectory_safety(traj, mc=n, seed=1, truth=(n == 0))
            rows[n].append(rep.timing_s["monte_carlo"])
            if n == 0:
                truth_s.append(rep.timing_s["truth"])
                lin_s.append(rep.timing_s["linear"])
                burns.append(rep.n_burns)
    lines = [f"Command: `OMP_NUM_THREADS=1 .venv/bin/python -m benchmarks.bench_scp --cases "
             f"{args.cases} --mc-timing --record` ({len(trajs)} converged plans of seed "
             f"{args.seed}, 1-orbit horizon, median {np.median(burns):.0f} burns per plan)",
             f"Machine: {machine()}. Date: {today()}. At the start: {load()}.", "",
             "| Monte Carlo draws per burn N | median s per plan | p90 s per plan |",
             "|---|---|---|"]
    for n in ns[1:]:
        lines.append(f"| {n} | {np.median(rows[n]):.3f} | {pct(rows[n], 90):.3f} |")
    lines.append("")
    lines.append(f"Rest of the report per plan: linear arcs and the dense chance-constraint "
                 f"grid {np.median(lin_s):.3f} s median, nonlinear truth arcs (after every "
                 f"burn and every missed burn) {np.median(truth_s):.3f} s median.")
    per_draw = np.median([r / n for n in ns[1:] for r in rows[n]])
    lines.append(f"Monte Carlo cost {1e3 * per_draw:.2f} ms per draw per plan (median): "
                 f"N = {int(0.3 / per_draw)} fits 0.3 s at this load.")
    body = "## Safety report: Monte Carlo time per plan (bench_scp.py --mc-timing)\n\n" + \
        "\n".join(lines)
    print(body)
    if args.record:
        record("bench_safety_mc", body)


if __name__ == "__main__":
    main()
