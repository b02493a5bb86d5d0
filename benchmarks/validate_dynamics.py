"""Validation table: linear qnsROE model (Phi, Gamma, Psi) against the nonlinear truth.

Writes docs/VALIDATION.md. Reproduce with

    .venv/bin/python benchmarks/validate_dynamics.py

Linear model: Psi(t) Phi(t, t_j) (x_j + Gamma(t_j) u_j) on the 900 s node grid
(stm.propagate_linear). Truth: truth.propagate_relative (ECI two-body + J2, DOP853),
started with truth.initial_eci (mean -> osculating by matching the one-orbit average of a).
The errors are RTN position errors |r_lin - r_truth| [m], maximised over 60 samples per
orbit (free drift) or 10 per 900 s step (impulses).

The tolerances quoted here are the ones asserted in tests/astro/test_truth_validation.py;
keep the two in sync.
"""

from __future__ import annotations

import argparse
import datetime as dt
import math
import platform
import time
from pathlib import Path

import numpy as np

from intentguide.astro import roe, stm, truth
from intentguide.astro.elements import KeplerElements

ROOT = Path(__file__).resolve().parents[1]
OUT_MD = ROOT / "docs" / "VALIDATION.md"
COMMAND = ".venv/bin/python benchmarks/validate_dynamics.py"

# Default chief (interfaces.md, scenario JSON); only the mean anomaly varies.
CHIEF = dict(a_m=6738140.0, e=5.581e-4, i_rad=math.radians(51.64),
             raan_rad=math.radians(301.04), argp_rad=math.radians(26.18))
ANOMALIES = np.linspace(0.0, 2.0 * np.pi, 20)  # paper Table 4
DT_S = 900.0
ORBITS = (1, 5, 10)

# Tolerances asserted in tests/astro/test_truth_validation.py (keep in sync).
TOL_REL_RANGE = 8e-3        # free drift and node by node: error <= TOL_REL_RANGE * max range
TOL_FREE_GROWTH_M = 0.3     # err(10 orbits) - err(1 orbit), free drift with da = 0 [m]
TOL_OPEN_LOOP_M = (1.5, 3.5, 6.0)  # with impulses, open loop, after 1 / 5 / 10 orbits [m]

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


def free_drift(chief: KeplerElements, x0: np.ndarray, start_eci=None
               ) -> tuple[list[float], float]:
    """Max RTN error over 1/5/10 orbits of free drift, and the max range [m]."""
    T = chief.period_s
    t = np.linspace(0.0, ORBITS[-1] * T, 60 * ORBITS[-1] + 1)
    lin = np.einsum("tij,tjk,k->ti", stm.rtn_map(chief, t), stm.stm_j2(chief, 0.0, t), x0)
    tr = truth.propagate_relative(chief, x0, t, start_eci=start_eci)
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
                 dv: np.ndarray) -> tuple[float, float, float]:
    """Restart the truth from each node's planned state (mean chief at t_j, planned ROE),
    apply u_j, drift one orbit. Returns the max error over the first 900 s step, over the
    orbit, and the max over nodes of (orbit error / that run's max range).
    """
    T = chief.period_s
    tl = np.unique(np.concatenate([np.linspace(0.0, T, 61), np.linspace(0.0, DT_S, 11)]))
    step = tl <= DT_S + 1e-6
    worst_step = worst_orbit = worst_ratio = 0.0
    for j in range(t_nodes.size):  # the last node x_N drifts too (passive safety)
        u = dv[j] if j < dv.shape[0] else np.zeros(3)
        cj = KeplerElements(*chief.at(t_nodes[j]))  # chief mean elements at the node epoch
        imp = [(0.0, u)] if np.any(u) else None
        tr = truth.propagate_relative(cj, x_nodes[j], tl, impulses=imp)
        post = x_nodes[j] + stm.control_matrix(cj, 0.0) @ u
        lin = np.einsum("tij,tjk,k->ti", stm.rtn_map(cj, tl), stm.stm_j2(cj, 0.0, tl), post)
        err = np.linalg.norm(lin[:, :3] - tr.rtn_m, axis=1)
        # the sample at t = 0 is pre-impulse in the truth: compare positions only (continuous)
        worst_step = max(worst_step, float(err[step].max()))
        worst_orbit = max(worst_orbit, float(err.max()))
        worst_ratio = max(worst_ratio, float(err.max() / np.linalg.norm(tr.rtn_m, axis=1).max()))
    return worst_step, worst_orbit, worst_ratio


def with_impulses(chief: KeplerElements, x0: np.ndarray, plan: dict[int, list[float]]
                  ) -> tuple[list[float], float, float, float, float]:
    t_nodes, dv = plan_arrays(chief, plan)
    x_nodes = stm.propagate_linear(chief, x0, t_nodes, dv)
    t, r_lin = dense_linear(chief, x_nodes, t_nodes, dv)
    imp = [(float(t_nodes[j]), dv[j]) for j in range(dv.shape[0]) if np.any(dv[j])]
    tr = truth.propagate_relative(chief, x0, t, impulses=imp)
    err = np.linalg.norm(r_lin - tr.rtn_m, axis=1)
    step, orbit, ratio = node_by_node(chief, x_nodes, t_nodes, dv)
    return (windowed_max(t, err, chief.period_s), step, orbit, ratio,
            float(np.linalg.norm(tr.rtn_m, axis=1).max()))


# --- experiment: match every mean element, not only a --------------------------------
def _nonsingular(oe: np.ndarray) -> np.ndarray:
    a, e, i, O, w, M = np.moveaxis(oe, -1, 0)
    return np.stack([a, e * np.cos(w), e * np.sin(w), i, O, w + M], axis=-1)


def _from_nonsingular(x: np.ndarray) -> np.ndarray:
    a, ex, ey, i, O, u = np.moveaxis(x, -1, 0)
    w = np.arctan2(ey, ex)
    return np.stack([a, np.hypot(ex, ey), i, O, w, u - w], axis=-1)


def mean_to_osculating_all(oe_mean: np.ndarray, iterations: int = 5, samples: int = 128
                           ) -> np.ndarray:
    """Osculating elements (k, 6) whose one-orbit averages of (a, ex, ey, i, RAAN, u) equal
    those of the secularly drifting mean elements (numerical averaging; experiment only)."""
    oe_mean = np.atleast_2d(oe_mean)
    T = max(KeplerElements(*m).period_s for m in oe_mean)
    t = np.linspace(0.0, T, samples, endpoint=False)
    target = np.stack([_nonsingular(KeplerElements(*m).at(t)).mean(axis=0) for m in oe_mean])
    osc = _nonsingular(oe_mean)
    for _ in range(iterations):
        traj = truth.propagate_eci(roe.oe_to_eci(_from_nonsingular(osc)), (0.0, T), t_eval=t)
        x = _nonsingular(roe.eci_to_oe(traj))  # (samples, k, 6)
        for col in (4, 5):  # unwrap angles in time, then onto the branch of the target
            x[..., col] = np.unwrap(x[..., col], axis=0)
            x[..., col] += 2 * np.pi * np.round((target[:, col] - x[..., col].mean(0))
                                                / (2 * np.pi))
        osc += target - x.mean(axis=0)
    return _from_nonsingular(osc)


def free_drift_all_matched(chief: KeplerElements, x0: np.ndarray) -> float:
    c = chief.as_array()
    osc = mean_to_osculating_all(np.stack([c, roe.roe_to_oe(c, x0)]))
    eci = roe.oe_to_eci(osc)
    return free_drift(chief, x0, start_eci=(eci[0], eci[1]))[0][-1]


# --- report ---------------------------------------------------------------------------
def cpu_model() -> str:
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or "unknown"


def fmt(v: list[float]) -> str:
    return " / ".join(f"{x:.2f}" for x in v)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", type=Path, default=OUT_MD)
    args = ap.parse_args()
    t_start = time.perf_counter()

    free_rows, free_summary = [], []
    matched = {False: [], True: []}  # all-elements-matched 10-orbit errors by da != 0
    worst_free = [0.0, 0.0, 0.0]
    worst_ratio = worst_growth = 0.0
    for name, x in FREE_CASES.items():
        x0 = np.asarray(x, float)
        per_m = []
        for k, M in enumerate(ANOMALIES):
            chief = chief_at(M)
            e, rng = free_drift(chief, x0)
            per_m.append((e, rng))
            if k in TABLE_ANOMALY_IDX:
                e_all = free_drift_all_matched(chief, x0)
                matched[bool(x0[0] != 0.0)].append(e_all)
                free_rows.append(f"| {name} `{x}` | {math.degrees(M):.1f} | {rng:.0f} | "
                                 f"{fmt(e)} | {e_all:.2f} | {TOL_REL_RANGE * rng:.2f} |")
        emax = [max(p[0][i] for p in per_m) for i in range(3)]
        rmax = max(p[1] for p in per_m)
        ratio = max(max(p[0]) / p[1] for p in per_m)
        growth = max(p[0][2] - p[0][0] for p in per_m)
        worst_free = [max(a, b) for a, b in zip(worst_free, emax, strict=True)]
        worst_ratio = max(worst_ratio, ratio)
        drifting = x0[0] != 0.0
        if not drifting:
            worst_growth = max(worst_growth, growth)
        gtol = "-" if drifting else f"{TOL_FREE_GROWTH_M:.1f}"
        free_summary.append(
            f"| {name} `{x}` | {rmax:.0f} | {fmt(emax)} | {ratio * 1e3:.1f} | {growth:.2f} | "
            f"{TOL_REL_RANGE * rmax:.2f} ({TOL_REL_RANGE * 1e3:.0f}e-3 x range) / {gtol} |")
        print(name, fmt(emax), f"ratio {ratio:.2e} growth {growth:.2f}", flush=True)

    imp_rows = []
    worst_imp = [0.0, 0.0, 0.0]
    worst_step = worst_orbit = worst_node_ratio = 0.0
    for sname, x in IMPULSE_STARTS.items():
        x0 = np.asarray(x, float)
        for pname, plan in PLANS.items():
            for k in IMPULSE_ANOMALY_IDX:
                chief = chief_at(ANOMALIES[k])
                e, step, orbit, nratio, rng = with_impulses(chief, x0, plan)
                worst_imp = [max(a, b) for a, b in zip(worst_imp, e, strict=True)]
                worst_step, worst_orbit = max(worst_step, step), max(worst_orbit, orbit)
                worst_node_ratio = max(worst_node_ratio, nratio)
                imp_rows.append(
                    f"| {sname} `{x}` | {pname} | {math.degrees(ANOMALIES[k]):.1f} | {rng:.0f} "
                    f"| {fmt(e)} | {fmt(list(TOL_OPEN_LOOP_M))} | {step:.2f} | {orbit:.2f} "
                    f"| {nratio * 1e3:.1f} |")
                print(sname, pname, k, fmt(e), f"{step:.2f} {orbit:.2f} {nratio:.2e} {rng:.0f}",
                      flush=True)

    elapsed = time.perf_counter() - t_start
    m0, m1 = matched[False], matched[True]
    chief0 = chief_at(0.0)
    lines = [
        "# Dynamics validation",
        "",
        "Linear qnsROE model (Koenig et al. 2017 J2 STM `stm_j2`, near-circular `control_matrix`"
        " Gamma and `rtn_map` Psi) against the independent nonlinear truth "
        "(`truth.propagate_relative`: ECI two-body + J2, scipy DOP853, rtol 1e-12). "
        "Generated by the script; do not edit by hand.",
        "",
        f"- Command: `{COMMAND}`",
        f"- Date: {dt.datetime.now().astimezone().strftime('%Y-%m-%d %H:%M %Z')}",
        f"- Machine: {platform.platform()}, {cpu_model()}, Python {platform.python_version()},"
        f" numpy {np.__version__}; run time {elapsed:.0f} s",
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
        "elements and the qnsROE (`roe.roe_to_oe`), then `truth.mean_to_osculating_a` "
        "chooses each spacecraft's osculating semi-major axis so that its osculating a, "
        "averaged over one truth orbit, equals the mean a (3 iterations, 64 samples); the other "
        "elements are used as osculating unchanged. Matching a removes the mean-da error that "
        "would otherwise drift the deputy metres per orbit (dynamics.md). What it does not "
        "remove is the difference between the J2 short-period terms of e, i, RAAN and u at the "
        "two spacecraft: it leaves a nearly constant RTN offset of order J2 x separation "
        f"(up to {worst_ratio * 1e3:.1f}e-3 x range here, depending on the chief's mean "
        "anomaly) and a small secular part through the resulting mean dex/dix/diy offsets. "
        "The column 'all elements matched' is an experiment (code in this script, not in the "
        "package): choosing all six osculating elements so that their one-orbit averages "
        "equal those of the mean elements removes most of the offset and its dependence on "
        f"the anomaly: {min(m0):.2f}-{max(m0):.2f} m after 10 orbits for the da = 0 states "
        "(dynamics.md reports 0.15-0.35 m for its da = 0 rows), but "
        f"{min(m1):.2f}-{max(m1):.2f} m for the drifting general state (dynamics.md: 0.37 m). "
        "With J2 "
        "off in both models and a near-circular chief (e = 1e-7) the error falls below "
        "1e-4 x range (`test_two_body_limit_is_exact_to_second_order`), so what remains is the "
        "mean/osculating handling and the O(e) terms of Psi, not the STM.",
        "",
        "## Free drift",
        "",
        "Maximum over all 20 chief mean anomalies:",
        "",
        "| initial qnsROE [m] | max range [m] | max error 1 / 5 / 10 orbits [m] "
        "| max error / range [1e-3] | max growth 1 -> 10 orbits [m] "
        "| test tolerance: error / growth [m] |",
        "|---|---|---|---|---|---|",
        *free_summary,
        "",
        "The general state has da = 5 m, so it drifts (about 47 m per orbit) beyond 300 m; "
        "it is kept as the row dynamics.md reports and is not subject to the growth check.",
        "",
        "Selected anomalies:",
        "",
        "| initial qnsROE [m] | chief M [deg] | range [m] | error 1 / 5 / 10 orbits [m] "
        "| 10 orbits, all elements matched (experiment) [m] | test tolerance [m] |",
        "|---|---|---|---|---|---|",
        *free_rows,
        "",
        f"Worst over all free-drift cases: {fmt(worst_free)} m after 1 / 5 / 10 orbits, "
        f"{worst_ratio * 1e3:.1f}e-3 x range; worst growth (da = 0) {worst_growth:.2f} m. "
        f"Tests assert error <= {TOL_REL_RANGE * 1e3:.0f}e-3 x range (2.4 m at 300 m) and "
        f"growth <= {TOL_FREE_GROWTH_M} m.",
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
        "horizon; restarting at every node keeps it bounded.",
        "",
        "| initial qnsROE [m] | impulses (nodes of 900 s) | chief M [deg] | range [m] "
        "| open loop 1 / 5 / 10 orbits [m] | open-loop tolerance [m] "
        "| node by node, one step [m] | node by node, one orbit [m] "
        "| node by node, max error / range [1e-3] |",
        "|---|---|---|---|---|---|---|---|---|",
        *imp_rows,
        "",
        f"Worst: open loop {fmt(worst_imp)} m after 1 / 5 / 10 orbits; node by node "
        f"{worst_step:.2f} m (one step), {worst_orbit:.2f} m (one orbit), "
        f"{worst_node_ratio * 1e3:.1f}e-3 x range. Tests assert open loop <= "
        f"{fmt(list(TOL_OPEN_LOOP_M))} m and node by node <= {TOL_REL_RANGE * 1e3:.0f}e-3 x "
        "range.",
        "",
        "Plans: " + "; ".join(
            f"{p}: " + ", ".join(f"node {j} {v} m/s" for j, v in plan.items())
            for p, plan in PLANS.items()) + ".",
        "",
    ]
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text("\n".join(lines))
    print(f"wrote {args.out} in {elapsed:.0f} s")


if __name__ == "__main__":
    main()
