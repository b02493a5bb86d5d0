"""Which K should `plan --search` default to? The e2e search row for several K at once.

For each e2e input (`sample_scenario(seed, i)`, its intent, its reference pool P, exactly
as `eval.e2e`), the neural reasoner proposes max(--ks) answers in the decision stage's
order; the first K of them, for each K, are the proposal set of the neural+search row:
strict best (paper R_o, as the e2e row), compared with the first three members of P that
differ from it (`eval.e2e.comparison_set`), strict wins on the intent's top two metrics.
Every (b_seq, N) is solved once per input (the e2e's `_CaseCache`). Also counted: how
often the strict best of the exhaustive grid (6 t_f values per sequence plus P, the e2e
exhaustive row) is among the first K proposals. The K = 8 column reproduces the e2e
table's neural+search/neural row.

    OMP_NUM_THREADS=1 .venv/bin/python -m benchmarks.search_k --n 500 --ks 1,4,8,12,16 \\
        --workers 2 --record
"""

from __future__ import annotations

import argparse
import os
import time
from collections.abc import Callable
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path
from typing import Any

from benchmarks._record import machine, record, today
from intentguide.vocab import METRICS

RESULTS = Path(__file__).resolve().parents[1] / "docs" / "RESULTS.md"
MODEL_DIRS: dict[str, str | None] = {"reasoner": None, "waypointer": None}


def e2e_input(seed: int, i: int) -> tuple[Any, list[str], list[Any], Any]:
    """(scenario, intent, reference pool P, the neural waypointer's solve cache) of e2e
    input i of seed, exactly as `eval.e2e`."""
    from intentguide.data.reasoning import candidate_rng, sample_candidates
    from intentguide.eval import e2e as E
    from intentguide.scenario.sampling import sample_scenario

    sc = sample_scenario(seed, i)
    pool = [(tuple(s.b_seq), n) for s, n in sample_candidates(sc, candidate_rng(seed, i))]
    cache = E._CaseCache(E._stage("waypointer", "neural", seed, i, MODEL_DIRS), sc.dt_s)
    return sc, list(sc.intent or []), pool, cache


def run_case(args: tuple[int, int, list[int]]) -> dict[str, Any]:
    from intentguide.decision.evaluate import DecisionEngine
    from intentguide.decision.select import scored, strict_best
    from intentguide.decision.stage import decide
    from intentguide.eval import e2e as E

    seed, i, ks = args
    sc, intent, pool, cache = e2e_input(seed, i)
    d = decide(sc, intent, E._stage("reasoner", "neural", seed, i, MODEL_DIRS),
               DecisionEngine(cache, workers=1), max(ks))
    keys = [cache.key(p.plan) for p in d.candidates]
    res = [cache.get(sc, k) for k in keys]
    grid = E.grid_answers(sc)
    grid += [c for c in pool if c not in grid]
    gb = strict_best(scored([cache.get(sc, c) for c in grid]), intent, "paper")
    gkey = grid[0 if gb is None else gb]
    out: dict[str, Any] = {"top": intent[0], "wins": {}, "grid_in": {}}
    for k in ks:
        b = strict_best(scored(res[:k]), intent, "paper")
        key = keys[0 if b is None else b]
        alts = [cache.get(sc, c) for c in E.comparison_set(pool, key)]
        out["wins"][k] = E.intent_wins(cache.get(sc, key), alts, intent)
        out["grid_in"][k] = gkey in keys[:k]
    return out


def run_jobs(fn: Callable[[Any], dict[str, Any]], jobs: list[Any], workers: int
             ) -> list[dict[str, Any]]:
    """fn over jobs, in order: in a process pool of `workers`, serially for one."""
    if workers > 1:
        with ProcessPoolExecutor(workers) as ex:
            return list(ex.map(fn, jobs, chunksize=5))
    return [fn(j) for j in jobs]


def pct(flags: list[bool]) -> str:
    return f"{100 * sum(flags) / len(flags):.1f}" if flags else "n/a"


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--n", type=int, default=500)
    ap.add_argument("--seed", type=int, default=8)
    ap.add_argument("--ks", default="1,4,8,12,16")
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--record", action="store_true")
    args = ap.parse_args()
    ks = sorted({int(k) for k in args.ks.split(",")})
    t0 = time.perf_counter()
    jobs = [(args.seed, i, ks) for i in range(args.n)]
    recs = run_jobs(run_case, jobs, args.workers)
    wall = time.perf_counter() - t0
    n = len(recs)

    lines = [
        f"{today()}; `python -m benchmarks.search_k --n {args.n} --seed {args.seed} --ks "
        f"{args.ks} --workers {args.workers}`; {machine()}; {wall:.0f} s, load average "
        f"{' '.join(f'{v:.2f}' for v in os.getloadavg())}.", "",
        f"The e2e inputs (seed {args.seed}, {n} inputs), the shipped models; strict reading.",
        "", "| K | intent dual win % | top-metric win % | top-1 % | grid-best among the K % | "
        + " | ".join(f"dual, {m} first %" for m in METRICS) + " |",
        "|---" * (5 + len(METRICS)) + "|"]
    for k in ks:
        w = [r["wins"][k] for r in recs]
        by = [pct([a and b for r, (a, b) in zip(recs, w, strict=True) if r["top"] == m])
              for m in METRICS]
        lines.append(f"| {k} | {pct([a and b for a, b in w])} | {pct([a or b for a, b in w])} | "
                     f"{pct([a for a, _ in w])} | {pct([r['grid_in'][k] for r in recs])} | "
                     + " | ".join(by) + " |")
    body = "\n".join(lines)
    print(body)
    if args.record:
        record("search-k", "## Search K (`benchmarks/search_k.py`)\n\n" + body, RESULTS)


if __name__ == "__main__":
    main()
