"""Timing of the nonlinear truth: `truth.propagate_eci` (DOP853, rtol 1e-12, absolute ECI)
against the batched pair propagator `truth.propagate_pairs` / `truth.min_range_pairs`
(fixed-step 8th-order Dormand-Prince on each deputy's difference from its chief).

    OMP_NUM_THREADS=1 .venv/bin/python -m benchmarks.bench_truth [--record]

Cases: (a) 46 arcs (46 chiefs, the default chief at 46 epochs 900 s apart, each with one
deputy ~300-500 m away) over 1 and 16 chief orbits, 240 samples per orbit; (b) 10,000
deputies over 20 chiefs, 16 orbits, 100 samples per orbit: `propagate_pairs` (all states)
and `min_range_pairs` (closest approach to a keep-out ellipsoid only); `propagate_eci` is
not run at k = 10,000 but extrapolated linearly in k from k = 100 and 400 deputies. Each
variant is timed `--repeat` times (after one warm-up for the fast ones); median and
p10-p90 in seconds. With --record, the section between <!-- bench_truth:start --> and
<!-- bench_truth:end --> of docs/BENCHMARKS.md is replaced (or appended).
"""

from __future__ import annotations

import argparse
import os
import platform
import time
from collections.abc import Callable

os.environ.setdefault("OMP_NUM_THREADS", "1")  # before numpy is imported

import numpy as np  # noqa: E402

from benchmarks._record import DOC as BENCH_MD  # noqa: E402
from benchmarks._record import machine, record, today  # noqa: E402
from intentguide.astro import truth  # noqa: E402
from intentguide.astro.elements import KeplerElements  # noqa: E402
from intentguide.astro.roe import eci_to_rtn_relative, oe_to_eci, roe_to_oe  # noqa: E402

SECTION = "bench_truth"
COMMAND = "OMP_NUM_THREADS=1 .venv/bin/python -m benchmarks.bench_truth --record"
CHIEF = KeplerElements.from_degrees(6738140.0, 5.581e-4, 51.64, 301.04, 26.18, 0.0)
KOZ_M = np.array([50.0, 100.0, 50.0])


def timeit_s(fn: Callable[[], object], repeat: int, warm: bool = True
             ) -> tuple[float, float, float]:
    if warm:
        fn()
    samples = np.empty(repeat)
    for k in range(repeat):
        t0 = time.perf_counter()
        fn()
        samples[k] = time.perf_counter() - t0
    p10, med, p90 = np.percentile(samples, [10, 50, 90])
    return float(med), float(p10), float(p90)


def _fmt(x: tuple[float, float, float]) -> str:
    return f"{x[0]:.3f} ({x[1]:.3f}-{x[2]:.3f})"


def pairs(n_chief: int, k: int, seed: int = 0) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """n_chief copies of the default chief 900 s apart in mean anomaly, k deputies from
    random bounded qnsROE (E/I vectors ~150 m, along-track ~200 m), owners round-robin."""
    rng = np.random.default_rng(seed)
    c = np.tile(CHIEF.as_array(), (n_chief, 1))
    c[:, 5] = (c[:, 5] + 900.0 * CHIEF.n_radps * np.arange(n_chief)) % (2 * np.pi)
    owner = np.arange(k) % n_chief
    roe = np.column_stack([rng.normal(0, 1.0, k), rng.normal(0, 200.0, k),
                           rng.normal(0, 150.0, (k, 4))])
    return oe_to_eci(c), oe_to_eci(roe_to_oe(c[owner], roe)), owner


def _eci(c: np.ndarray, d: np.ndarray, t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    out = truth.propagate_eci(np.concatenate([c, d]), (0.0, float(t[-1])), t_eval=t)
    return out[:, :len(c)], out[:, len(c):]


def run(repeat: int, slow_repeat: int) -> str:
    load_before = " / ".join(f"{x:.2f}" for x in os.getloadavg())
    period = CHIEF.period_s
    rows_a, rows_b = [], []
    for orbits in (1, 16):
        c, d, own = pairs(46, 46)
        t = np.linspace(0.0, orbits * period, 240 * orbits + 1)
        ref = _eci(c, d, t)
        got = truth.propagate_pairs(c, d, own, t)
        err = np.linalg.norm(eci_to_rtn_relative(got[0][:, own], got[1])[0]
                             - eci_to_rtn_relative(ref[0][:, own], ref[1])[0], axis=-1).max()
        te = timeit_s(lambda c=c, d=d, t=t: _eci(c, d, t), slow_repeat, warm=False)
        tp = timeit_s(lambda c=c, d=d, own=own, t=t: truth.propagate_pairs(c, d, own, t),
                      repeat)
        tm = timeit_s(lambda c=c, d=d, own=own, t=t:
                      truth.min_range_pairs(c, d, own, t, KOZ_M), repeat)
        rows_a.append(f"| 46 chiefs + 46 deputies, {orbits} orbit(s), {t.size} samples | "
                      f"{_fmt(te)} | {_fmt(tp)} | {_fmt(tm)} | {te[0] / tp[0]:.1f}x | "
                      f"{err * 1e3:.4f} |")
        print(rows_a[-1], flush=True)
    t = np.linspace(0.0, 16 * period, 16 * 100 + 1)
    small = {}
    for k in (100, 400):
        c, d, own = pairs(20, k, seed=1)
        small[k] = timeit_s(lambda c=c, d=d, t=t: _eci(c, d, t), 1, warm=False)[0]
        print(f"propagate_eci, 20 chiefs + {k} deputies: {small[k]:.2f} s", flush=True)
    slope = (small[400] - small[100]) / 300.0
    est = small[400] + slope * (10_000 - 400)
    c, d, own = pairs(20, 10_000, seed=1)
    tp = timeit_s(lambda: truth.propagate_pairs(c, d, own, t), slow_repeat, warm=False)
    tm = timeit_s(lambda: truth.min_range_pairs(c, d, own, t, KOZ_M), slow_repeat, warm=False)
    rows_b.append(f"| `propagate_eci` (estimate) | {est:.0f} | from k = 100 / 400: "
                  f"{small[100]:.2f} / {small[400]:.2f} s, {slope * 1e3:.1f} ms per deputy |")
    rows_b.append(f"| `propagate_pairs` (all states, {t.size} x 10,000 x 6) | {_fmt(tp)} | "
                  f"{est / tp[0]:.0f}x faster than the estimate |")
    rows_b.append(f"| `min_range_pairs` (closest approach only) | {_fmt(tm)} | "
                  f"{est / tm[0]:.0f}x; {tm[0] / (10_000 * 16) * 1e6:.1f} us per deputy-orbit |")
    print(*rows_b, sep="\n", flush=True)
    header = [
        "## Nonlinear truth: batched pairs (`benchmarks/bench_truth.py`)",
        "",
        f"- Command: `{COMMAND}`",
        f"- Date: {today()}",
        f"- Machine: {machine()}; {platform.platform()}; load average before the run "
        f"{load_before} (the machine is shared)",
        "- `propagate_eci`: scipy DOP853, rtol 1e-12, atol 1e-7 m, all bodies in absolute "
        "ECI in one system. `propagate_pairs`: fixed-step 8th-order Dormand-Prince (DOP853 "
        f"tableau, {truth.PAIRS_STEPS_PER_ORBIT} steps per orbit) on each deputy's "
        f"difference from its chief, {truth.PAIRS_CHUNK} deputies per chunk, quintic "
        "Hermite output; `min_range_pairs`: the same integration, returning only each "
        f"deputy's closest approach to a {KOZ_M[0]:.0f} x {KOZ_M[1]:.0f} x {KOZ_M[2]:.0f} m "
        "RTN ellipsoid. Default chief, period 5504.5 s. "
        f"Median (p10-p90) of {repeat} repeats after a warm-up ({slow_repeat} without "
        "warm-up for `propagate_eci` and for case b), seconds.",
        "",
        "(a) Plan verification size, 240 samples per orbit:",
        "",
        "| case | `propagate_eci` [s] | `propagate_pairs` [s] | `min_range_pairs` [s] "
        "| speed-up (pairs) | max RTN difference [mm] |",
        "|---|---|---|---|---|---|",
        *rows_a,
        "",
        "(b) Monte Carlo size: 10,000 deputies over 20 chiefs, 16 orbits, 100 samples per "
        "orbit:",
        "",
        "| variant | time [s] | note |",
        "|---|---|---|",
        *rows_b,
        "",
    ]
    return "\n".join(header)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=5, help="timed repeats of the fast cases")
    ap.add_argument("--slow-repeat", type=int, default=3,
                    help="timed repeats of propagate_eci and of the 10,000-deputy case")
    ap.add_argument("--record", action="store_true", help=f"write the section to {BENCH_MD}")
    args = ap.parse_args()
    if args.repeat < 1 or args.slow_repeat < 1:
        ap.error("repeats must be >= 1")
    section = run(args.repeat, args.slow_repeat)
    print()
    print(section)
    if args.record:
        record(SECTION, section)
        print(f"recorded in {BENCH_MD}")


if __name__ == "__main__":
    main()
