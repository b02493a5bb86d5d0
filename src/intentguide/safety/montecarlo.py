"""Monte Carlo of the free drift after each burn under the stated errors (linear model).

Draws of the drift start from the covariance the chance constraint assumes
(passive.py): Sigma_j0 = Sigma_nav(x_j) + Gamma Sigma_exe(u_j) Gamma^T after the burn
(navigation only if the burn is missed or at the final node), then through the drift
samples of a DriftGrid with the process noise increments of covariance.py, checking the
keep-out zone at every sample. Seeded: numpy default_rng(seed). Binomial confidence
intervals: Clopper-Pearson (exact, valid at zero counts).
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

import numpy as np

from ..astro.elements import KeplerElements
from ..astro.roe import roe_eci_jacobian
from ..astro.stm import control_matrix, rtn_map, stm_j2
from ..astro.truth import min_range_pairs, osculating_pairs, rtn_pairs
from .covariance import exe_cov, nav_cov
from .draws import MC_METHOD_DEFAULT, check_mc_method
from .koz import KeepOutZone
from .passive import DriftGrid, process_step_cov

if TYPE_CHECKING:
    from .plan_truth import PlanTruth

CONFIDENCE = 0.95          # two-sided level of the reported intervals
CHOLESKY_JITTER_M2 = 1e-12  # added to covariances before Cholesky (rank-deficient at rho=0)
TANGENT_STEP_SIGMA = 0.1   # tangent map's central-difference step, in start-error sigmas
_TANGENT_BLOCK = 2_000_000  # (sample x draw) entries per block of the tangent distances


def clopper_pearson(k: np.ndarray | int, n: int, level: float = CONFIDENCE
                    ) -> tuple[np.ndarray, np.ndarray]:
    """Exact binomial interval (Clopper & Pearson 1934) for k successes in n trials: the
    beta quantiles B^-1(a; k, n - k + 1) and B^-1(1 - a; k + 1, n - k), a = (1 - level) / 2.
    At k = 0 (every plan that no draw enters) and k = n they have closed forms,
    hi = 1 - a^(1/n) and lo = a^(1/n), so scipy.special (about 0.2 s to import) is loaded
    only for 0 < k < n; the closed forms agree with scipy's betaincinv to 1e-15 relative
    (tests/safety)."""
    k = np.asarray(k, float)
    a = 0.5 * (1.0 - level)
    lo = np.zeros(k.shape)
    hi = np.ones(k.shape)
    mid = (k > 0) & (k < n)
    if np.any(mid):
        from scipy.special import betaincinv  # = scipy.stats.beta.ppf (same Boost routine)

        km = k[mid]
        lo[mid] = betaincinv(km, n - km + 1, a)
        hi[mid] = betaincinv(km + 1, n - km, 1 - a)
    upper = -math.expm1(math.log(a) / n)   # 1 - a^(1/n), at k = 0
    hi = np.where(k == 0, upper, hi)
    lo = np.where(k == n, math.exp(math.log(a) / n), lo)   # a^(1/n), at k = n
    return lo, hi


def drift_hits(chief: KeplerElements, t_s: np.ndarray, x: np.ndarray, u: np.ndarray,
               with_exe: np.ndarray, koz: KeepOutZone, beta: float, tau_s: np.ndarray,
               n: int, rng: np.random.Generator, burn_only: bool = False) -> np.ndarray:
    """(k, n) booleans: draw m of the drift from node state x_k (pre-impulse, at epoch
    t_k) after the impulse u_k enters the keep-out zone at some drift offset of tau_s
    (increasing, tau_0 = 0). with_exe (k,): whether the execution error of u_k applies
    (False for a missed burn, u_k = 0 then, and for the final node); burn_only: the
    execution error of the separation model (no burn, no error; covariance.exe_cov)."""
    k = x.shape[0]
    gam = control_matrix(chief, t_s)
    S0 = start_covariance(chief, t_s, x, u, with_exe, beta, burn_only)
    L = np.linalg.cholesky(S0 + CHOLESKY_JITTER_M2 * np.eye(6))
    y = (x + np.einsum("jab,jb->ja", gam, u))[:, None, :] \
        + np.einsum("jab,jmb->jma", L, rng.standard_normal((k, n, 6)))
    tau = np.asarray(tau_s, float)
    w = koz.weights()
    pos = np.einsum("jab,jmb->jma", rtn_map(chief, t_s)[:, :3, :], y)
    hit = np.sum(pos * pos * w, axis=-1) < 1.0
    if tau.size > 1:
        ti = t_s[:, None] + tau[None, :]
        step = stm_j2(chief, ti[:, :-1], ti[:, 1:])                  # (k, I-1, 6, 6)
        psi = rtn_map(chief, ti[:, 1:])[..., :3, :]                  # (k, I-1, 3, 6)
        Lq = np.linalg.cholesky(process_step_cov(chief, tau[:-1], tau[1:])
                                + CHOLESKY_JITTER_M2 * np.eye(6))    # (I-1, 6, 6)
        for i in range(tau.size - 1):
            y = y @ np.swapaxes(step[:, i], -1, -2) \
                + rng.standard_normal((k, n, 6)) @ Lq[i].T
            pos = y @ np.swapaxes(psi[:, i], -1, -2)
            hit |= np.sum(pos * pos * w, axis=-1) < 1.0
    return hit


def monte_carlo(grid: DriftGrid, chief: KeplerElements, x: np.ndarray, u: np.ndarray,
                beta: float, n: int, seed: int) -> np.ndarray:
    """Per-node probability (J,) that the drift after the burn enters the keep-out zone,
    on the drift samples of `grid`."""
    J = x.shape[0]
    uu = np.zeros((J, 3))
    uu[:-1] = u
    hits = drift_hits(chief, grid.t_nodes_s, x, uu, grid.exe_mask > 0, grid.koz, beta,
                      grid.tau_s, n, np.random.default_rng(seed),
                      burn_only=grid.model != "paper")
    return hits.mean(axis=1)


def start_covariance(chief: KeplerElements, t_s: np.ndarray, x: np.ndarray, u: np.ndarray,
                     with_exe: np.ndarray, beta: float, burn_only: bool) -> np.ndarray:
    """Sigma_j0 (k, 6, 6) of drift starts x_k + Gamma u_k: navigation at x_k's range plus,
    where with_exe, the execution error of u_k (passive.py's model)."""
    gam = control_matrix(chief, t_s)
    rho = np.linalg.norm(np.einsum("jab,jb->ja", rtn_map(chief, t_s)[:, :3, :], x), axis=1)
    exe = np.einsum("jab,jbc,jdc->jad", gam, exe_cov(u, burn_only), gam)
    return nav_cov(rho, beta) + exe * np.asarray(with_exe, float)[:, None, None]


def truth_drift_hits(chief: KeplerElements, t_s: np.ndarray, x: np.ndarray, u: np.ndarray,
                     with_exe: np.ndarray, koz: KeepOutZone, beta: float, tau_s: np.ndarray,
                     n: int, rng: np.random.Generator, burn_only: bool = False,
                     shared: PlanTruth | None = None, method: str = MC_METHOD_DEFAULT
                     ) -> tuple[np.ndarray, np.ndarray]:
    """The Monte Carlo of `drift_hits` in the nonlinear J2 truth: (hits (k, n), smallest
    keep-out distance ratio (k, n)) of n draws of the drift after each start (the states
    x_k + Gamma u_k at epochs t_s, the errors of `start_covariance`), the 3-D range to
    the zone at every epoch of tau_s (tau_0 = 0 included).

    Each start's chief and nominal deputy are mapped mean -> osculating as in the report's
    truth arcs (`astro.truth.mean_to_osculating`); a draw's error dx = L z (metres of
    qnsROE, L the Cholesky factor of Sigma_k0, z standard normal) is added to the nominal
    deputy's osculating ECI state through the Jacobian of the qnsROE -> ECI map at the
    start (`astro.roe.roe_eci_jacobian`). method (MC_METHODS):
    - "nonlinear": every draw integrated (`astro.truth.min_range_pairs`);
    - "tangent": the nominal drift integrated in the same truth, and each draw's RTN
      position taken on the truth's own tangent map about it, rho(t; z) = rho_0(t) +
      D(t) z, D's six columns the central differences of integrated drifts started at
      +-TANGENT_STEP_SIGMA L e_i (`astro.truth.rtn_pairs`): 13 integrations per start
      instead of n. Its error against "nonlinear" on the same draws is second order in
      the start error (metres against the chief's 6.7e6 m radius): below 1e-4 in the
      distance ratio over 16 orbits on the validation cases (tests/safety,
      docs/VALIDATION.md).
    Process noise is not drawn: it models unmodelled accelerations, and the truth
    integrates the dynamics themselves. `shared`: the trajectory's osculating starts
    computed once (`plan_truth.PlanTruth`; the same starts). The draws z are the same for
    both methods (the same rng)."""
    check_mc_method(method)
    k = x.shape[0]
    if k == 0 or n == 0:
        return np.zeros((k, n), bool), np.full((k, n), np.inf)
    gam = control_matrix(chief, t_s)
    starts = x + np.einsum("jab,jb->ja", gam, u)
    S0 = start_covariance(chief, t_s, x, u, with_exe, beta, burn_only)
    L = np.linalg.cholesky(S0 + CHOLESKY_JITTER_M2 * np.eye(6))
    z = rng.standard_normal((k, n, 6))
    c_eci, d_eci = (osculating_pairs(chief, t_s, starts) if shared is None
                    else shared.osculating(chief, t_s, starts))
    jac = roe_eci_jacobian(chief.at(t_s), starts)
    tau = np.asarray(tau_s, float)
    axes = np.asarray(koz.semi_axes_rtn_m, float)
    if method == "tangent":
        d = _tangent_distances(c_eci, d_eci, jac @ L, z, tau, axes)
        return d < 1.0, d
    dx = np.einsum("jab,jmb->jma", L, z)                               # (k, n, 6)
    draws = d_eci[:, None, :] + np.einsum("kab,kmb->kma", jac, dx)
    owner = np.repeat(np.arange(k), n)
    res = min_range_pairs(c_eci, draws.reshape(k * n, 6), owner, tau, axes)
    d = res.distance.reshape(k, n)
    return d < 1.0, d


def _tangent_distances(c_eci: np.ndarray, d_eci: np.ndarray, jl: np.ndarray, z: np.ndarray,
                       tau: np.ndarray, axes: np.ndarray) -> np.ndarray:
    """Smallest keep-out distance ratio (k, n) of the drifts rho_0 + D z (truth_drift_hits,
    "tangent"): jl (k, 6, 6) = d(deputy ECI)/dz at the start, z (k, n, 6)."""
    k, n = z.shape[:2]
    h = TANGENT_STEP_SIGMA
    steps = np.concatenate([np.zeros((1, 6)), h * np.eye(6), -h * np.eye(6)])  # (13, 6)
    deps = d_eci[:, None, :] + np.einsum("kab,sb->ksa", jl, steps)     # (k, 13, 6)
    rho = rtn_pairs(c_eci, deps.reshape(-1, 6), np.repeat(np.arange(k), steps.shape[0]),
                    tau).reshape(tau.size, k, steps.shape[0], 3)
    rho0 = rho[:, :, 0]                                                # (T, k, 3)
    D = (rho[:, :, 1:7] - rho[:, :, 7:]) / (2.0 * h)                   # (T, k, 6, 3)
    r0 = rho0 / axes
    Ds = D / axes
    out = np.empty((k, n))
    block = max(1, _TANGENT_BLOCK // max(tau.size, 1))
    for j in range(k):
        Dj = np.ascontiguousarray(Ds[:, j].transpose(0, 2, 1)).reshape(-1, 6)  # (T 3, 6)
        for a in range(0, n, block):
            s = (Dj @ z[j, a:a + block].T).reshape(tau.size, 3, -1)
            s += r0[:, j, :, None]
            out[j, a:a + block] = np.sqrt(np.min(np.sum(s * s, axis=1), axis=0))
    return out
