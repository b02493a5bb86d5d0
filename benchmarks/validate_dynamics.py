"""Validation table: linear qnsROE model (Phi, Gamma, Psi) against the nonlinear truth.

Writes docs/VALIDATION.md. Reproduce with

    .venv/bin/python -m benchmarks.validate_dynamics

Linear model: Psi(t) Phi(t, t_j) (x_j + Gamma(t_j) u_j) on the 900 s node grid
(stm.propagate_linear). Truth: truth.propagate_relative (ECI two-body + J2, DOP853),
started with truth.initial_eci: mean -> osculating by truth.mean_to_osculating (all six
elements matched by one-orbit numerical averaging, the standard method); the comparison
columns use truth.mean_to_osculating_a (only the semi-major axis matched). The errors are
RTN position errors |r_lin - r_truth| [m], maximised over 60 samples per orbit (free
drift) or 10 per 900 s step (impulses). The script also times the mean -> osculating
maps for k = 2 and k = 142 bodies (verify's batch at N = 70).

The tolerances quoted here are the ones asserted in tests/astro/test_truth_validation.py;
keep the two in sync.
"""

from __future__ import annotations

import argparse
import datetime as dt
import math
import os
import platform
import re
import time
from pathlib import Path

import numpy as np

from benchmarks._record import cpu_model
from intentguide.astro import roe, stm, truth
from intentguide.astro.elements import KeplerElements

ROOT = Path(__file__).resolve().parents[1]
OUT_MD = ROOT / "docs" / "VALIDATION.md"
COMMAND = ".venv/bin/python -m benchmarks.validate_dynamics"
# The passive-safety section of VALIDATION.md is measured by the tests it
# names, not by this script; it is kept verbatim when the file is rewritten.
SAFETY_SECTION = "## Passive safety"


def kept_sections(text: str) -> str:
    """The hand-kept tail of VALIDATION.md: from the line that is exactly SAFETY_SECTION
    (not a longer heading that starts with it) to the end; "" when there is none."""
    m = re.search(rf"^{re.escape(SAFETY_SECTION)}[ \t]*$", text, flags=re.MULTILINE)
    return text[m.start():].rstrip("\n") if m else ""


# Default chief (interfaces.md, scenario JSON); only the mean anomaly varies.
CHIEF = dict(a_m=6738140.0, e=5.581e-4, i_rad=math.radians(51.64),
             raan_rad=math.radians(301.04), argp_rad=math.radians(26.18))
ANOMALIES = np.linspace(0.0, 2.0 * np.pi, 20)  # paper Table 4
DT_S = 900.0
ORBITS = (1, 5, 10)

# Tolerances asserted in tests/astro/test_truth_validation.py (keep in sync; measured
# values in docs/VALIDATION.md and next to each constant in the test file).
TOL_REL_RANGE = 2e-3        # free drift, and node by node one step: error <= this * range
TOL_NODE_REL_RANGE = 5e-3   # node by node, one free-drift orbit: error <= this * range
TOL_FREE_GROWTH_M = 0.015   # err(10 orbits) - err(1 orbit), free drift with da = 0 [m]
TOL_OPEN_LOOP_M = (0.8, 4.0, 8.0)  # with impulses, open loop, after 1 / 5 / 10 orbits [m]

# Initial qnsROE [m] (order da, dlambda, dex, dey, dix, diy): E/I configurations of
# interfaces.md (parallel dey = diy > 0, anti-parallel, V-bar only) plus a general state.
FREE_CASES: dict[str, list[float]] = {
    "parallel E/I, +V-bar 150": [0, 150, 0, 50, 0, 50],
    "parallel E/I 70, centred": [0, 0, 0, 70, 0, 70],
    "parallel E/I, -V-bar 200": [0, -200, 0, 50, 0, 50],
    "anti-parallel E/I, +V-bar 100": [0, 100, 0, 50, 0, -50],
    "V-bar only +250": [0, 250, 0, 0, 0, 0],
    "V-bar only -250": [0, -250, 0, 0, 0, 0],
    "general [5,100,30,20,25,40]": [5, 100, 30, 20, 25, 40],
}
TABLE_ANOMALY_IDX = (0, 5, 10, 15)  # rows printed per case; the max is over all 20

# Impulse plans (node index -> RTN dv [m/s], 1-3 cm/s). The tangential impulses cancel
# so that da returns to zero and the range stays within about 300 m over 10 orbits.
PLANS: dict[str, dict[int, list[float]]] = {
    "R 2 cm/s, N 2 cm/s": {0: [0.02, 0.0, 0.0], 3: [0.0, 0.0, 0.02]},
    "T +1 / -1 cm/s drift pair": {0: [0.0, 0.01, 0.0], 6: [0.0, -0.01, 0.0]},
    "mixed 1-3 cm/s, 3 burns": {0: [0.01, 0.01, -0.01], 2: [-0.02, -0.01, 0.015],
                                5: [0.0, 0.0, -0.02]},
}
IMPULSE_STARTS: dict[str, list[float]] = {
    "parallel E/I, +V-bar 150": [0, 150, 0, 50, 0, 50],
    "anti-parallel E/I, +V-bar 100": [0, 100, 0, 50, 0, -50],
    "V-bar only +250": [0, 250, 0, 0, 0, 0],
}
IMPULSE_ANOMALY_IDX = (0, 10)


def chief_at(mean_anomaly_rad: float) -> KeplerElements:
    return KeplerElements(mean_anomaly_rad=float(mean_anomaly_rad), **CHIEF)


def windowed_max(t: np.ndarray, err: np.ndarray, period_s: float) -> list[float]:
    return [float(err[t <= k * period_s + 1e-6].max()) for k in ORBITS]


def free_drift(chief: KeplerElements, x0: np.ndarray, match: truth.MeanMatch = "all"
               ) -> tuple[list[float], float]:
    """Max RTN error over 1/5/10 orbits of free drift, and the max range [m]."""
    T = chief.period_s
    t = np.linspace(0.0, ORBITS[-1] * T, 60 * ORBITS[-1] + 1)
    lin = np.einsum("tij,tjk,k->ti", stm.rtn_map(chief, t), stm.stm_j2(chief, 0.0, t), x0)
    tr = truth.propagate_relative(chief, x0, t, match=match)
    err = np.linalg.norm(lin[:, :3] - tr.rtn_m, axis=1)
    return windowed_max(t, err, T), float(np.linalg.norm(tr.rtn_m, axis=1).max())


def plan_arrays(chief: KeplerElements, plan: dict[int, list[float]]
                ) -> tuple[np.ndarray, np.ndarray]:
    n_nodes = int(math.ceil(ORBITS[-1] * chief.period_s / DT_S))
    t_nodes = DT_S * np.arange(n_nodes + 1)
    dv = np.zeros((n_nodes, 3))
    for j, u in plan.items():
        dv[j] = u
    return t_nodes, dv


def dense_linear(chief: KeplerElements, x_nodes: np.ndarray, t_nodes: np.ndarray,
                 dv: np.ndarray, per_step: int = 10) -> tuple[np.ndarray, np.ndarray]:
    """Linear RTN position between nodes: Psi(t) Phi(t, t_j) (x_j + Gamma_j u_j)."""
    tau = np.linspace(0.0, DT_S, per_step, endpoint=False)
    t = (t_nodes[:-1, None] + tau[None, :])
    post = x_nodes[:-1] + np.einsum("nij,nj->ni", stm.control_matrix(chief, t_nodes[:-1]), dv)
    x = np.einsum("nsij,nj->nsi", stm.stm_j2(chief, t_nodes[:-1, None], t), post)
    t_all = np.concatenate([t.ravel(), t_nodes[-1:]])
    x_all = np.concatenate([x.reshape(-1, 6), x_nodes[-1:]])
    r = np.einsum("tij,tj->ti", stm.rtn_map(chief, t_all), x_all)[:, :3]
    return t_all, r


def node_by_node(chief: KeplerElements, x_nodes: np.ndarray, t_nodes: np.ndarray,
                 dv: np.ndarray, match: truth.MeanMatch = "all"
                 ) -> tuple[float, float, float, float]:
    """Restart the truth from each node's planned state (mean chief at t_j, planned ROE),
    apply u_j, drift one orbit. Returns the max error over the first 900 s step, over the
    orbit, and the max over nodes of (orbit error / that run's max range) and of (step
    error / that range).
    """
    T = chief.period_s
    tl = np.unique(np.concatenate([np.linspace(0.0, T, 61), np.linspace(0.0, DT_S, 11)]))
    step = tl <= DT_S + 1e-6
    worst_step = worst_orbit = worst_ratio = worst_step_ratio = 0.0
    for j in range(t_nodes.size):  # the last node x_N drifts too (passive safety)
        u = dv[j] if j < dv.shape[0] else np.zeros(3)
        cj = KeplerElements(*chief.at(t_nodes[j]))  # chief mean elements at the node epoch
        imp = [(0.0, u)] if np.any(u) else None
        tr = truth.propagate_relative(cj, x_nodes[j], tl, impulses=imp, match=match)
        post = x_nodes[j] + stm.control_matrix(cj, 0.0) @ u
        lin = np.einsum("tij,tjk,k->ti", stm.rtn_map(cj, tl), stm.stm_j2(cj, 0.0, tl), post)
        err = np.linalg.norm(lin[:, :3] - tr.rtn_m, axis=1)
        # the sample at t = 0 is pre-impulse in the truth: compare positions only (continuous)
        worst_step = max(worst_step, float(err[step].max()))
        worst_orbit = max(worst_orbit, float(err.max()))
        rng = float(np.linalg.norm(tr.rtn_m, axis=1).max())
        worst_ratio = max(worst_ratio, float(err.max()) / rng)
        worst_step_ratio = max(worst_step_ratio, float(err[step].max()) / rng)
    return worst_step, worst_orbit, worst_ratio, worst_step_ratio


def with_impulses(chief: KeplerElements, x0: np.ndarray, plan: dict[int, list[float]]
                  ) -> dict[str, float | list[float]]:
    """Open-loop errors after 1 / 5 / 10 orbits and node-by-node errors, with the standard
    (all elements) and the a-only start; 'range' is the open-loop truth's max range."""
    t_nodes, dv = plan_arrays(chief, plan)
    x_nodes = stm.propagate_linear(chief, x0, t_nodes, dv)
    t, r_lin = dense_linear(chief, x_nodes, t_nodes, dv)
    imp = [(float(t_nodes[j]), dv[j]) for j in range(dv.shape[0]) if np.any(dv[j])]
    out: dict[str, float | list[float]] = {}
    for match, tag in (("all", ""), ("a", "_a")):
        tr = truth.propagate_relative(chief, x0, t, impulses=imp, match=match)
        err = np.linalg.norm(r_lin - tr.rtn_m, axis=1)
        out["open" + tag] = windowed_max(t, err, chief.period_s)
        (out["step" + tag], out["orbit" + tag], out["ratio" + tag],
         out["step_ratio" + tag]) = node_by_node(chief, x_nodes, t_nodes, dv, match=match)
        if match == "all":
            out["range"] = float(np.linalg.norm(tr.rtn_m, axis=1).max())
    return out


# --- cost of the mean -> osculating maps -----------------------------------------------
def map_cost(k: int, repeats: int = 7) -> dict[str, float]:
    """Median wall time [s] of each map for k bodies: k/2 chief epochs 900 s apart and a
    deputy for each (the batch of scp.verify.truth_drift_arcs; k = 142 is N = 70)."""
    chief = chief_at(0.3)
    J = k // 2
    rng = np.random.default_rng(0)
    x = rng.uniform(-200.0, 200.0, (J, 6))
    x[:, 0] = rng.uniform(-5.0, 5.0, J)
    c = chief.at(DT_S * np.arange(J))
    oe = np.concatenate([c, roe.roe_to_oe(c, x)])
    out = {}
    for name, f in (("all", truth.mean_to_osculating), ("a", truth.mean_to_osculating_a)):
        f(oe)
        ts = []
        for _ in range(repeats):
            t0 = time.perf_counter()
            f(oe)
            ts.append(time.perf_counter() - t0)
        out[name] = float(np.median(ts))
    out["residual"] = float(np.abs(truth.mean_residual_m(oe, truth.mean_to_osculating(oe))).max())
    return out


# --- report ---------------------------------------------------------------------------
def fmt(v: list[float]) -> str:
    return " / ".join(f"{x:.2f}" for x in v)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", type=Path, default=OUT_MD)
    args = ap.parse_args()
    t_start = time.perf_counter()

    free_rows, free_summary = [], []
    worst_free = [0.0, 0.0, 0.0]
    worst_free_a = [0.0, 0.0, 0.0]
    worst_ratio = worst_ratio_a = worst_growth = 0.0
    worst_centred = [0.0, 0.0]  # max 10-orbit error for da = 0 states, all / a only
    case_max: dict[str, tuple[list[float], list[float]]] = {}
    for name, x in FREE_CASES.items():
        x0 = np.asarray(x, float)
        per_m = []
        for k, M in enumerate(ANOMALIES):
            chief = chief_at(M)
            e, rng = free_drift(chief, x0)
            e_a, _ = free_drift(chief, x0, match="a")
            per_m.append((e, rng, e_a))
            if k in TABLE_ANOMALY_IDX:
                free_rows.append(f"| {name} `{x}` | {math.degrees(M):.1f} | {rng:.0f} | "
                                 f"{fmt(e)} | {fmt(e_a)} | {TOL_REL_RANGE * rng:.2f} |")
        emax = [max(p[0][i] for p in per_m) for i in range(3)]
        emax_a = [max(p[2][i] for p in per_m) for i in range(3)]
        case_max[name] = (emax, emax_a)
        rmax = max(p[1] for p in per_m)
        ratio = max(max(p[0]) / p[1] for p in per_m)
        ratio_a = max(max(p[2]) / p[1] for p in per_m)
        growth = max(p[0][2] - p[0][0] for p in per_m)
        worst_free = [max(a, b) for a, b in zip(worst_free, emax, strict=True)]
        worst_free_a = [max(a, b) for a, b in zip(worst_free_a, emax_a, strict=True)]
        worst_ratio, worst_ratio_a = max(worst_ratio, ratio), max(worst_ratio_a, ratio_a)
        drifting = x0[0] != 0.0
        if not drifting:
            worst_growth = max(worst_growth, growth)
            worst_centred = [max(worst_centred[0], emax[2]), max(worst_centred[1], emax_a[2])]
        gtol = "-" if drifting else f"{TOL_FREE_GROWTH_M:.3f}"
        free_summary.append(
            f"| {name} `{x}` | {rmax:.0f} | {fmt(emax)} | {ratio * 1e3:.2f} | {growth:.3f} | "
            f"{TOL_REL_RANGE * rmax:.2f} ({TOL_REL_RANGE * 1e3:.1f}e-3 x range) / {gtol} | "
            f"{fmt(emax_a)} | {ratio_a * 1e3:.2f} |")
        print(name, fmt(emax), f"ratio {ratio:.2e} growth {growth:.2f} | a only {fmt(emax_a)}",
              flush=True)

    imp_rows = []
    worst_imp = [0.0, 0.0, 0.0]
    worst_imp_a = [0.0, 0.0, 0.0]
    worst_step = worst_orbit = worst_node_ratio = worst_step_a = worst_orbit_a = 0.0
    worst_step_ratio = 0.0
    for sname, x in IMPULSE_STARTS.items():
        x0 = np.asarray(x, float)
        for pname, plan in PLANS.items():
            for k in IMPULSE_ANOMALY_IDX:
                r = with_impulses(chief_at(ANOMALIES[k]), x0, plan)
                e, e_a = r["open"], r["open_a"]
                worst_imp = [max(a, b) for a, b in zip(worst_imp, e, strict=True)]
                worst_imp_a = [max(a, b) for a, b in zip(worst_imp_a, e_a, strict=True)]
                worst_step, worst_orbit = max(worst_step, r["step"]), max(worst_orbit,
                                                                          r["orbit"])
                worst_step_a = max(worst_step_a, r["step_a"])
                worst_orbit_a = max(worst_orbit_a, r["orbit_a"])
                worst_node_ratio = max(worst_node_ratio, r["ratio"])
                worst_step_ratio = max(worst_step_ratio, r["step_ratio"])
                imp_rows.append(
                    f"| {sname} `{x}` | {pname} | {math.degrees(ANOMALIES[k]):.1f} "
                    f"| {r['range']:.0f} | {fmt(e)} | {fmt(list(TOL_OPEN_LOOP_M))} "
                    f"| {r['step']:.2f} | {r['orbit']:.2f} "
                    f"| {r['step_ratio'] * 1e3:.2f} / {r['ratio'] * 1e3:.2f} "
                    f"| {fmt(e_a)} | {r['step_a']:.2f} / {r['orbit_a']:.2f} |")
                print(sname, pname, k, fmt(e), f"{r['step']:.2f} {r['orbit']:.2f} "
                      f"{r['ratio']:.2e} {r['range']:.0f} | a only {fmt(e_a)} "
                      f"{r['step_a']:.2f} {r['orbit_a']:.2f}", flush=True)

    x_gen = np.asarray(FREE_CASES["general [5,100,30,20,25,40]"], float)
    gen_all, gen_a = case_max["general [5,100,30,20,25,40]"]
    gen_circ = [free_drift(KeplerElements(mean_anomaly_rad=M, **dict(CHIEF, e=1e-7)),
                           x_gen)[0][2] for M in (0.0, 3.0)]
    cost = {k: map_cost(k) for k in (2, 142)}
    elapsed = time.perf_counter() - t_start
    chief0 = chief_at(0.0)
    lines = [
        "# Dynamics validation",
        "",
        "Linear qnsROE model (Koenig et al. 2017 J2 STM `stm_j2`, near-circular `control_matrix`"
        " Gamma and `rtn_map` Psi) against the independent nonlinear truth "
        "(`truth.propagate_relative`: ECI two-body + J2, the DOP853 tableau at a fixed step; "
        "it agrees with scipy's adaptive DOP853 at rtol 1e-12 within 4e-6 m on these cases, "
        "section 'Truth integrator'). "
        "Generated by the script; do not edit by hand.",
        "",
        f"- Command: `{COMMAND}`",
        f"- Date: {dt.datetime.now().astimezone().strftime('%Y-%m-%d %H:%M %Z')}",
        f"- Machine: {platform.platform()}, {cpu_model()}, Python {platform.python_version()},"
        f" numpy {np.__version__}, {os.cpu_count()} cores, load average at the end "
        f"{os.getloadavg()[0]:.1f} (shared machine: timings are indicative); "
        f"run time {elapsed:.0f} s",
        f"- Chief (mean elements, interfaces.md): a = {CHIEF['a_m']:.0f} m, e = {CHIEF['e']},"
        " i = 51.64 deg, RAAN = 301.04 deg, argp = 26.18 deg; mean anomaly M from "
        f"linspace(0, 2 pi, 20); period T = {chief0.period_s:.1f} s.",
        "- Error: RTN position |Psi x_lin - r_truth| in metres, maximised over t <= 1, 5, 10 T"
        " (60 samples per orbit for free drift, 10 per 900 s step with impulses). "
        "'range' is the largest truth range over the run.",
        "- Tolerances are those asserted in `tests/astro/test_truth_validation.py`.",
        "",
        "## Mean versus osculating",
        "",
        "The STM, Gamma and Psi act on mean elements; the truth integrates osculating states. "
        "`truth.initial_eci` builds the deputy's mean elements exactly from the chief's mean "
        "elements and the qnsROE (`roe.roe_to_oe`), then converts both spacecraft to "
        "osculating elements. Standard method (all columns unless marked 'a only'): "
        "`truth.mean_to_osculating` chooses all six osculating elements (a, ex, ey, i, RAAN, "
        "u) so that their averages over one truth orbit (each body's own period of its mean "
        "argument of latitude, trapezoidal rule on 65 epochs) equal the averages of the "
        "secularly drifting mean elements, by fixed-point iteration (3 truth runs; the "
        "residual of "
        "every element, times a, is below 2e-3 m, and below 3e-5 m between the two "
        "spacecraft; `tests/astro/test_mean_osculating.py`). Comparison ('a only'): "
        "`truth.mean_to_osculating_a` matches only the one-orbit average of a "
        "(dynamics.md's numerical recipe) and takes the other mean elements as osculating; "
        "it removes the mean-da error that drifts the deputy metres per orbit, but leaves "
        "the difference between the J2 short-period terms of e, i, RAAN and u at the two "
        "spacecraft, a nearly constant RTN offset of order J2 x separation "
        f"(up to {worst_ratio_a * 1e3:.1f}e-3 x range here, depending on the chief's mean "
        "anomaly). Matching every element removes that offset: after 10 orbits the da = 0 "
        f"states stay within {worst_centred[0]:.2f} m (a only: {worst_centred[1]:.2f} m; "
        "dynamics.md reports 0.15-0.35 m for its da = 0 rows with an independent "
        "implementation), and the largest error over all cases falls from "
        f"{worst_ratio_a * 1e3:.1f}e-3 to {worst_ratio * 1e3:.2f}e-3 x range. "
        "The drifting general state (da = 5 m, range up to 453 m) reaches "
        f"{gen_all[2]:.2f} m after 10 orbits (a only {gen_a[2]:.2f} m; dynamics.md: 0.37 m); "
        "its growth is a small error of the linear model in the along-track drift and "
        "the O(e) terms of Psi that grow with dlambda: with a near-circular chief "
        f"(e = 1e-7, M = 0 and 3 rad) it is {fmt(gen_circ)} m after 10 orbits. "
        "With J2 off in both models and a near-circular chief (e = 1e-7) the error falls "
        "below 1e-4 x range (`test_two_body_limit_is_exact_to_second_order`), so what "
        "remains with J2 is the first-order, near-circular reading of Psi and the STM "
        "(O(e) and O(J2 x range) terms) rather than the initialisation.",
        "",
        "Cost of the maps (median of 7 calls; k bodies integrated together, k/2 chief epochs "
        "900 s apart with a deputy each, as in `scp.verify.truth_drift_arcs`; k = 142 is "
        "N = 70):",
        "",
        "| bodies k | `mean_to_osculating` (3 iterations) [s] | `mean_to_osculating_a` "
        "(3 iterations) [s] | max residual, all elements [m] |",
        "|---|---|---|---|",
        *[f"| {k} | {c['all']:.3f} | {c['a']:.3f} | {c['residual']:.1e} |"
          for k, c in cost.items()],
        "",
        "## Free drift",
        "",
        "Maximum over all 20 chief mean anomalies:",
        "",
        "| initial qnsROE [m] | max range [m] | max error 1 / 5 / 10 orbits [m] "
        "| max error / range [1e-3] | max growth 1 -> 10 orbits [m] "
        "| test tolerance: error / growth [m] | a only: max error 1 / 5 / 10 orbits [m] "
        "| a only: max error / range [1e-3] |",
        "|---|---|---|---|---|---|---|---|",
        *free_summary,
        "",
        "The general state has da = 5 m, so it drifts (about 47 m per orbit) beyond 300 m; "
        "it is kept as the row dynamics.md reports and is not subject to the growth check.",
        "",
        "Selected anomalies:",
        "",
        "| initial qnsROE [m] | chief M [deg] | range [m] | error 1 / 5 / 10 orbits [m] "
        "| a only: error 1 / 5 / 10 orbits [m] | test tolerance [m] |",
        "|---|---|---|---|---|---|",
        *free_rows,
        "",
        f"Worst over all free-drift cases: {fmt(worst_free)} m after 1 / 5 / 10 orbits, "
        f"{worst_ratio * 1e3:.2f}e-3 x range; worst growth (da = 0) {worst_growth:.3f} m "
        f"(a only: {fmt(worst_free_a)} m, {worst_ratio_a * 1e3:.2f}e-3 x range). "
        f"Tests assert error <= {TOL_REL_RANGE * 1e3:.1f}e-3 x range "
        f"({TOL_REL_RANGE * 300:.2f} m at 300 m) and growth <= {TOL_FREE_GROWTH_M} m.",
        "",
        "## With impulses",
        "",
        "Impulses at 900 s nodes; the linear trajectory is `stm.propagate_linear` "
        "(x_{j+1} = Phi(t_{j+1}, t_j)(x_j + Gamma_j u_j)), the truth applies the same RTN "
        "impulses to the deputy at the node epochs. Open loop: one truth run over the "
        "whole plan (62 nodes, 10.1 orbits). Node by node: the truth restarts from each node's "
        "planned state (chief mean elements at t_j, `KeplerElements(*chief.at(t_j))`, and the "
        "planned qnsROE, through `truth.initial_eci`), applies u_j and drifts; the error is "
        "maximised over the first 900 s step and over one free-drift orbit (the passive-safety "
        "horizon), for every node including x_N. An impulse changes the mean da by an amount "
        "that Gamma predicts only to O(J2), so the open-loop error grows along-track with the "
        "horizon; restarting at every node keeps it bounded. That error comes from Gamma, "
        "not from the start, so matching all elements does not reduce it: the truth "
        "applies each impulse in the osculating RTN frame of the chief, which the J2 "
        "short-period terms turn by O(J2) ~ 1e-3 rad from the mean frame, and a 2 cm/s "
        "impulse turned by 1e-3 rad changes the mean da by about 0.03 m, 0.3 m along-track "
        "per orbit. Which way it turns depends on the osculating phase at the impulse, so "
        "the two starts give different open-loop figures "
        f"(worst after 10 orbits {worst_imp[2]:.2f} m, a only {worst_imp_a[2]:.2f} m).",
        "",
        "| initial qnsROE [m] | impulses (nodes of 900 s) | chief M [deg] | range [m] "
        "| open loop 1 / 5 / 10 orbits [m] | open-loop tolerance [m] "
        "| node by node, one step [m] | node by node, one orbit [m] "
        "| node by node, max error / range, step / orbit [1e-3] "
        "| a only: open loop 1 / 5 / 10 orbits [m] "
        "| a only: node by node, step / orbit [m] |",
        "|---|---|---|---|---|---|---|---|---|---|---|",
        *imp_rows,
        "",
        f"Worst: open loop {fmt(worst_imp)} m after 1 / 5 / 10 orbits; node by node "
        f"{worst_step:.2f} m (one step), {worst_orbit:.2f} m (one orbit), "
        f"{worst_step_ratio * 1e3:.2f}e-3 / {worst_node_ratio * 1e3:.2f}e-3 x range (one "
        f"step / one orbit; a only: open loop {fmt(worst_imp_a)} m, node by node "
        f"{worst_step_a:.2f} m / {worst_orbit_a:.2f} m). Tests assert open loop <= "
        f"{fmt(list(TOL_OPEN_LOOP_M))} m and node by node <= {TOL_REL_RANGE * 1e3:.1f}e-3 x "
        f"range (one step) and <= {TOL_NODE_REL_RANGE * 1e3:.1f}e-3 x range (one orbit: the "
        "impulse's mean-da error drifts for a whole orbit).",
        "",
        "Plans: " + "; ".join(
            f"{p}: " + ", ".join(f"node {j} {v} m/s" for j, v in plan.items())
            for p, plan in PLANS.items()) + ".",
        "",
    ]
    args.out.parent.mkdir(parents=True, exist_ok=True)
    old = args.out.read_text() if args.out.exists() else ""
    kept = kept_sections(old)
    if kept:
        lines += [kept, ""]
    args.out.write_text("\n".join(lines))
    print(f"wrote {args.out} in {elapsed:.0f} s")


if __name__ == "__main__":
    main()
