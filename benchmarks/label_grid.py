"""Is the grid of the reasoning labels fine enough?

The labels of `reasoning-data --labels grid` are the strict lexicographic best over every
admissible sequence x `--tf-grid` (6) t_f values spread evenly over the sequence's N range.
This script solves the first --n scenarios of that dataset again on a finer grid
(--fine values per sequence; with fine - 1 a multiple of coarse - 1 the fine grid holds
every coarse point, so the coarse label is also a fine candidate) through the same
waypointer and SCP, and counts, over every (scenario, intent): how often the fine grid's
strict best is another plan (the label changes), and by how much it beats the coarse
label on the intent's first metric (its unit; "meaningful": by more than the tolerance
of `metrics.ranking.TOLERANCES`).

    OMP_NUM_THREADS=1 .venv/bin/python -m benchmarks.label_grid --data data/reasoning \\
        --n 100 --fine 11 --workers 2 --record
"""

from __future__ import annotations

import argparse
import itertools
import math
import os
import statistics
import time
from functools import partial
from pathlib import Path

from benchmarks._record import machine, record, today
from intentguide.data.reasoning import (
    RolloutsConfig,
    candidates_of,
    generate_rollouts,
    read_rollouts,
)
from intentguide.decision.select import oriented, scored, strict_best
from intentguide.learning.waypoints import load_neural_waypointer
from intentguide.metrics.ranking import TOLERANCES
from intentguide.vocab import METRICS

RESULTS = Path(__file__).resolve().parents[1] / "docs" / "RESULTS.md"
UNITS = {"fuel": "m/s", "time": "s", "observation": "R_o", "safety_margin": "m"}


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--data", default="data/reasoning")
    ap.add_argument("--n", type=int, default=100)
    ap.add_argument("--fine", type=int, default=11)
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--out", default="out/label-grid")
    ap.add_argument("--record", action="store_true")
    args = ap.parse_args()
    coarse_rows, cm = read_rollouts(Path(args.data) / "rollouts")
    cfg = cm["config"]
    if cfg.get("candidate_set") != "grid":
        raise SystemExit(f"{args.data}: not a grid-labelled dataset")
    fine_cfg = RolloutsConfig.model_validate({**cfg, "scenarios": args.n,
                                              "tf_grid": args.fine})
    t0 = time.perf_counter()
    rep = generate_rollouts(args.out, fine_cfg, neural_waypointer=partial(
        load_neural_waypointer, None), workers=args.workers)
    wall = time.perf_counter() - t0
    fine_rows = {r["index"]: r for r in read_rollouts(args.out)[0].to_pylist()}
    coarse = {r["index"]: r for r in coarse_rows.to_pylist() if r["index"] < args.n}
    changed, total, contained = 0, 0, 0
    gain: dict[str, list[float]] = {m: [] for m in METRICS}
    meaningful = 0
    for i, row in coarse.items():
        cc, fc = candidates_of(row), candidates_of(fine_rows[i])
        keys = [(tuple(c["b_seq"]), c["tf_s"]) for c in fc]
        contained += all((tuple(c["b_seq"]), c["tf_s"]) in keys for c in cc)
        for intent in itertools.permutations(METRICS):
            a, b = strict_best(scored(cc), intent), strict_best(scored(fc), intent)
            if a is None or b is None:
                continue
            total += 1
            if (tuple(cc[a]["b_seq"]), cc[a]["tf_s"]) != keys[b]:
                changed += 1
                m = intent[0]
                d = oriented(fc[b]["metrics"], m) - oriented(cc[a]["metrics"], m)
                meaningful += d > TOLERANCES[m]
                if math.isfinite(d):  # inf: the fine grid observes where no coarse plan did
                    gain[m].append(d)
    lines = [
        f"{today()}; `python -m benchmarks.label_grid --data {args.data} --n {args.n} "
        f"--fine {args.fine} --workers {args.workers}`; {machine()}; fine grid solved in "
        f"{wall:.0f} s ({rep.new_items} new scenarios), load average "
        f"{' '.join(f'{v:.2f}' for v in os.getloadavg())}.", "",
        f"Coarse grid: {cfg['tf_grid']} t_f values per sequence (the labels); fine grid: "
        f"{args.fine}; the fine grid holds every coarse point in {contained} of "
        f"{len(coarse)} scenarios.", "",
        "| measure | value |", "|---|---|",
        f"| (scenario, intent) pairs | {total} |",
        f"| label changes on the finer grid | {changed} ({100 * changed / max(total, 1):.1f} %) |",
        f"| of those, first metric better by more than its tolerance | {meaningful} "
        f"({100 * meaningful / max(total, 1):.1f} % of all pairs) |"]
    for m in METRICS:
        if gain[m]:
            lines.append(f"| first metric {m}: median gain when changed [{UNITS[m]}] | "
                         f"{statistics.median(gain[m]):.4g} (n = {len(gain[m])}) |")
    body = "\n".join(lines)
    print(body)
    if args.record:
        record("label-grid", "## Reasoning labels: is a 6-value t_f grid fine enough? "
               "(`benchmarks/label_grid.py`)\n\n" + body, RESULTS)


if __name__ == "__main__":
    main()
