"""The table of docs/RESULTS.md, "Closed loop": a plan flown by `intentguide simulate`'s
library (`sim.simulate`) with re-planning and open loop, then with each of its burns missed
in turn; the figure of the re-planning case is copied to docs/figures/closed_loop.png.

    OMP_NUM_THREADS=1 .venv/bin/python -m benchmarks.closed_loop PLANDIR --runs 1000 \
        --missed-runs 100 --pinned-runs 100 --workers 2 --seed 0 [--out DIR] [--record]

PLANDIR: `intentguide plan --scenario default --missed-burn-safe --out PLANDIR`. Each case
writes its simulation.json, simulation_runs.parquet and figure under --out (default
PLANDIR/closed_loop/CASE). With --record, the section between <!-- closed_loop:start -->
and <!-- closed_loop:end --> of docs/RESULTS.md is replaced (or appended).
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import time
from pathlib import Path

os.environ.setdefault("OMP_NUM_THREADS", "1")  # before numpy is imported

from benchmarks._record import machine, record, today  # noqa: E402
from intentguide.gitinfo import code_version  # noqa: E402
from intentguide.scp.trajectory import Trajectory  # noqa: E402
from intentguide.sim import SimSettings, flown_plan, simulate, write_simulation  # noqa: E402

RESULTS_MD = Path(__file__).resolve().parents[1] / "docs" / "RESULTS.md"
FIGURE = RESULTS_MD.parent / "figures" / "closed_loop.png"
SECTION = "closed_loop"


def _row(name: str, doc: dict) -> str:
    r = doc["rates"]
    koz, dom = r["koz_entry"], r["terminal_in_domain"]
    rs = doc["resolve_s"]
    res = (f"{1e3 * rs['median']:.0f} / {1e3 * rs['p90']:.0f}" if rs["median"] is not None
           else "-")
    dv = doc["dv_mps"]
    rel = 100 * (dv["median"] / dv["nominal"] - 1)
    return (f"| {name} | {doc['runs']} | {doc['koz_entries']} "
            f"[{100 * koz['ci'][0]:.2g}, {100 * koz['ci'][1]:.2g}] % | "
            f"{100 * dom['p']:.1f} % [{100 * dom['ci'][0]:.1f}, {100 * dom['ci'][1]:.1f}] | "
            f"{dv['median']:.4f} ({rel:+.1f} %) | {dv['p95']:.4f} | "
            f"{doc['terminal_error_m']['median']:.2f} / "
            f"{doc['terminal_plan_error_m']['median']:.2f} | {doc['min_range_m']['min']:.1f} | "
            f"{res} | {doc['resolve_failures']} |")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("plan_dir", type=Path)
    ap.add_argument("--runs", type=int, default=1000)
    ap.add_argument("--missed-runs", type=int, default=100)
    ap.add_argument("--pinned-runs", type=int, default=100)
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--out", type=Path, default=None)
    ap.add_argument("--record", action="store_true")
    args = ap.parse_args()
    out = args.out or args.plan_dir / "closed_loop"
    flown = flown_plan(Trajectory.from_json(json.loads(
        (args.plan_dir / "trajectory.json").read_text())))
    load = os.getloadavg()
    rows, walls = [], {}
    cases = [("re-planning at every burn", "every-burn", args.runs, None, "domains"),
             ("re-planning, waypoints pinned (`--replan-waypoints pinned`)", "every-burn",
              args.pinned_runs, None, "pinned"),
             ("open loop (`--replan none`)", "none", args.runs, None, "domains")]
    for k in range(len(flown.burn_nodes)):
        cases.append((f"burn {k} missed, re-planning", "every-burn", args.missed_runs, k,
                      "domains"))
    missed_open = []
    for name, replan, runs, missed, wps in cases:
        t0 = time.perf_counter()
        sim = simulate(flown, SimSettings(replan=replan, missed_burn=missed,
                                          replan_waypoints=wps), runs,
                       args.seed, workers=args.workers)
        tag = (f"missed{missed}" if missed is not None else
               replan if wps == "domains" else "pinned")
        doc, _ = write_simulation(sim, out / tag, figure=missed is None)
        walls[tag] = time.perf_counter() - t0
        rows.append(_row(name, doc))
        print(rows[-1], f"({walls[tag]:.0f} s)", flush=True)
        if missed is not None:
            missed_open.append(doc)
    FIGURE.parent.mkdir(parents=True, exist_ok=True)
    shutil.copyfile(out / "every-burn" / "simulation.png", FIGURE)
    total_missed = sum(d["koz_entries"] for d in missed_open)
    body = "\n".join([
        "## Closed loop: the plan flown with re-planning (`intentguide simulate`)",
        "",
        f"- Command: `OMP_NUM_THREADS=1 .venv/bin/python -m benchmarks.closed_loop PLANDIR "
        f"--runs {args.runs} --missed-runs {args.missed_runs} --pinned-runs "
        f"{args.pinned_runs} --workers {args.workers} "
        f"--seed {args.seed} --record`, PLANDIR = `intentguide plan --scenario default "
        f"--missed-burn-safe --out PLANDIR`; one case is `intentguide simulate PLANDIR "
        f"--runs {args.runs} --seed {args.seed}` (add `--replan none`, `--missed-burn K`).",
        f"- Code {code_version()}, {today()}; machine: {machine()}; load average before the "
        f"run {load[0]:.2f} / {load[1]:.2f} / {load[2]:.2f} (a shared machine: the re-solve "
        f"times are wall-clock under that load).",
        f"- Plan: {' -> '.join(flown.plan.b_seq) if flown.plan else '?'}, "
        f"{flown.t_s[-1] / 3600:.2f} h, {len(flown.burn_nodes)} burns, nominal delta-v "
        f"{flown.fuel_mps:.4f} m/s, passive safety {flown.scenario.drift_orbits:g} orbit, "
        f"missed burns certified: {flown.scp.missed_burn_safe}.",
        "- Errors: the scenario's navigation model (std rho s, s = beta 1e-3 [0.1, 4, 2, 2, "
        "2, 2]) at every estimate, Gates execution errors on every burn, truth in the "
        "nonlinear J2 model; the target domain: the last waypoint's box within 5 m.",
        "- Columns: keep-out entries = runs that entered the zone [95 % Clopper-Pearson "
        "interval of the rate]; in target domain [95 % interval]; delta-v executed, median "
        "(against the nominal) and p95 [m/s]; terminal qnsROE error median [m], against the "
        "nominal plan's final waypoint (re-planning to the waypoint domains moves the final "
        "waypoint inside its domain box, so the arrival is judged by the target-domain "
        "column) / against the final state of the run's last plan; smallest "
        "true range of all runs [m]; re-solve wall time median / p90 [ms]; failed "
        "re-solves.",
        "",
        "| case | runs | keep-out entries | in target domain | delta-v median | delta-v p95 "
        "| terminal error [m] (nominal / last plan) | min range [m] | re-solve [ms] | failures |",
        "|---|---|---|---|---|---|---|---|---|---|",
        *rows,
        "",
        f"Missed burns, every index in turn with re-planning: {total_missed} keep-out "
        f"entries in {sum(d['runs'] for d in missed_open)} runs.",
        "",
        "![Closed loop: range envelopes and waypoint dispersion](figures/closed_loop.png)",
        "",
        "Wall time per case [s]: " + ", ".join(f"{k} {v:.0f}" for k, v in walls.items()),
    ])
    print(body)
    if args.record:
        record(SECTION, body, RESULTS_MD)


if __name__ == "__main__":
    main()
