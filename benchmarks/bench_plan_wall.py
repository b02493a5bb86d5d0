"""`intentguide plan --scenario default` wall time of this tree and of a git revision, back
to back.

The revision (default `main`, the main branch's HEAD) is checked out with `git worktree add
--detach` into a temporary folder (removed afterwards); both trees run with this Python
(the same installed dependencies), each with PYTHONPATH at its own src/, whose bytecode is
compiled first (as pip compiles an installed package: without it, where
PYTHONDONTWRITEBYTECODE is set, a tree without .pyc files compiles every module in every
run, about 0.4 s, and the comparison is not fair). Runs alternate
(this tree, the revision, this tree, ...) after one warm-up run each, so that a change of
the machine's load hits both alike; each run is a fresh process (imports included), wall
clock from start to exit, K = --search proposals, verification and safety report on (the
defaults). The medians are reported with the load average before and after: on a shared
machine only numbers measured back to back compare. Both trees' trajectory.json metrics
are compared (the same plan must come out).

    OMP_NUM_THREADS=1 .venv/bin/python -m benchmarks.bench_plan_wall [--rev main]
        [--runs 5] [--search 8] [--drift-orbits H] [--also-one-orbit] [--record]

--drift-orbits H plans with that passive-safety horizon (section plan_wall_day);
--also-one-orbit adds this tree at the scenario's own horizon, interleaved, for the ratio
of the two.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from benchmarks._record import cores_free, machine, record, today

ROOT = Path(__file__).resolve().parents[1]
COMMAND = "OMP_NUM_THREADS=1 .venv/bin/python -m benchmarks.bench_plan_wall --record"
ENTRY = "import sys; from intentguide.cli import main; sys.exit(main())"


def _load() -> str:
    return " / ".join(f"{v:.2f}" for v in os.getloadavg())


def _git(*args: str, cwd: Path = ROOT) -> str:
    return subprocess.run(["git", *args], cwd=cwd, check=True, capture_output=True,
                          text=True).stdout.strip()


def run_plan(src: Path, out: Path, search: int, extra: tuple[str, ...] = ()
             ) -> tuple[float, int]:
    """(wall seconds, exit code) of one `plan --scenario default` with src on PYTHONPATH
    (extra: further plan arguments)."""
    env = {**os.environ, "PYTHONPATH": str(src), "OMP_NUM_THREADS":
           os.environ.get("OMP_NUM_THREADS", "1")}
    t0 = time.perf_counter()
    p = subprocess.run([sys.executable, "-c", ENTRY, "plan", "--scenario", "default",
                        "--out", str(out), "--force", "--search", str(search), *extra],
                       env=env, capture_output=True, cwd=src.parent)
    return time.perf_counter() - t0, p.returncode


def measure(trees: dict[str, tuple[Path, tuple[str, ...]]], runs: int, search: int,
            work: Path) -> dict[str, list[float]]:
    times: dict[str, list[float]] = {name: [] for name in trees}
    for name, (src, extra) in trees.items():   # warm-up (file caches), not timed
        _, rc = run_plan(src, work / name, search, extra)
        if rc not in (0, 3):
            raise SystemExit(f"{name}: plan exited {rc}")
    for _ in range(runs):
        for name, (src, extra) in trees.items():
            wall, rc = run_plan(src, work / name, search, extra)
            if rc not in (0, 3):
                raise SystemExit(f"{name}: plan exited {rc}")
            times[name].append(wall)
    return times


def metrics(out: Path) -> dict:
    return json.loads((out / "trajectory.json").read_text())["metrics"]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--rev", default="main", help="git revision to compare with (default: "
                    "the main branch's HEAD)")
    ap.add_argument("--runs", type=int, default=5, help="timed runs per tree (median)")
    ap.add_argument("--search", type=int, default=8, help="plan --search K")
    ap.add_argument("--drift-orbits", type=float, default=None, help="plan --drift-orbits H")
    ap.add_argument("--also-one-orbit", action="store_true", help="also this tree at the "
                    "scenario's own horizon (with --drift-orbits)")
    ap.add_argument("--record", action="store_true", help="write the section to "
                    "docs/BENCHMARKS.md")
    args = ap.parse_args()
    extra = () if args.drift_orbits is None else ("--drift-orbits", f"{args.drift_orbits:g}")
    rev = _git("rev-parse", "--short", args.rev)
    here = _git("rev-parse", "--short", "HEAD")
    dirty = bool(_git("status", "--porcelain", "--untracked-files=no"))
    with tempfile.TemporaryDirectory() as tmp:
        tmp_p = Path(tmp)
        wt = tmp_p / "rev"
        _git("worktree", "add", "--detach", str(wt), rev)
        try:
            for src in (ROOT / "src", wt / "src"):  # both trees' bytecode, as pip installs it
                subprocess.run([sys.executable, "-m", "compileall", "-q", str(src)],
                               check=True, capture_output=True)
            load_before = _load()
            free_before = cores_free()
            trees = {"this tree": (ROOT / "src", extra),
                     f"{args.rev} ({rev})": (wt / "src", extra)}
            if args.also_one_orbit and extra:
                trees["this tree, the scenario's horizon"] = (ROOT / "src", ())
            times = measure(trees, args.runs, args.search, tmp_p)
            load_after = _load()
            free_after = cores_free()
            same = metrics(tmp_p / "this tree") == metrics(tmp_p / f"{args.rev} ({rev})")
        finally:
            _git("worktree", "remove", "--force", str(wt))
    med = {k: statistics.median(v) for k, v in times.items()}
    rows = [f"| {name} | {med[name]:.2f} | {min(v):.2f}-{max(v):.2f} | "
            + ", ".join(f"{x:.2f}" for x in v) + " |" for name, v in times.items()]
    names = list(times)
    horizon = "" if not extra else f" {' '.join(extra)}"
    cmd = COMMAND if not extra else COMMAND.replace(
        "--record", f"--drift-orbits {args.drift_orbits:g}"
        + (" --also-one-orbit" if args.also_one_orbit else "") + " --record")
    ratio = ([f"- This tree at{horizon} / at the scenario's horizon: "
              f"{med[names[0]] / med[names[2]]:.2f}x."] if len(names) > 2 else [])
    body = "\n".join([
        f"## `intentguide plan --scenario default{horizon}` wall time, this tree and a "
        "revision (`benchmarks/bench_plan_wall.py`)",
        "",
        f"- Command: `{cmd}` (revision `{args.rev}` = {rev}; this tree {here}"
        f"{' with uncommitted changes' if dirty else ''})",
        f"- Date: {today()}; machine: {machine()}. **Shared machine** (other jobs ran "
        f"beside it): load average {load_before} before, {load_after} after; cores free "
        f"(`_record.cores_free`: 2 x one spin alone / two at once) {free_before:.2f} before, "
        f"{free_after:.2f} after; only the columns measured back to back compare.",
        f"- Each run a fresh process, K = {args.search}, verification and safety report on; "
        f"{args.runs} timed runs per tree, alternating, after one warm-up each; both trees' "
        "bytecode compiled first (`compileall`, as pip compiles an installed package).",
        "",
        "| tree | median wall [s] | range [s] | runs [s] |",
        "|---|---|---|---|",
        *rows,
        "",
        f"- Speed-up of this tree: {med[names[1]] / med[names[0]]:.2f}x; the same "
        f"trajectory.json metrics from both: {'yes' if same else 'NO'}.",
        *ratio,
    ])
    print(body)
    if args.record:
        record("plan_wall" if not extra else "plan_wall_day", body)


if __name__ == "__main__":
    main()
