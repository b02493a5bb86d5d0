"""Linear relative dynamics in scaled qnsROE: J2 STM, control input and RTN maps.

All builders are vectorised over epochs and return stacked matrices (T, 6, 6) or (T, 6, 3).
- Phi: Koenig, Guffanti, D'Amico (JGCD 2017), quasi-nonsingular ROE STM with secular J2.
- Gamma: D'Amico (2010), near-circular Gauss variational equations for an impulse.
- Psi: D'Amico (2010), first-order map from qnsROE to RTN position and velocity.
"""

from __future__ import annotations

import math

import numpy as np

from .elements import KeplerElements


def stm_j2(chief: KeplerElements, t0_s: np.ndarray | float, t_s: np.ndarray | float
           ) -> np.ndarray:
    """Phi(t, t0) for scaled qnsROE with secular J2; broadcasts t0 and t -> (..., 6, 6).

    Koenig et al. (2017), quasi-nonsingular J2 STM (their eq. for Phi_qns^J2).
    """
    t0 = np.asarray(t0_s, float)
    t = np.asarray(t_s, float)
    t0, t = np.broadcast_arrays(t0, t)
    tau = t - t0
    n, k, eta = chief.n_radps, chief.kappa, chief.eta
    ci, si = math.cos(chief.i_rad), math.sin(chief.i_rad)
    E, F, G = 1.0 + eta, 4.0 + 3.0 * eta, 1.0 / eta**2
    P, Q, S, T = 3 * ci**2 - 1, 5 * ci**2 - 1, 2 * si * ci, si**2
    wdot = k * Q
    ex, ey = chief.ecc_vector(t0)
    exf, eyf = chief.ecc_vector(t)
    c, s = np.cos(wdot * tau), np.sin(wdot * tau)
    ktau = k * tau
    Phi = np.zeros(tau.shape + (6, 6))
    Phi[..., 0, 0] = 1.0
    Phi[..., 1, 0] = -(1.5 * n + 3.5 * k * E * P) * tau
    Phi[..., 1, 1] = 1.0
    Phi[..., 1, 2] = ktau * ex * F * G * P
    Phi[..., 1, 3] = ktau * ey * F * G * P
    Phi[..., 1, 4] = -ktau * F * S
    Phi[..., 2, 0] = 3.5 * ktau * eyf * Q
    Phi[..., 2, 2] = c - 4 * ktau * ex * eyf * G * Q
    Phi[..., 2, 3] = -s - 4 * ktau * ey * eyf * G * Q
    Phi[..., 2, 4] = 5 * ktau * eyf * S
    Phi[..., 3, 0] = -3.5 * ktau * exf * Q
    Phi[..., 3, 2] = s + 4 * ktau * ex * exf * G * Q
    Phi[..., 3, 3] = c + 4 * ktau * ey * exf * G * Q
    Phi[..., 3, 4] = -5 * ktau * exf * S
    Phi[..., 4, 4] = 1.0
    Phi[..., 5, 0] = 3.5 * ktau * S
    Phi[..., 5, 2] = -4 * ktau * ex * G * S
    Phi[..., 5, 3] = -4 * ktau * ey * G * S
    Phi[..., 5, 4] = 2 * ktau * T
    Phi[..., 5, 5] = 1.0
    return Phi


def stm_keplerian(n_radps: float, tau_s: np.ndarray | float) -> np.ndarray:
    """Keplerian qnsROE STM (only the along-track drift): the J2 -> 0 limit of stm_j2."""
    tau = np.asarray(tau_s, float)
    Phi = np.broadcast_to(np.eye(6), tau.shape + (6, 6)).copy()
    Phi[..., 1, 0] = -1.5 * n_radps * tau
    return Phi


def control_matrix(chief: KeplerElements, t_s: np.ndarray | float) -> np.ndarray:
    """Gamma(u): RTN impulse [m/s] -> change of scaled qnsROE [m]; (..., 6, 3).

    D'Amico (2010), near-circular GVE; u is the chief's mean argument of latitude.
    """
    u = chief.mean_arg_lat(t_s)
    cu, su = np.cos(u), np.sin(u)
    G = np.zeros(u.shape + (6, 3))
    G[..., 0, 1] = 2.0
    G[..., 1, 0] = -2.0
    G[..., 2, 0] = su
    G[..., 2, 1] = 2.0 * cu
    G[..., 3, 0] = -cu
    G[..., 3, 1] = 2.0 * su
    G[..., 4, 2] = cu
    G[..., 5, 2] = su
    return G / chief.n_radps


def rtn_map(chief: KeplerElements, t_s: np.ndarray | float) -> np.ndarray:
    """Psi(u): scaled qnsROE [m] -> RTN position [m] and velocity [m/s]; (..., 6, 6).

    D'Amico (2010), first order, near-circular. Applied to the state at that epoch (its
    dlambda already contains the along-track drift).
    """
    u = chief.mean_arg_lat(t_s)
    n = chief.n_radps
    cu, su = np.cos(u), np.sin(u)
    M = np.zeros(u.shape + (6, 6))
    # position
    M[..., 0, 0] = 1.0
    M[..., 0, 2] = -cu
    M[..., 0, 3] = -su
    M[..., 1, 1] = 1.0
    M[..., 1, 2] = 2.0 * su
    M[..., 1, 3] = -2.0 * cu
    M[..., 2, 4] = su
    M[..., 2, 5] = -cu
    # velocity
    M[..., 3, 2] = n * su
    M[..., 3, 3] = -n * cu
    M[..., 4, 0] = -1.5 * n
    M[..., 4, 2] = 2.0 * n * cu
    M[..., 4, 3] = 2.0 * n * su
    M[..., 5, 4] = n * cu
    M[..., 5, 5] = n * su
    return M


def propagate_linear(chief: KeplerElements, x0_m: np.ndarray, t_s: np.ndarray,
                     dv_rtn_mps: np.ndarray | None = None) -> np.ndarray:
    """Pre-impulse states x_0..x_N on the node grid t_s (N+1,), impulses (N, 3) at t_0..t_{N-1}.

    x_{j+1} = Phi(t_{j+1}, t_j) (x_j + Gamma(t_j) u_j)  (paper eq. 1b).
    """
    t = np.asarray(t_s, float)
    N = t.size - 1
    Phi = stm_j2(chief, t[:-1], t[1:])
    Gam = control_matrix(chief, t[:-1])
    u = np.zeros((N, 3)) if dv_rtn_mps is None else np.asarray(dv_rtn_mps, float)
    x = np.empty((N + 1, 6))
    x[0] = x0_m
    post = np.einsum("nij,nj->ni", Gam, u)
    for j in range(N):  # sequential recursion; matrices are built batched above
        x[j + 1] = Phi[j] @ (x[j] + post[j])
    return x


def free_drift_rtn(chief: KeplerElements, x0_m: np.ndarray, t_s: np.ndarray) -> np.ndarray:
    """RTN positions (T, 3) [m] of the free drift from qnsROE x0 at t = 0, sampled at t_s
    (T,): Psi_pos(t) Phi(t, 0) x0 (the linear J2 model of the SCP)."""
    t = np.asarray(t_s, float)
    x = stm_j2(chief, 0.0, t) @ np.asarray(x0_m, float)                      # (T, 6)
    return np.einsum("tab,tb->ta", rtn_map(chief, t)[:, :3, :], x)
