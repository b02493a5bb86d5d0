"""The passive-safety report of a trajectory (schema intentguide.safety/1) and its words.

For every burn j (|u_j| > BURN_MIN_MPS) and the final node: the free drift that follows if
control is lost right after the burn (from x_j + Gamma_j u_j) and, for burns, the drift if
the burn is missed (from x_j), over the horizon of H chief orbits,
- in the linear model (stm.py) and in the nonlinear J2 truth (astro.truth: every start
  mapped mean -> osculating, all bodies integrated together);
- minimum range and keep-out distance ratio d (< 1 inside, koz.py) with the drift time of
  closest approach;
- the chance constraint's max c on the dense grid (what the optimizer guarantees: c <= 0);
- optionally a seeded Monte Carlo (montecarlo.py) over navigation and execution errors,
  in the nonlinear J2 truth over the whole horizon (3-D range to the zone at every Monte
  Carlo epoch; `montecarlo.truth_drift_hits`), or in the linear model when the truth is
  off: the violation probability per burn (after it, and if it is missed) and for the
  whole trajectory (a draw violates if any burn's drift after it does; the burns' errors
  are drawn independently), each with its Clopper-Pearson interval, beside the design
  risk (the separation model: Delta = 1.35e-3 for each whole drift, the 6-D confidence
  ellipsoid; the paper's: 1.35e-3 per drift sample, one-sided 3 sigma).
A burn is an impulse of at least the minimum impulse (`min_impulse_mps`, the operator's
setting of `scp.burns`, default astro.constants.MIN_IMPULSE_DEFAULT_MPS), in either model:
the burns the report analyses are the burns that are executed and exported. What is
guaranteed is `guarantee_sentence`; the missed-burn drifts are guaranteed too when the plan
was solved with missed-burn rows (`missed_burn_safe`), else reported only.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field, fields, replace
from typing import Any

import numpy as np

from ..astro.constants import MIN_IMPULSE_DEFAULT_MPS
from ..astro.elements import KeplerElements
from ..astro.stm import control_matrix, rtn_map, stm_j2
from .covariance import Q_SIGMA, design_risk_per_drift, normal_sf, q_for
from .draws import MC_METHOD_DEFAULT, check_mc_method
from .koz import KeepOutZone
from .montecarlo import CONFIDENCE, clopper_pearson, drift_hits, truth_drift_hits
from .passive import (
    DENSE_FACTOR,
    SAFETY_MODEL_DEFAULT,
    SAMPLES_PER_ORBIT,
    dense_values,
    drift_samples,
)
from .plan_truth import PlanTruth, drift_rtn

SAFETY_SCHEMA = "intentguide.safety/1"
MC_SAMPLES_PER_ORBIT = 100     # Monte Carlo drift samples per orbit (2x the optimizer's)
TRUTH_SAMPLES_PER_ORBIT = 240  # truth / linear comparison epochs per orbit of drift
# Linear model vs truth along a free drift, per orbit of drift (docs/VALIDATION.md: the
# linear J2 model's error grows along-track with the drift; measured on the test cases).
LINEAR_VS_TRUTH_M_PER_ORBIT = 1.0

GUARANTEE = {
    "separation": ("no keep-out violation for {h} of free drift after any burn{missed}, "
                   "with probability at least 99.865 % for each drift under the stated "
                   "navigation and execution errors (separating-plane model)"),
    "paper": ("no keep-out violation for {h} of free drift after any burn{missed}, at 3 "
              "sigma of the stated navigation and execution errors, per sample (the paper's "
              "quadratic model)")}


@dataclass(frozen=True)
class DriftArcs:
    """The free drifts a safety report was computed on, for its figure and the console's
    drift fan: the drift offsets tau_s (T,) [s], per arc its kind (`after_burn`, `final`,
    `missed_burn`) and start node, the linear-model RTN positions (k, T, 3) [m] and the
    nonlinear truth's (None when the truth was not run)."""

    tau_s: np.ndarray
    kinds: tuple[str, ...]
    nodes: np.ndarray
    linear_rtn_m: np.ndarray
    truth_rtn_m: np.ndarray | None

    @property
    def rtn_m(self) -> np.ndarray:
        """The arcs drawn and reported: the truth's when computed, else the linear model's."""
        return self.truth_rtn_m if self.truth_rtn_m is not None else self.linear_rtn_m

    @property
    def source(self) -> str:
        """"truth" or "linear": which model `rtn_m` comes from."""
        return "truth" if self.truth_rtn_m is not None else "linear"


@dataclass(frozen=True)
class SafetyReport:
    """The passive-safety report of a trajectory (intentguide.safety/1, docs/FORMATS.md):
    the fields of safety.json in file order, the drift arcs it was computed on (`arcs`,
    not written) and the burn plan's record (`scp.certify`; None when made without one).
    Entries, worst cases, the keep-out zone and the Monte Carlo summary are the file's
    JSON objects."""

    keep_out: dict[str, Any]
    drift_orbits: float
    drift_horizon_s: float
    beta: float
    q_sigma: float
    design_risk_per_sample: float
    design_risk_per_drift: float | None
    safety_model: str
    dense_grid_samples: int
    max_c_dense: float
    chance_constraint_holds: bool
    n_burns: int
    burn_min_mps: float
    missed_burn_safe: bool
    max_c_dense_missed: float | None
    worst_after_burn: dict[str, Any]
    worst_missed_burn: dict[str, Any] | None
    truth: bool
    monte_carlo: dict[str, Any] | None
    entries: list[dict[str, Any]]
    timing_s: dict[str, float]
    status: str
    chance_constraint_holds_missed: bool | None
    guarantee: str
    arcs: DriftArcs = field(repr=False, compare=False)
    burn_plan: dict[str, Any] | None = None

    def to_json(self) -> dict[str, Any]:
        """safety.json's dict (the arcs left out)."""
        out: dict[str, Any] = {"schema": SAFETY_SCHEMA}
        for f in fields(self):
            if f.name not in ("arcs", "burn_plan"):
                out[f.name] = getattr(self, f.name)
        if self.burn_plan is not None:
            out["burn_plan"] = self.burn_plan
        return out

    def with_burn_plan(self, record: dict[str, Any]) -> SafetyReport:
        """This report with the burn plan's record (`scp.burns.BurnPlan.to_json`)."""
        return replace(self, burn_plan=record)


def _orbits(h: float) -> str:
    return f"{h:g} orbit" + ("" if h == 1 else "s")


def guarantee_sentence(drift_orbits: float, p_mc: float | None = None,
                       ci: tuple[float, float] | None = None, n_mc: int = 0,
                       model: str = "separation", missed: bool = False,
                       mc_truth: bool = True) -> str:
    """The exact guarantee of a converged plan, for README, docs and the CLI summary."""
    s = GUARANTEE[model].format(h=_orbits(drift_orbits),
                                missed=" and if any burn is missed" if missed else "")
    if p_mc is None:
        return s + "; Monte Carlo not run"
    tail = (f" (95 % interval [{ci[0]:.2e}, {ci[1]:.2e}], {n_mc} draws per burn)"
            if ci is not None else "")
    where = "nonlinear J2 truth" if mc_truth else "linear model"
    return s + f"; Monte Carlo estimate in the {where} p = {p_mc:.2e}{tail}"


def design_risk(q: float = Q_SIGMA) -> float:
    """Delta = P(N(0,1) > q): the per-sample risk of the q-sigma chance constraint."""
    return normal_sf(q)


def truth_tau(chief: KeplerElements, drift_orbits: float) -> np.ndarray:
    """Drift offsets [s] of the report's truth and linear arcs: TRUTH_SAMPLES_PER_ORBIT per
    orbit over drift_orbits chief orbits, both ends included."""
    n_tau = max(2, int(np.ceil(TRUTH_SAMPLES_PER_ORBIT * drift_orbits)) + 1)
    return np.linspace(0.0, chief.period_s * drift_orbits, n_tau)


def _linear_arcs(chief: KeplerElements, t_start_s: np.ndarray, starts: np.ndarray,
                 tau_s: np.ndarray) -> np.ndarray:
    """Linear-model RTN positions (k, T, 3): Psi(t + tau) Phi(t + tau, t) x."""
    ti = t_start_s[:, None] + tau_s[None, :]
    y = np.einsum("ktab,kb->kta", stm_j2(chief, t_start_s[:, None], ti), starts)
    return np.einsum("ktab,ktb->kta", rtn_map(chief, ti)[..., :3, :], y)


def _closest(tau: np.ndarray, rtn: np.ndarray, koz: KeepOutZone) -> dict[str, np.ndarray]:
    d = koz.distance_ratio(rtn)                                        # (k, T)
    r = np.linalg.norm(rtn, axis=-1)
    i = np.argmin(d, axis=1)
    k = np.arange(d.shape[0])
    return {"d": d[k, i], "tca": tau[i], "range": r.min(axis=1), "range_at_tca": r[k, i]}


def safety_report(chief: KeplerElements, t_s: np.ndarray, x: np.ndarray, u: np.ndarray,
                  koz: KeepOutZone, beta: float, drift_orbits: float, mc: int = 0,
                  seed: int = 0, truth: bool = True,
                  samples_per_orbit: int = SAMPLES_PER_ORBIT,
                  status: str = "converged", model: str = SAFETY_MODEL_DEFAULT,
                  missed_burn_safe: bool = False,
                  min_impulse_mps: float = MIN_IMPULSE_DEFAULT_MPS,
                  shared: PlanTruth | None = None, mc_method: str = MC_METHOD_DEFAULT
                  ) -> SafetyReport:
    """The report (module docstring), with the drift arcs it was computed on. `status` is the
    solver's: only a converged plan carries the guarantee; `model` the safety model it was
    solved under (passive.SAFETY_MODELS); `shared`: the trajectory's truth starts and
    drifts computed once (`plan_truth.PlanTruth`; the same results); mc_method: how the
    truth Monte Carlo propagates its draws (`montecarlo.MC_METHODS`)."""
    check_mc_method(mc_method)
    t0 = time.perf_counter()
    t = np.asarray(t_s, float)
    J = t.size
    c_dense, _ = dense_values(chief, t, x, u, koz, beta, drift_orbits,
                              samples_per_orbit * DENSE_FACTOR, model=model)
    c_node = c_dense.max(axis=1)
    c_missed = None
    if missed_burn_safe:
        cm, _ = dense_values(chief, t, x, u, koz, beta, drift_orbits,
                             samples_per_orbit * DENSE_FACTOR, model=model, missed=True)
        c_missed = cm.max(axis=1)
    dvn = np.linalg.norm(u, axis=1)
    burn_min = float(min_impulse_mps)
    burns = np.flatnonzero((dvn > 0.0) & (dvn >= burn_min))
    gam = control_matrix(chief, t)
    post = x.copy()
    post[:-1] += np.einsum("jab,jb->ja", gam[:-1], u)
    # starts: after each burn, the final node, then each burn missed
    nodes = np.concatenate([burns, [J - 1], burns])
    starts = np.concatenate([post[burns], x[-1:], x[burns]])
    kinds = ["after_burn"] * burns.size + ["final"] + ["missed_burn"] * burns.size
    T = chief.period_s * drift_orbits
    tau = truth_tau(chief, drift_orbits)
    lin = _linear_arcs(chief, t[nodes], starts, tau)
    lin_c = _closest(tau, lin, koz)
    t_lin = time.perf_counter() - t0
    tru = tru_c = None
    t_truth = 0.0
    if truth:
        t1 = time.perf_counter()
        tru = drift_rtn(chief, t[nodes], starts, tau, shared)
        tru_c = _closest(tau, tru, koz)
        t_truth = time.perf_counter() - t1
    # Monte Carlo
    mc_post = mc_miss = None
    p_any = ci_any = None
    t_mc = 0.0
    if mc > 0:
        t2 = time.perf_counter()
        rng = np.random.default_rng(seed)
        sel = np.concatenate([burns, [J - 1]])
        u_sel = np.zeros((sel.size, 3))
        u_sel[:-1] = u[burns]
        n_mc = drift_samples(drift_orbits, MC_SAMPLES_PER_ORBIT)
        tau_mc = np.arange(n_mc + 1) * (T / n_mc)
        burn_only = model != "paper"

        # the drifts after each burn and the final node (B + 1), then each burn missed (B)
        ts = np.concatenate([t[sel], t[burns]])
        xs = np.concatenate([x[sel], x[burns]])
        us = np.concatenate([u_sel, np.zeros((burns.size, 3))])
        exe = np.concatenate([sel < J - 1, np.zeros(burns.size, bool)])
        if truth:    # one integration for all starts (the draws are drawn in this order)
            hit = truth_drift_hits(chief, ts, xs, us, exe, koz, beta, tau_mc, mc, rng,
                                   burn_only, shared, mc_method)[0]
        else:
            hit = drift_hits(chief, ts, xs, us, exe, koz, beta, tau_mc, mc, rng, burn_only)
        hit_post, hit_miss = hit[:sel.size], hit[sel.size:]
        k_post = hit_post.sum(axis=1)
        k_miss = hit_miss.sum(axis=1)
        mc_post = (k_post, *clopper_pearson(k_post, mc))
        mc_miss = (k_miss, *clopper_pearson(k_miss, mc))
        k_any = int(hit_post.any(axis=0).sum())
        lo, hi = clopper_pearson(k_any, mc)
        p_any, ci_any = k_any / mc, (float(lo), float(hi))
        t_mc = time.perf_counter() - t2
    entries = []
    nb = burns.size
    for e, (j, kind) in enumerate(zip(nodes, kinds, strict=True)):
        row: dict[str, Any] = {
            "node": int(j), "kind": kind, "t_s": float(t[j]),
            "dv_mps": float(dvn[j]) if j < J - 1 else 0.0,
            "linear": {"min_range_m": float(lin_c["range"][e]),
                       "min_distance_ratio": float(lin_c["d"][e]),
                       "tca_s": float(lin_c["tca"][e])}}
        if tru_c is not None and tru is not None:
            row["truth"] = {"min_range_m": float(tru_c["range"][e]),
                            "min_distance_ratio": float(tru_c["d"][e]),
                            "tca_s": float(tru_c["tca"][e]),
                            "linear_vs_truth_max_m": float(np.max(np.linalg.norm(
                                tru[e] - lin[e], axis=-1)))}
        if kind != "missed_burn":
            row["max_c_dense"] = float(c_node[j])
        elif c_missed is not None:
            row["max_c_dense"] = float(c_missed[j])
        d_ref = (tru_c or lin_c)["d"][e]
        row["enters_koz"] = bool(d_ref < 1.0)
        if mc_post is not None and mc_miss is not None:
            src, idx = (mc_miss, e - nb - 1) if kind == "missed_burn" else (mc_post, e)
            row["monte_carlo"] = {"violations": int(src[0][idx]),
                                  "p": float(src[0][idx] / mc),
                                  "ci": [float(src[1][idx]), float(src[2][idx])]}
        entries.append(row)
    guaranteed = [r for r in entries if r["kind"] != "missed_burn"]
    worst = min(guaranteed, key=lambda r: (r.get("truth") or r["linear"])["min_distance_ratio"])
    missed = [r for r in entries if r["kind"] == "missed_burn"]
    worst_missed = (min(missed, key=lambda r: (r.get("truth") or r["linear"])
                        ["min_distance_ratio"]) if missed else None)
    holds = bool(c_node.max() <= 0.0)
    p_max = p_any if mc > 0 and mc_post is not None else None
    missed_ok = c_missed is not None and float(c_missed.max()) <= 0.0
    return SafetyReport(
        keep_out=koz.to_dict(), drift_orbits=float(drift_orbits), drift_horizon_s=float(T),
        beta=float(beta), q_sigma=q_for(model), design_risk_per_sample=design_risk(q_for(model)),
        design_risk_per_drift=design_risk_per_drift(model),
        safety_model=model, dense_grid_samples=int(c_dense.shape[1]),
        max_c_dense=float(c_node.max()), chance_constraint_holds=holds, n_burns=int(nb),
        burn_min_mps=burn_min, missed_burn_safe=bool(missed_burn_safe),
        max_c_dense_missed=None if c_missed is None else float(c_missed.max()),
        worst_after_burn={"node": worst["node"], "kind": worst["kind"],
                          **(worst.get("truth") or worst["linear"])},
        worst_missed_burn=(None if worst_missed is None else
                           {"node": worst_missed["node"],
                            **(worst_missed.get("truth") or worst_missed["linear"])}),
        truth=bool(truth),
        monte_carlo=None if mc <= 0 else {
            "draws_per_burn": int(mc), "seed": int(seed), "confidence": CONFIDENCE,
            "model": "nonlinear J2 truth" if truth else "linear",
            "method": mc_method if truth else "linear",
            "drift_samples": int(tau_mc.size) if mc > 0 else 0,
            "interval": "clopper-pearson",
            "p_trajectory": p_any, "ci_trajectory": list(ci_any) if ci_any else None},
        entries=entries,
        timing_s={"linear": t_lin, "truth": t_truth, "monte_carlo": t_mc},
        status=status,
        chance_constraint_holds_missed=None if c_missed is None else missed_ok,
        guarantee=(f"no passive-safety guarantee: the solver's status is {status}"
                   if status != "converged" else
                   guarantee_sentence(drift_orbits, p_max, ci_any, mc, model, missed_ok,
                                      truth)
                   if holds else
                   f"NOT passively safe: the chance constraint is violated on the "
                   f"dense grid (max c = {c_node.max():.3g} > 0) for "
                   f"{_orbits(drift_orbits)} of free drift"),
        arcs=DriftArcs(tau, tuple(kinds), nodes, lin, tru))
