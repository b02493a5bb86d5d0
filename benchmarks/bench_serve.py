"""Console load benchmark: `intentguide serve` on a loopback port, N plan requests
from C concurrent clients, while a separate client polls /api/health.

Bounded: a fixed number of requests, a per-request timeout and an overall deadline; only
127.0.0.1 is ever contacted, and the server is stopped at the end. Records the plan
latency (p50 / p90 / max), throughput, errors and the health latency during the load.

    OMP_NUM_THREADS=1 .venv/bin/python benchmarks/bench_serve.py --record
"""

from __future__ import annotations

import argparse
import itertools
import os
import socket
import subprocess
import sys
import threading
import time
from collections import Counter
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import httpx
import numpy as np

sys.path.insert(0, os.path.dirname(__file__))
from _record import machine, record, today  # noqa: E402

from intentguide.cli.pipeline import DEFAULT_SEARCH  # noqa: E402
from intentguide.scp.certify import MC_DRAWS_PLAN  # noqa: E402
from intentguide.vocab import METRICS  # noqa: E402

HOST = "127.0.0.1"  # loopback only
START_TIMEOUT_S = 300.0
REQUEST_TIMEOUT_S = 300.0
DEADLINE_S = 900.0
HEALTH_PERIOD_S = 0.2
ROOT = Path(__file__).resolve().parents[1]


def free_port() -> int:
    with socket.socket() as s:
        s.bind((HOST, 0))
        return int(s.getsockname()[1])


def start_server(port: int, workers: int) -> subprocess.Popen:
    env = dict(os.environ, PYTHONPATH=str(ROOT / "src") + os.pathsep
               + os.environ.get("PYTHONPATH", ""))
    return subprocess.Popen([sys.executable, "-c", "from intentguide.cli import main; main()",
                             "serve", "--host", HOST, "--port", str(port), "--workers",
                             str(workers)], env=env, stdout=subprocess.DEVNULL,
                            stderr=subprocess.DEVNULL)


def wait_healthy(base: str, proc: subprocess.Popen) -> float:
    t0 = time.perf_counter()
    while time.perf_counter() - t0 < START_TIMEOUT_S:
        if proc.poll() is not None:
            raise SystemExit("server exited during start-up")
        try:
            if httpx.get(base + "/api/health", timeout=2).status_code == 200:
                return time.perf_counter() - t0
        except httpx.TransportError:
            pass
        time.sleep(0.25)
    raise SystemExit("server did not answer /api/health in time")


def measure_resolve(base: str, body: dict, count: int) -> list[float]:
    """Round-trip times [s] of `count` sequential re-solves (POST /api/solve) of one plan's
    waypoints with waypoint 0 moved inside its domain, as the page's Re-solve sends them."""
    with httpx.Client(base_url=base, timeout=REQUEST_TIMEOUT_S) as c:
        planned = c.post("/api/plan", json={**body, "verify": False, "safety": False}).json()
        out = []
        for k in range(count):
            wps = planned["waypoints"]
            wps["waypoints"][0]["roe_m"][1] = -2.0 + 4.0 * k / max(1, count - 1)  # domain a
            t = time.perf_counter()
            r = c.post("/api/solve", json={"scenario": body["scenario"],
                                           "plan": planned["plan"], "waypoints": wps})
            if r.status_code == 200:
                out.append(time.perf_counter() - t)
        return out


def pct(a: list[float], q: float) -> float:
    return float(np.percentile(np.asarray(a, float), q)) if a else float("nan")


def run(args: argparse.Namespace) -> dict:
    port = free_port()
    base = f"http://{HOST}:{port}"
    load_before = os.getloadavg()
    proc = start_server(port, args.workers)
    try:
        startup = wait_healthy(base, proc)
        intents = itertools.cycle(itertools.permutations(METRICS))
        bodies = [{"scenario": "default", "intent": list(next(intents)),
                   "reasoning": args.stages, "waypointer": args.stages, "seed": 0,
                   "search": args.search, "mc": args.mc}
                  for _ in range(args.requests)]
        with httpx.Client(base_url=base, timeout=REQUEST_TIMEOUT_S) as c:
            t0 = time.perf_counter()  # warm-up: one plan per worker (models loaded by preload)
            with ThreadPoolExecutor(args.workers) as ex:
                list(ex.map(lambda b: c.post("/api/plan", json=b), bodies[:args.workers]))
            warmup = time.perf_counter() - t0

        stop = threading.Event()
        health: list[float] = []
        health_errors = Counter()

        def poll_health() -> None:
            with httpx.Client(base_url=base, timeout=10) as hc:
                while not stop.is_set():
                    t = time.perf_counter()
                    try:
                        ok = hc.get("/api/health").status_code == 200
                    except httpx.TransportError as exc:
                        ok = False
                        health_errors[type(exc).__name__] += 1
                    if ok:
                        health.append(time.perf_counter() - t)
                    stop.wait(HEALTH_PERIOD_S)

        lock = threading.Lock()
        queue = iter(bodies)
        results: list[tuple[float, int, str]] = []
        deadline = time.perf_counter() + DEADLINE_S

        def client() -> None:
            with httpx.Client(base_url=base, timeout=REQUEST_TIMEOUT_S) as cc:
                while time.perf_counter() < deadline:
                    with lock:
                        body = next(queue, None)
                    if body is None:
                        return
                    t = time.perf_counter()
                    try:
                        r = cc.post("/api/plan", json=body)
                        code = r.status_code
                        status = r.json()["trajectory"]["status"] if code == 200 else r.text[:80]
                    except httpx.HTTPError as exc:
                        code, status = 0, type(exc).__name__
                    with lock:
                        results.append((time.perf_counter() - t, code, status))

        poller = threading.Thread(target=poll_health)
        poller.start()
        t0 = time.perf_counter()
        with ThreadPoolExecutor(args.clients) as ex:
            for f in [ex.submit(client) for _ in range(args.clients)]:
                f.result()
        wall = time.perf_counter() - t0
        stop.set()
        poller.join()
        resolve = measure_resolve(base, bodies[0], args.resolves)
    finally:
        proc.terminate()
        try:
            proc.wait(timeout=60)
        except subprocess.TimeoutExpired:
            proc.kill()
    lat = [r[0] for r in results]
    return {"startup": startup, "warmup": warmup, "wall": wall, "lat": lat,
            "codes": Counter(r[1] for r in results),
            "statuses": Counter(r[2] for r in results if r[1] == 200),
            "errors": sum(r[1] != 200 for r in results), "done": len(results),
            "health": health, "health_errors": sum(health_errors.values()),
            "resolve": resolve,
            "load_before": load_before, "load_after": os.getloadavg()}


def report(args: argparse.Namespace, res: dict) -> str:
    la = ", ".join(f"{v:.2f}" for v in res["load_before"])
    lb = ", ".join(f"{v:.2f}" for v in res["load_after"])
    lat, h, rs = res["lat"], res["health"], res["resolve"]
    statuses = ", ".join(f"{k} {v}" for k, v in sorted(res["statuses"].items()))
    cmd = (f"OMP_NUM_THREADS=1 .venv/bin/python benchmarks/bench_serve.py --requests "
           f"{args.requests} --clients {args.clients} --workers {args.workers} --stages "
           f"{args.stages} --search {args.search} --mc {args.mc} --resolves {args.resolves} "
           "--record")
    return "\n".join([
        "## Operator console under load (bench_serve.py)",
        "",
        f"- Command: `{cmd}`",
        f"- Date: {today()}; machine: {machine()}",
        f"- Load average before / after: {la} / {lb} (the machine is shared)",
        f"- Server: `intentguide serve --host 127.0.0.1 --workers {args.workers}` (loopback "
        f"only), {args.stages} stages preloaded; healthy after {res['startup']:.1f} s, "
        f"warm-up ({args.workers} plans) {res['warmup']:.1f} s.",
        f"- Load: {args.requests} `POST /api/plan` (default scenario, the 24 intent orders in "
        f"turn; decision stage over search K = {args.search} proposals, verification on, "
        f"safety report with {args.mc} Monte Carlo draws per burn) from {args.clients} "
        f"concurrent clients; `GET /api/health` polled every {HEALTH_PERIOD_S} s meanwhile.",
        "",
        "| requests | done | errors | wall [s] | plans/s | plan p50 [s] | plan p90 [s] | "
        "plan max [s] | health polls | health p50 [ms] | health p90 [ms] | health max [ms] |",
        "|---|---|---|---|---|---|---|---|---|---|---|---|",
        f"| {args.requests} | {res['done']} | {res['errors']} | {res['wall']:.1f} | "
        f"{res['done'] / res['wall']:.2f} | {pct(lat, 50):.2f} | {pct(lat, 90):.2f} | "
        f"{max(lat, default=float('nan')):.2f} | {len(h)} (+{res['health_errors']} failed) | "
        f"{1e3 * pct(h, 50):.1f} | {1e3 * pct(h, 90):.1f} | {1e3 * max(h):.1f} |",
        "",
        f"- Trajectory statuses: {statuses}. HTTP codes: "
        + ", ".join(f"{k}: {v}" for k, v in sorted(res["codes"].items())) + ".",
        f"- A plan's latency includes its wait for a free worker: with {args.clients} clients "
        f"and {args.workers} workers about {args.clients / args.workers:.0f} requests share "
        f"a worker, so p50 is several single-plan times; the mean service time of one plan "
        f"(wall x workers / done) was {res['wall'] * args.workers / max(1, res['done']):.2f} s.",
        f"- Re-solve after the load (the page's Re-solve: `POST /api/solve` of one plan with "
        f"waypoint 0 moved, {len(rs)} of {args.resolves} answered, sequential): p50 "
        f"{pct(rs, 50):.3f} s, p90 {pct(rs, 90):.3f} s, max "
        f"{max(rs, default=float('nan')):.3f} s (goal: <= 1 s).",
    ])


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--requests", type=int, default=50)
    ap.add_argument("--clients", type=int, default=10)
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--stages", default="neural", choices=("neural", "heuristic"))
    ap.add_argument("--search", type=int, default=DEFAULT_SEARCH,
                    help="proposals per plan (default: the CLI's)")
    ap.add_argument("--mc", type=int, default=MC_DRAWS_PLAN,
                    help="Monte Carlo draws per burn of each plan's safety report")
    ap.add_argument("--resolves", type=int, default=10)
    ap.add_argument("--record", action="store_true", help="write docs/BENCHMARKS.md")
    args = ap.parse_args()
    res = run(args)
    text = report(args, res)
    print(text)
    if args.record:
        record("bench_serve", text)
    if res["errors"] or res["done"] != args.requests or len(res["resolve"]) != args.resolves:
        raise SystemExit(1)


if __name__ == "__main__":
    main()
