"""The per-run table of a simulation (simulation_runs.parquet) and the summary computed
from it (simulation.json, interfaces.md "Simulation JSON"): counts, rates with exact
Clopper-Pearson intervals (`safety.montecarlo.clopper_pearson`), percentiles, the worst
run with its seed."""

from __future__ import annotations

from typing import Any

import numpy as np
import pyarrow as pa

from ..safety.montecarlo import CONFIDENCE, clopper_pearson
from .engine import Simulation
from .settings import TERMINAL_TOL_M

SIMULATION_SCHEMA = "intentguide.simulation/1"
RUNS_FILE = "simulation_runs.parquet"
FIGURE_FILE = "simulation.png"
TIMING_KEYS = ("resolve_s", "wall_s")
"""Summary keys measured in wall-clock time: the only ones that differ between two runs of
the same simulation (any worker count or backend)."""

RUN_SCHEMA = pa.schema([
    ("index", pa.int64()), ("seed", pa.int64()), ("min_range_m", pa.float64()),
    ("min_range_t_s", pa.float64()), ("koz_entries", pa.int64()), ("dv_mps", pa.float64()),
    ("dv_commanded_mps", pa.float64()),
    ("terminal_error_m", pa.float64()), ("terminal_plan_error_m", pa.float64()),
    ("terminal_distance_m", pa.float64()),
    ("terminal_in_domain", pa.bool_()), ("terminal_roe_m", pa.list_(pa.float64())),
    ("resolves", pa.int64()), ("resolve_failures", pa.int64()),
    ("resolve_s", pa.list_(pa.float64())), ("missed_burn_node", pa.int64()),
    ("safe_mode_node", pa.int64()), ("end_s", pa.float64()), ("wall_s", pa.float64()),
    ("events", pa.list_(pa.string())), ("waypoint_roe_m", pa.list_(pa.float64())),
])
"""One row per run (docs/FORMATS.md, "Simulation"): node indices on the simulation's node
grid (-1: no such fault), waypoint_roe_m the K x 6 arrival states row by row."""


def runs_table(sim: Simulation) -> pa.Table:
    """The per-run table of a simulation, in run order."""
    cols: dict[str, list[Any]] = {f.name: [] for f in RUN_SCHEMA}
    for r in sim.records:
        for name in cols:
            v = getattr(r, name)
            if name == "waypoint_roe_m":
                v = [float(x) for x in np.asarray(v, float).ravel()]
            elif name == "resolve_s":
                v = [float(x) for x in v]
            cols[name].append(v)
    return pa.table(cols, schema=RUN_SCHEMA)


def _pct(v: np.ndarray, q: float) -> float | None:
    return float(np.percentile(v, q)) if v.size else None


def _rate(k: int, n: int) -> dict[str, Any]:
    if n == 0:
        return {"count": 0, "of": 0, "p": None, "ci": None}
    lo, hi = clopper_pearson(k, n)
    return {"count": int(k), "of": int(n), "p": k / n, "ci": [float(lo), float(hi)]}


def summary(table: pa.Table, sim_info: dict[str, Any]) -> dict[str, Any]:
    """simulation.json from the per-run table and the simulation's description sim_info
    (seed, replan, nominal fuel, settings; `describe`)."""
    c = {name: table.column(name).to_pylist() for name in table.column_names}
    n = table.num_rows
    min_r = np.asarray(c["min_range_m"], float)
    dv = np.asarray(c["dv_mps"], float)
    term = np.asarray(c["terminal_error_m"], float)
    entered = int(np.sum(np.asarray(c["koz_entries"]) > 0))
    in_dom = int(np.sum(c["terminal_in_domain"]))
    times = np.asarray([t for ts in c["resolve_s"] for t in ts], float)
    resolves = int(np.sum(c["resolves"]))
    failures = int(np.sum(c["resolve_failures"]))
    worst = int(np.argmin(min_r)) if n else -1
    return {
        "schema": SIMULATION_SCHEMA, "runs": n, "seed": sim_info["seed"],
        "replan": sim_info["replan"],
        "koz_entries": entered, "terminal_in_domain": in_dom,
        "min_range_m": {"min": _pct(min_r, 0), "p1": _pct(min_r, 1),
                        "median": _pct(min_r, 50)},
        "dv_mps": {"nominal": sim_info["nominal_dv_mps"], "median": _pct(dv, 50),
                   "p95": _pct(dv, 95),
                   "commanded_median": _pct(np.asarray(c["dv_commanded_mps"], float), 50)},
        "resolve_s": {"median": _pct(times, 50), "p90": _pct(times, 90)},
        "resolve_failures": failures,
        "worst_run": ({"index": int(c["index"][worst]), "seed": int(c["seed"][worst]),
                       "min_range_m": float(min_r[worst])} if n else None),
        "per_run": RUNS_FILE,
        "rates": {"koz_entry": _rate(entered, n), "terminal_in_domain": _rate(in_dom, n),
                  "resolve_failure": _rate(failures, resolves), "confidence": CONFIDENCE},
        "terminal_error_m": {"median": _pct(term, 50), "p95": _pct(term, 95),
                             "max": _pct(term, 100)},
        "terminal_plan_error_m": {
            "median": _pct(np.asarray(c["terminal_plan_error_m"], float), 50),
            "p95": _pct(np.asarray(c["terminal_plan_error_m"], float), 95)},
        "terminal_tol_m": TERMINAL_TOL_M,
        "resolves": {"total": resolves,
                     "median_per_run": _pct(np.asarray(c["resolves"], float), 50)},
        "faults": sim_info["faults"], "plan": sim_info["plan"],
        "wall_s": {"median_per_run": _pct(np.asarray(c["wall_s"], float), 50)},
        "figure": FIGURE_FILE,
    }


def describe(sim: Simulation) -> dict[str, Any]:
    """The simulation's own description for `summary`."""
    f = sim.flown
    return {"seed": sim.seed, "replan": sim.settings.replan, "nominal_dv_mps": f.fuel_mps,
            "faults": sim.settings.to_dict(),
            "plan": {"b_seq": list(f.plan.b_seq) if f.plan is not None else None,
                     "tf_s": float(f.t_s[-1]), "burns": len(f.burn_nodes),
                     "drift_orbits": f.scenario.drift_orbits,
                     "safety_model": f.scp.safety_model,
                     "missed_burn_safe": f.scp.missed_burn_safe}}
