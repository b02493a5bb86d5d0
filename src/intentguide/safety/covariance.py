"""Uncertainty models of the passive-safety constraint (paper supplement eqs. 3-4).

- Navigation: std of each scaled-ROE component = rho(x) * s_k with
  s = beta * 1e-3 * [0.1, 4, 2, 2, 2, 2] (per metre of range); Sigma_nav = diag((rho s)^2).
  (The paper writes rho s s^T, rank one and not in m^2; this is the project's reading.)
- Execution: Gates (1963), magnitude std sm = sqrt((2e-3 |u|)^2 + (0.3e-3)^2),
  direction std sd = sqrt((3e-4 |u|)^2 + (0.3e-3)^2) per transverse axis;
  Sigma_exe = sm^2 uu^T + sd^2 (I - uu^T). Written as a polynomial in u, so u = 0 is
  regular: v^T Sigma_exe v = c^2 |v|^2 + km^2 (u.v)^2 + kd^2 (|u|^2 |v|^2 - (u.v)^2).
- Execution without a burn (the "separation" safety model, passive.py): a node whose
  impulse is zero fires no thruster, so it has no execution error. The fixed Gates term
  (the error of a burn of any size: thruster resolution and minimum-impulse-bit spread) is
  applied with the weight phi(|u|) = min(1, |u|^2 / MIN_IMPULSE_MPS^2): in full for every
  burn at or above the minimum impulse, ramping to 0 below it (an impulse below the minimum
  impulse is solver round-off that is not executed; the ramp keeps the constraint smooth
  for the optimizer). The proportional terms are unchanged. The paper's model applies the
  fixed term at every node (burn_only=False).
- Process noise: white, in the scaled ROE, with intensity PROCESS_NOISE_RATE_M2PS I
  [m^2/s], so the drift covariance at drift time tau is the integral
  Qacc(tau) = int_0^tau Phi(tau, s) Qc Phi(tau, s)^T ds (a function of tau, not of how
  many samples the drift grid has). Its size is the former 1e-6 m^2 per drift sample of
  the optimizer's one-orbit grid (50 samples of the default chief's 5505 s period).
"""

from __future__ import annotations

import math

import numpy as np

from ..astro.constants import MIN_IMPULSE_MPS

NAV_SHAPE = np.array([0.1, 4.0, 2.0, 2.0, 2.0, 2.0]) * 1e-3  # s / beta [per m of range]
EXE_MAG_PROP = 2e-3  # Gates magnitude proportional error [-]
EXE_DIR_PROP = 3e-4  # Gates pointing proportional error [rad]
EXE_FIXED_MPS = 0.3e-3  # Gates fixed error per axis [m/s]
PROCESS_NOISE_M2 = 1e-6  # former per-sample process noise, times identity [m^2]
PROCESS_NOISE_REF_S = 110.0  # the sample spacing it was added at (5505 s / 50) [s]
PROCESS_NOISE_RATE_M2PS = PROCESS_NOISE_M2 / PROCESS_NOISE_REF_S  # Qc = rate * I [m^2/s]
Q_SIGMA = 3.0  # the paper's q(Delta) per drift sample: 3 sigma, Delta = 1.35e-3 one-sided
# The separation model bounds the risk of the whole drift, not of each sample: if the
# 6-D confidence ellipsoid {dx : dx^T Sigma_0^-1 dx <= q^2} of the start error maps outside
# the zone at every drift time, P(the drift ever enters) <= P(chi2_6 > q^2) = DRIFT_RISK
# (passive.py, module docstring). Q_DRIFT = sqrt(chi2_6^-1(1 - DRIFT_RISK)) (tests).
DRIFT_RISK = 1.35e-3
Q_DRIFT = 4.66251535687251
# MIN_IMPULSE_MPS (astro.constants): below it the fixed execution term ramps to 0
# (burn_only models)


def q_for(model: str) -> float:
    """The chance constraint's q of a safety model: Q_SIGMA per sample for "paper",
    Q_DRIFT (the drift-level bound) for "separation"."""
    return Q_SIGMA if model == "paper" else Q_DRIFT


def normal_sf(q: float) -> float:
    """P(N(0, 1) > q) = erfc(q / sqrt 2) / 2 (the standard library's erfc: scipy.special
    costs about 0.2 s of every plan to import; agrees with scipy's ndtr(-q) to 1e-15
    relative, tests/safety)."""
    return 0.5 * math.erfc(float(q) / math.sqrt(2.0))


def design_risk_per_drift(model: str) -> float | None:
    """The bound on P(a drift enters the zone at any time) that the model guarantees
    (None for "paper": its 3-sigma rows bound each sample only)."""
    return None if model == "paper" else DRIFT_RISK


def nav_std_coeffs(beta: float) -> np.ndarray:
    """s = beta * 1e-3 * [0.1, 4, 2, 2, 2, 2]: nav std per metre of range."""
    return beta * NAV_SHAPE


def nav_cov(rho_m: np.ndarray, beta: float) -> np.ndarray:
    """Sigma_nav = diag((rho s)^2) for ranges rho (...,) -> (..., 6, 6)."""
    s = nav_std_coeffs(beta)
    d = (np.asarray(rho_m)[..., None] * s) ** 2
    return d[..., None] * np.eye(6)


def fixed_weight(uu: np.ndarray, burn_only: bool) -> tuple[np.ndarray, np.ndarray]:
    """phi(|u|) of the fixed Gates term as a function of uu = |u|^2, and d phi / d uu."""
    uu = np.asarray(uu, float)
    if not burn_only:
        return np.ones_like(uu), np.zeros_like(uu)
    m2 = MIN_IMPULSE_MPS**2
    below = uu < m2
    return np.where(below, uu / m2, 1.0), np.where(below, 1.0 / m2, 0.0)


def exe_cov(u_mps: np.ndarray, burn_only: bool = False) -> np.ndarray:
    """Gates execution covariance (..., 3, 3); equals (0.3e-3)^2 I at u = 0 (0 with
    burn_only: no burn, no execution error)."""
    u = np.asarray(u_mps, float)
    uu = np.einsum("...i,...j->...ij", u, u)
    n2 = np.sum(u * u, axis=-1)[..., None, None]
    eye = np.eye(3)
    c2 = EXE_FIXED_MPS**2 * fixed_weight(n2, burn_only)[0]
    # sm^2 uhat uhat^T + sd^2 (I - uhat uhat^T), expanded without dividing by |u|
    return (c2 * eye + EXE_MAG_PROP**2 * uu + EXE_DIR_PROP**2 * (n2 * eye - uu))


def exe_parts(u_mps: np.ndarray, burn_only: bool = False) -> tuple[np.ndarray, np.ndarray]:
    """(alpha, gamma) (...,) with exe_cov(u) = alpha I + gamma u u^T: alpha = c^2 phi +
    kd^2 |u|^2, gamma = km^2 - kd^2 (the covariance's isotropic and rank-one parts)."""
    u = np.asarray(u_mps, float)
    n2 = np.sum(u * u, axis=-1)
    alpha = EXE_FIXED_MPS**2 * fixed_weight(n2, burn_only)[0] + EXE_DIR_PROP**2 * n2
    return alpha, np.full_like(n2, EXE_MAG_PROP**2 - EXE_DIR_PROP**2)


def exe_quad(u: np.ndarray, v: np.ndarray, burn_only: bool = False
             ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """v^T Sigma_exe(u) v and its gradients w.r.t. u and v (batched over leading axes);
    burn_only: the fixed term weighted by phi(|u|) (module docstring)."""
    uv = np.sum(u * v, axis=-1)
    uu = np.sum(u * u, axis=-1)
    vv = np.sum(v * v, axis=-1)
    km2, kd2 = EXE_MAG_PROP**2, EXE_DIR_PROP**2
    phi, dphi = fixed_weight(uu, burn_only)
    c2 = EXE_FIXED_MPS**2 * phi
    val = c2 * vv + km2 * uv**2 + kd2 * (uu * vv - uv**2)
    d_u = 2 * km2 * uv[..., None] * v + 2 * kd2 * (vv[..., None] * u - uv[..., None] * v)
    if burn_only:
        d_u = d_u + (2.0 * EXE_FIXED_MPS**2 * dphi * vv)[..., None] * u
    d_v = 2 * c2[..., None] * v + 2 * km2 * uv[..., None] * u + 2 * kd2 * (
        uu[..., None] * v - uv[..., None] * u)
    return val, d_u, d_v
