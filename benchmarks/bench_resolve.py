"""Timing of the closed loop's re-solve (`sim.replan.Replanner`): the remaining plan of a
flown plan re-solved from a navigation estimate, as `intentguide simulate` does at each
burn, with the solver of the shape reused (`SCPSolver.restart`) against a new solver per
re-solve, both warm-started from the previous plan carried to the estimate.

    OMP_NUM_THREADS=1 .venv/bin/python -m benchmarks.bench_resolve PLANDIR [--draws 10] [--record]

For every node of the plan where `simulate` re-solves without faults (each burn and the
correction MIN_RESOLVE_STEPS before each waypoint, where the next waypoint is at least
MIN_RESOLVE_STEPS away), `--draws` estimates x_j + N(0, diag((rho s)^2)) (seeded) are
re-solved; median and p10-p90 per node and over all, in milliseconds. With --record, the
section between <!-- bench_resolve:start --> and <!-- bench_resolve:end --> of
docs/BENCHMARKS.md is replaced (or appended).
"""

from __future__ import annotations

import argparse
import json
import os
import time
from pathlib import Path

os.environ.setdefault("OMP_NUM_THREADS", "1")  # before numpy is imported

import numpy as np  # noqa: E402

from benchmarks._record import machine, record, today  # noqa: E402
from intentguide.astro.stm import rtn_map  # noqa: E402
from intentguide.safety.covariance import nav_std_coeffs  # noqa: E402
from intentguide.scp.trajectory import Trajectory  # noqa: E402
from intentguide.sim import flown_plan  # noqa: E402
from intentguide.sim.replan import Replanner, carried_reference  # noqa: E402
from intentguide.sim.settings import BURN_MIN_MPS, MIN_RESOLVE_STEPS  # noqa: E402

SECTION = "bench_resolve"
COMMAND = ("OMP_NUM_THREADS=1 .venv/bin/python -m benchmarks.bench_resolve PLANDIR "
           "--record")


def resolve_nodes(flown) -> list[int]:
    """The nodes where a run without faults re-solves (sim.loop, step 2)."""
    out = []
    for j in range(flown.N):
        nxt = next(n for n in flown.wp_nodes if n > j)
        burn = np.linalg.norm(flown.u_mps[j]) >= BURN_MIN_MPS
        if (burn or nxt - j == MIN_RESOLVE_STEPS) and nxt - j >= MIN_RESOLVE_STEPS:
            out.append(j)
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("plan_dir", type=Path)
    ap.add_argument("--draws", type=int, default=10)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--record", action="store_true")
    args = ap.parse_args()
    flown = flown_plan(Trajectory.from_json(json.loads(
        (args.plan_dir / "trajectory.json").read_text())))
    rng = np.random.default_rng(args.seed)
    nodes = resolve_nodes(flown)
    s = nav_std_coeffs(flown.scenario.beta)
    load = os.getloadavg()
    times: dict[str, dict[int, list[float]]] = {"reused": {}, "new": {}}
    status: dict[str, int] = {}
    for mode in ("reused", "new"):
        planner = Replanner(flown)
        for j in nodes:
            k = next(i for i, n in enumerate(flown.wp_nodes) if n > j)
            rho = np.linalg.norm(rtn_map(flown.chief, flown.t_s[j])[:3] @ flown.x_m[j])
            for _ in range(args.draws):
                x_hat = flown.x_m[j] + rho * s * rng.standard_normal(6)
                if mode == "new":
                    planner = Replanner(flown)
                ref = carried_reference(flown, j, flown.x_m[j:], flown.u_mps[j:], x_hat)
                t0 = time.perf_counter()
                res = planner.resolve(j, flown.wp_nodes[k:], list(range(k, len(flown.wp_nodes))),
                                      x_hat, ref)
                times[mode].setdefault(j, []).append(time.perf_counter() - t0)
                status[res.status] = status.get(res.status, 0) + 1
    rows = []
    for j in nodes:
        a, b = (np.array(times[m][j]) * 1e3 for m in ("reused", "new"))
        rows.append(f"| {j} | {flown.N - j} | {np.median(a):.1f} ({np.percentile(a, 10):.1f}-"
                    f"{np.percentile(a, 90):.1f}) | {np.median(b):.1f} |")
    allr = np.concatenate([times["reused"][j] for j in nodes]) * 1e3
    alln = np.concatenate([times["new"][j] for j in nodes]) * 1e3
    rows.append(f"| all | - | {np.median(allr):.1f} ({np.percentile(allr, 10):.1f}-"
                f"{np.percentile(allr, 90):.1f}) | {np.median(alln):.1f} |")
    body = "\n".join([
        "## Closed-loop re-solve (`benchmarks/bench_resolve.py`)",
        "",
        f"- Command: `{COMMAND}` with PLANDIR = `plan --scenario default --missed-burn-safe` "
        f"(the plan of docs/RESULTS.md, \"Closed loop\")",
        f"- Date: {today()}",
        f"- Machine: {machine()}; load average before the run {load[0]:.2f} / {load[1]:.2f} "
        f"/ {load[2]:.2f} (**a shared machine: 5 agents on 2 cores**, so the times are "
        f"upper bounds)",
        f"- Plan: {flown.N} steps, {len(flown.burn_nodes)} burns; {args.draws} navigation "
        f"estimates per re-solve node (seed {args.seed}); statuses {status}.",
        "- Re-solve: the plan's SCP from the estimate, warm-started from the previous plan "
        "carried to it, the waypoint-region problem directly (`SCPSolver.solve_from`), its "
        "loop and dense check; `reused`: "
        "the solver of the shape built once and restarted, `new`: built per re-solve. "
        "Milliseconds, median (p10-p90).",
        "",
        "| node | steps left | reused [ms] | new [ms] |",
        "|---|---|---|---|",
        *rows,
    ])
    print(body)
    if args.record:
        record(SECTION, body)


if __name__ == "__main__":
    main()
