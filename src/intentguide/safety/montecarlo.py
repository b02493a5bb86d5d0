"""Monte Carlo of the free drift after each burn under the stated errors (linear model).

Draws of the drift start from the covariance the chance constraint assumes
(passive.py): Sigma_j0 = Sigma_nav(x_j) + Gamma Sigma_exe(u_j) Gamma^T after the burn
(navigation only if the burn is missed or at the final node), then through the drift
samples of a DriftGrid with the process noise increments of covariance.py, checking the
keep-out zone at every sample. Seeded: numpy default_rng(seed). Binomial confidence
intervals: Clopper-Pearson (exact, valid at zero counts).
"""

from __future__ import annotations

import numpy as np
from scipy.special import betaincinv  # = scipy.stats.beta.ppf (same Boost routine), light import

from ..astro.elements import KeplerElements
from ..astro.stm import control_matrix, rtn_map, stm_j2
from .covariance import exe_cov, nav_cov
from .koz import KeepOutZone
from .passive import DriftGrid, process_step_cov

CONFIDENCE = 0.95          # two-sided level of the reported intervals
CHOLESKY_JITTER_M2 = 1e-12  # added to covariances before Cholesky (rank-deficient at rho=0)


def clopper_pearson(k: np.ndarray | int, n: int, level: float = CONFIDENCE
                    ) -> tuple[np.ndarray, np.ndarray]:
    """Exact binomial interval (Clopper & Pearson 1934) for k successes in n trials."""
    k = np.asarray(k, float)
    a = 0.5 * (1.0 - level)
    lo = np.where(k > 0, betaincinv(np.maximum(k, 1e-300), n - k + 1, a), 0.0)
    hi = np.where(k < n, betaincinv(k + 1, np.maximum(n - k, 1e-300), 1 - a), 1.0)
    return lo, hi


def drift_hits(chief: KeplerElements, t_s: np.ndarray, x: np.ndarray, u: np.ndarray,
               with_exe: np.ndarray, koz: KeepOutZone, beta: float, tau_s: np.ndarray,
               n: int, rng: np.random.Generator) -> np.ndarray:
    """(k, n) booleans: draw m of the drift from node state x_k (pre-impulse, at epoch
    t_k) after the impulse u_k enters the keep-out zone at some drift offset of tau_s
    (increasing, tau_0 = 0). with_exe (k,): whether the execution error of u_k applies
    (False for a missed burn, u_k = 0 then, and for the final node)."""
    k = x.shape[0]
    gam = control_matrix(chief, t_s)
    rho = np.linalg.norm(np.einsum("jab,jb->ja", rtn_map(chief, t_s)[:, :3, :], x), axis=1)
    exe = np.einsum("jab,jbc,jdc->jad", gam, exe_cov(u), gam)
    S0 = nav_cov(rho, beta) + exe * np.asarray(with_exe, float)[:, None, None]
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
                      grid.tau_s, n, np.random.default_rng(seed))
    return hits.mean(axis=1)
