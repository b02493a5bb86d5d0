"""Verb `describe`: what the scenario model admits for a scenario (domains a-e with their
bounds, x0's domain and distance, the admissible sequences and their t_f ranges)."""

from __future__ import annotations

import json
from typing import Any

import typer

from .common import command, console


def _bounds(r: list[float]) -> str:
    return f"[{r[0]:g}, {r[1]:g}]"


def _print(rec: dict[str, Any], clearance: dict[str, Any]) -> None:
    from rich.table import Table

    x0 = rec["x0"]
    scaled = "" if rec["domain_scale"] == 1.0 else (
        f", scaled x{rec['domain_scale']:.4g} for the keep-out radius")
    dom = Table(title=f"domains (Table 1{scaled}; da = dex = dix = 0, dey = diy = v)")
    for col in ("domain", "dlambda (m)", "v = dey = diy (m)", "safe", "x0 distance (m)"):
        dom.add_column(col, justify="right" if "distance" in col else "left")
    for d in rec["domains"]:
        mark = " <- x0" if d["name"] == x0["domain"] else ""
        dom.add_row(d["name"], _bounds(d["dlambda_m"]),
                    (f"|v| in {_bounds(d['dey_diy_m'][0])}" if d["safe"]
                     else _bounds(d["dey_diy_m"][0])),
                    ("no" if not d["safe"] else "partly" if d["keep_out"] else "yes"),
                    f"{d['x0_distance_m']:.3g}{mark}")
    console.print(dom)
    for line in rec["keep_out"]:
        console.print(line, markup=False)
    where = (f"domain {x0['domain']!r}" if x0["domain"] is not None else
             f"no domain (nearest {x0['nearest']!r})")
    console.print(f"x0 {x0['roe_m']} m: {where} at {x0['distance_m']:.3g} m "
                  f"(x0 tolerance {x0['tol_m']:g} m; waypoints exact, "
                  f"{x0['waypoint_tol_m']:g} m)", markup=False)
    console.print(f"x0 free drift over one orbit: closest {clearance['range_m']:.3g} m, "
                  f"keep-out distance ratio {clearance['ratio']:.3g} "
                  f"({'clear' if clearance['clear'] else 'INSIDE the keep-out zone'})",
                  markup=False)
    console.print(f"mission {rec['mission'] or 'any'}; chief period T = "
                  f"{rec['chief_period_s']:.1f} s, dt_s = {rec['dt_s']:g} s, "
                  f"N_max = {rec['n_max']} steps", markup=False)
    if rec["no_sequence"]:
        console.print(f"no admissible sequence: {rec['no_sequence']}", markup=False)
        return
    console.print(f"admissible sequences from x0's domain ({len(rec['sequences'])}):",
                  markup=False)
    for s in rec["sequences"]:
        steps = " + ".join(_bounds(w) for w in s["windows_steps"])
        console.print(f"- {s['mission']}: {', '.join(s['b_seq'])} "
                      f"({' -> '.join(s['domains'])}); steps {steps}, N {_bounds(s['steps'])}; "
                      f"t_f {s['tf_min_s']:g} to {s['tf_max_s']:g} s", markup=False)


@command("describe")
def describe_cmd(
    scenario: str = typer.Option("default", "--scenario",
                                 help="scenario JSON file, or 'default'"),
    x0_tol_m: float | None = typer.Option(None, "--x0-tol-m", help="x0 tolerance [m] of "
                                          "the start domain (default: X0_TOL_M = 10 m)"),
    as_json: bool = typer.Option(False, "--json", help="print the description as JSON"),
) -> None:
    """The domains a-e with their bounds (and the part of each whose free drift enters the
    keep-out zone), x0's domain and distance, x0's one-orbit keep-out clearance, and the
    admissible sequences with their t_f ranges."""
    import numpy as np

    from ..errors import InputError
    from ..safety.start import koz_of, scenario_domain_overlaps, start_clearance
    from ..scenario.context import chief_elements
    from ..scenario.describe import describe_scenario
    from ..scenario.domains import X0_TOL_M, X0_TOL_MAX_M
    from ..scenario.inputs import load_scenario

    tol = X0_TOL_M if x0_tol_m is None else x0_tol_m
    if not 0.0 < tol <= X0_TOL_MAX_M:
        raise InputError("--x0-tol-m", f"must be in (0, {X0_TOL_MAX_M:g}] m, the largest "
                         f"that keeps the start domain unique (got {tol:g})")
    sc = load_scenario(scenario)
    rec = describe_scenario(sc, tol)
    c = start_clearance(chief_elements(sc.chief), np.asarray(sc.x0_roe_m, float), koz_of(sc))
    clearance = {"ratio": c.ratio, "range_m": c.range_m, "t_s": c.t_s, "clear": c.clear,
                 "koz": koz_of(sc).to_dict()}
    rec["x0"]["clearance"] = clearance
    overlaps = scenario_domain_overlaps(sc)
    for d in rec["domains"]:
        part = overlaps[d["name"]]
        d["keep_out"] = None if part is None else part.to_dict()
    rec["keep_out"] = [o.describe() for o in overlaps.values() if o is not None]
    if as_json:
        print(json.dumps(rec, indent=1))
        return
    _print(rec, clearance)
