"""Decision latency: propose + evaluate + select in one process, the evaluation over a
warm pool of 2 workers, for several K beside K = 1 (the paper's single answer); and the
`intentguide plan --scenario default` CLI wall time of this tree beside a baseline tree.

Scenarios: `sample_scenario(seed, i)`, i < --n, each with an intent drawn from the 24 by
`np.random.default_rng([seed, i])`. Times are wall clock (time.perf_counter) per
decision, after one warm-up decision; the load average is recorded beside them.

    OMP_NUM_THREADS=1 .venv/bin/python -m benchmarks.bench_decision --record \
        --baseline-src /path/to/baseline/src
"""

from __future__ import annotations

import argparse
import itertools
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from benchmarks._record import machine, record, today
from intentguide.decision.evaluate import DecisionEngine
from intentguide.decision.stage import decide
from intentguide.pipeline import SCPStageSolver, StageEvaluator, make_reasoner, make_waypointer
from intentguide.scenario.sampling import sample_scenario
from intentguide.vocab import METRICS

INTENTS = [list(p) for p in itertools.permutations(METRICS)]
TARGET_MEDIAN_S = 0.5
TARGET_P90_S = 1.5
TARGET_CLI_S = 3.0


def p90(xs: list[float]) -> float:
    return float(np.percentile(xs, 90))


def load() -> str:
    return " ".join(f"{v:.2f}" for v in os.getloadavg())


def bench_k(reasoner, engine, cases, k: int) -> dict:
    decide(*cases[0], reasoner, engine, k)  # warm-up
    tot, prop, ev, answers = [], [], [], []
    for sc, intent in cases:
        t0 = time.perf_counter()
        d = decide(sc, intent, reasoner, engine, k)
        tot.append(time.perf_counter() - t0)
        prop.append(d.timings_s["propose_s"])
        ev.append(d.timings_s["evaluate_s"])
        answers.append(d.answers or 0)
    return {"k": k, "median": statistics.median(tot), "p90": p90(tot),
            "propose": statistics.median(prop), "evaluate": statistics.median(ev),
            "answers": statistics.median(answers)}


def cli_wall(src: str, runs: int) -> list[float]:
    out = []
    env = {**os.environ, "PYTHONPATH": src, "OMP_NUM_THREADS": "1"}
    for _ in range(runs):
        with tempfile.TemporaryDirectory() as d:
            t0 = time.perf_counter()
            subprocess.run([sys.executable, "-c", "from intentguide.cli import main; main()",
                            "plan", "--scenario", "default", "--out", f"{d}/o"], env=env,
                           check=True, capture_output=True)
            out.append(time.perf_counter() - t0)
    return out


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--n", type=int, default=50)
    ap.add_argument("--seed", type=int, default=17)
    ap.add_argument("--ks", default="1,4,8,16")
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--cli-runs", type=int, default=3)
    ap.add_argument("--baseline-src", default=None, help="src/ of a tree to compare the "
                    "CLI wall time with (e.g. the main branch before this change)")
    ap.add_argument("--record", action="store_true")
    args = ap.parse_args()

    cases = []
    for i in range(args.n):
        intent = INTENTS[int(np.random.default_rng([args.seed, i]).integers(24))]
        cases.append((sample_scenario(args.seed, i), intent))
    reasoner = make_reasoner("neural")
    ev = StageEvaluator(make_waypointer("neural"), SCPStageSolver())
    load_before = load()
    with DecisionEngine(ev, args.workers) as engine:
        rows = [bench_k(reasoner, engine, cases, int(k)) for k in args.ks.split(",")]
    load_after = load()
    ok = [r["k"] for r in rows if r["median"] <= TARGET_MEDIAN_S and r["p90"] <= TARGET_P90_S]

    here = str(Path(__file__).resolve().parents[1] / "src")
    cli = {"this tree": cli_wall(here, args.cli_runs)}
    if args.baseline_src:
        cli["baseline"] = cli_wall(args.baseline_src, args.cli_runs)
    load_cli = load()

    lines = [
        "## Decision latency (`benchmarks/bench_decision.py`)", "",
        f"{today()}; {machine()}; load average (1, 5, 15 min) {load_before} before, "
        f"{load_after} after the decisions, {load_cli} after the CLI runs (the machine is "
        "shared: numbers under load).", "",
        f"Propose (neural reasoner, every admissible answer scored) + evaluate (neural "
        f"waypointer + SCP on a warm pool of {args.workers} workers) + select, in process, "
        f"{args.n} scenarios (seed {args.seed}), one random intent each; targets: median "
        f"<= {TARGET_MEDIAN_S} s, p90 <= {TARGET_P90_S} s.", "",
        "| K | median s | p90 s | median propose s | median evaluate s | admissible answers "
        "(median) |", "|---|---|---|---|---|---|"]
    for r in rows:
        lines.append(f"| {r['k']} | {r['median']:.3f} | {r['p90']:.3f} | {r['propose']:.3f} "
                     f"| {r['evaluate']:.3f} | {r['answers']:.0f} |")
    lines += ["", f"K meeting both targets here: {ok or 'none'}."]
    if args.cli_runs > 0:  # --cli-runs 0: the decisions only
        lines += ["", f"`intentguide plan --scenario default` wall time ({args.cli_runs} "
                  f"runs, target <= {TARGET_CLI_S} s):", ""]
        lines += [f"- {name}: median {statistics.median(ts):.2f} s, min {min(ts):.2f} s "
                  f"(runs: {', '.join(f'{t:.2f}' for t in ts)})" for name, ts in cli.items()]
    text = "\n".join(lines)
    print(text)
    if args.record:
        record("decision", text)


if __name__ == "__main__":
    main()
