"""Does the reasoning label depend on the chief's argument of latitude?

The paper's prompt states x0 (qnsROE), r_koz, beta and the intent, not where the chief is
on its orbit. The ROE fix the chaser's relative orbit; the chief's mean argument of
latitude u0 = omega + M fixes where on it the chaser is at t0 in RTN, hence every node's
range (observation, margin) and the approach geometry. This script takes the first --n
scenarios of a grid-labelled reasoning dataset, shifts only the chief's mean anomaly by
each of --shifts degrees, solves the same admissible grid (`scenario.admissibility.tf_grid`,
the dataset's N values per sequence) through the shipped neural waypointer and the SCP,
and counts over every (scenario, intent) how often the strict-best label differs from the
dataset's (per top priority). A label that moves with u0 alone cannot be learned from a
prompt that omits it: the reason for prompt layout 2 (`learning.reasoning.prompt`).

    OMP_NUM_THREADS=1 .venv/bin/python -m benchmarks.label_phase --data data/reasoning \\
        --n 30 --record
"""

from __future__ import annotations

import argparse
import itertools
import os
import time
from pathlib import Path

from benchmarks._record import machine, record, today
from intentguide.data.case import solve_case
from intentguide.data.reasoning import candidates_of, read_rollouts, scenario_from_row
from intentguide.decision.select import scored, strict_best
from intentguide.learning.waypoints import load_neural_waypointer
from intentguide.scenario.admissibility import tf_grid
from intentguide.schemas import PLAN_SCHEMA, Plan
from intentguide.vocab import METRICS

RESULTS = Path(__file__).resolve().parents[1] / "docs" / "RESULTS.md"


def grid_outcomes(scenario, per_sequence: int, waypointer) -> list[dict]:
    out = []
    for spec, n in tf_grid(scenario, per_sequence):
        plan = Plan.model_validate({"schema": PLAN_SCHEMA, "tf_s": n * scenario.dt_s,
                                    "b_seq": list(spec.b_seq), "reasoning": "",
                                    "source": "heuristic"})
        r = solve_case(scenario, plan, waypointer.waypoints)
        out.append({"b_seq": list(spec.b_seq), "tf_s": plan.tf_s, "status": r.status,
                    "metrics": r.metrics})
    return out


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--data", default="data/reasoning")
    ap.add_argument("--n", type=int, default=30)
    ap.add_argument("--shifts", default="90,180,270", help="mean-anomaly shifts [deg]")
    ap.add_argument("--record", action="store_true")
    args = ap.parse_args()
    table, man = read_rollouts(Path(args.data) / "rollouts")
    cfg = man["config"]
    if cfg.get("candidate_set") != "grid":
        raise SystemExit(f"{args.data}: not a grid-labelled dataset")
    shifts = [float(s) for s in args.shifts.split(",")]
    wp = load_neural_waypointer(None)
    rows = [r for r in table.to_pylist() if r["index"] < args.n]
    t0 = time.perf_counter()
    moved = {m: [0, 0] for m in METRICS}      # top priority -> [label moved, pairs]
    any_moved = {m: [0, 0] for m in METRICS}  # ... moved for at least one shift
    for row in rows:
        base = candidates_of(row)
        shifted = []
        for s in shifts:
            r2 = {**row, "chief_mean_anomaly_deg": (row["chief_mean_anomaly_deg"] + s) % 360}
            shifted.append(grid_outcomes(scenario_from_row(r2), cfg["tf_grid"], wp))
        for intent in itertools.permutations(METRICS):
            a = strict_best(scored(base), intent)
            if a is None:
                continue
            key = (tuple(base[a]["b_seq"]), base[a]["tf_s"])
            got = []
            for cands in shifted:
                b = strict_best(scored(cands), intent)
                got.append(b is None or (tuple(cands[b]["b_seq"]), cands[b]["tf_s"]) != key)
            moved[intent[0]][0] += sum(got)
            moved[intent[0]][1] += len(got)
            any_moved[intent[0]][0] += any(got)
            any_moved[intent[0]][1] += 1
    wall = time.perf_counter() - t0
    tot = [sum(v[i] for v in moved.values()) for i in (0, 1)]
    tot_any = [sum(v[i] for v in any_moved.values()) for i in (0, 1)]
    lines = [
        f"{today()}; `python -m benchmarks.label_phase --data {args.data} --n {args.n} "
        f"--shifts {args.shifts}`; {machine()}; {wall:.0f} s, load average "
        f"{' '.join(f'{v:.2f}' for v in os.getloadavg())}.", "",
        f"{len(rows)} scenarios of the dataset (grid of {cfg['tf_grid']} t_f values per "
        f"sequence, shipped neural waypointer); only the chief's mean anomaly shifted by "
        f"{', '.join(f'{s:g}' for s in shifts)} deg; same x0 (ROE), r_koz, beta, mission.", "",
        "| top priority | label differs (pairs x shifts) | label differs for some shift "
        "(pairs) |", "|---|---|---|"]
    for m in METRICS:
        a, b = moved[m], any_moved[m]
        lines.append(f"| {m} | {a[0]} / {a[1]} ({100 * a[0] / max(a[1], 1):.0f} %) | "
                     f"{b[0]} / {b[1]} ({100 * b[0] / max(b[1], 1):.0f} %) |")
    lines.append(f"| all | {tot[0]} / {tot[1]} ({100 * tot[0] / max(tot[1], 1):.0f} %) | "
                 f"{tot_any[0]} / {tot_any[1]} ({100 * tot_any[0] / max(tot_any[1], 1):.0f} %) |")
    body = "\n".join(lines)
    print(body)
    if args.record:
        record("label-phase", "## Reasoning labels: do they depend on the chief's "
               "argument of latitude? (`benchmarks/label_phase.py`)\n\n" + body, RESULTS)


if __name__ == "__main__":
    main()
