"""The separating-plane rows' cost: `DriftGrid.evaluate` (the merit's values, every sample)
of this tree and of a git revision, side by side, at 1, 3, 8 and 16 orbits of drift.

46 nodes (the default plan's N = 45), the default chief, a 30 m sphere, a third of the nodes
without a burn; each tree in its own process (PYTHONPATH = its src), 7 repeats of 20
evaluations, the same q (3) in both so that only the code differs.

    OMP_NUM_THREADS=1 .venv/bin/python -m benchmarks.bench_safety_rows [--rev main] [--record]
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
from pathlib import Path

from benchmarks._record import machine, record, today

ROOT = Path(__file__).resolve().parents[1]
HORIZONS = (1.0, 3.0, 8.0, 16.0)
SNIPPET = """
import json, sys, time
import numpy as np
from intentguide.astro.elements import KeplerElements
from intentguide.safety.passive import DriftGrid
ch = KeplerElements.from_degrees(6738140.0, 5.581e-4, 51.64, 301.04, 26.18, 40.0)
J = 46
t = np.arange(J) * 900.0
rng = np.random.default_rng(1)
x = rng.normal(size=(J, 6)) * 80.0
u = rng.normal(size=(J - 1, 3)) * 1e-3
u[::3] = 0.0
out = {}
for h in json.loads(sys.argv[1]):
    g = DriftGrid.build(ch, t, 30.0, 1.25, h, q=3.0, model="separation")
    g.evaluate(x, u)
    ts = []
    for _ in range(7):
        t0 = time.perf_counter()
        for _ in range(20):
            g.evaluate(x, u)
        ts.append((time.perf_counter() - t0) / 20 * 1e3)
    out[str(h)] = sorted(ts)
print(json.dumps(out))
"""


def _git(*args: str) -> str:
    return subprocess.run(["git", *args], cwd=ROOT, check=True, capture_output=True,
                          text=True).stdout.strip()


def _times(src: Path) -> dict[str, list[float]]:
    env = {**os.environ, "PYTHONPATH": str(src),
           "OMP_NUM_THREADS": os.environ.get("OMP_NUM_THREADS", "1")}
    p = subprocess.run([sys.executable, "-c", SNIPPET, json.dumps(HORIZONS)], env=env,
                       check=True, capture_output=True, text=True)
    return json.loads(p.stdout)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--rev", default="main", help="git revision to compare with")
    ap.add_argument("--record", action="store_true", help="write docs/BENCHMARKS.md")
    a = ap.parse_args()
    rev, here = _git("rev-parse", "--short", a.rev), _git("rev-parse", "--short", "HEAD")
    with tempfile.TemporaryDirectory() as tmp:
        wt = Path(tmp) / "rev"
        _git("worktree", "add", "--detach", str(wt), rev)
        try:
            base = _times(wt / "src")
            new = _times(ROOT / "src")
        finally:
            _git("worktree", "remove", "--force", str(wt))
    rows = []
    for h in HORIZONS:
        b, n = base[str(h)], new[str(h)]
        rows.append(f"| {h:g} | {b[3]:.3f} ({b[0]:.3f}-{b[-1]:.3f}) | {n[3]:.3f} "
                    f"({n[0]:.3f}-{n[-1]:.3f}) | {b[3] / n[3]:.1f}x |")
    text = "\n".join([
        "## Separating-plane rows: `DriftGrid.evaluate` (`benchmarks/bench_safety_rows.py`)",
        "", f"Recorded {today()} on {machine()}.", "",
        f"Command: `OMP_NUM_THREADS=1 .venv/bin/python -m benchmarks.bench_safety_rows --rev "
        f"{a.rev} --record` (revision {rev}; this tree {here}). 46 nodes, every drift sample "
        "(50 per orbit), q = 3 in both trees; median of 7 repeats of 20 evaluations (range).",
        "", f"| horizon [orbits] | {a.rev} ({rev}) [ms] | this tree [ms] | speed-up |",
        "|---|---|---|---|", *rows])
    print(text)
    if a.record:
        record("bench_safety_rows", text)


if __name__ == "__main__":
    main()
