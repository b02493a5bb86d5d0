"""Chance-constrained passive safety over free-drift samples (supplement eqs. 2-3).

For node j with post-impulse state x_j0 = x_j + Gamma_j u_j and drift samples
tau_i = i T / n_drift (i = 1..n_drift, T the chief period), the constraint is
    c_ji = 1 - f_ji + q sigma_ji <= 0,    f_ji = x_j0^T S_ji x_j0,
    S_ji = (Psi_ji Phi_ji)^T P (Psi_ji Phi_ji),  P = diag(1/r^2 I_3, 0),
    sigma_ji^2 = g^T Sigma_ji g,  g = grad_y f = 2 Psi^T P Psi y, y = Phi_ji x_j0,
    Sigma_ji = Phi_ji Sigma_j0 Phi_ji^T + Qacc_i,
    Sigma_j0 = Sigma_nav(x_j) + Gamma Sigma_exe(u_j) Gamma^T,
with Qacc_i the process noise accumulated over i drift samples. Node N (the final,
pinned state) drifts from x_N without an impulse, so it has no execution term.
Everything is batched over (node, sample) with numpy einsum; no Python loop over samples
except the covariance recursion, which is done once per problem.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache

import numpy as np

from ..astro.elements import KeplerElements
from ..astro.stm import control_matrix, rtn_map, stm_j2
from .covariance import PROCESS_NOISE_M2, Q_SIGMA, exe_quad, nav_std_coeffs

N_DRIFT = 50
N_MAX_NODES = 100  # paper Table 4: N_max


@lru_cache(maxsize=32)
def _unit_grid(chief_oe: tuple[float, ...], dt_s: float, n_max: int, n_drift: int,
               process_noise_m2: float = PROCESS_NOISE_M2) -> tuple[np.ndarray, ...]:
    """Drift-sample matrices for r_koz = 1 on nodes j*dt, j = 0..n_max (read-only arrays)."""
    chief = KeplerElements(*chief_oe)
    t = np.arange(n_max + 1) * dt_s
    T = chief.period_s
    tau = np.arange(1, n_drift + 1) * (T / n_drift)
    ti = t[:, None] + tau[None, :]
    phi = stm_j2(chief, t[:, None], ti)                       # (J, I, 6, 6)
    psi = rtn_map(chief, ti)[..., :3, :]                      # (J, I, 3, 6)
    Mq = np.einsum("jiak,jial->jikl", psi, psi)               # Psi^T P Psi (r = 1)
    PsiPhi = np.einsum("jiak,jikb->jiab", psi, phi)           # (J, I, 3, 6)
    S = np.einsum("jiak,jiab->jikb", PsiPhi, PsiPhi)
    # process noise accumulated along the drift: Qacc_1 = Q, Qacc_{i+1} = F Qacc_i F^T + Q
    step = stm_j2(chief, ti[:, :-1], ti[:, 1:])              # (J, I-1, 6, 6)
    Qacc = np.empty_like(phi)
    Qacc[:, 0] = process_noise_m2 * np.eye(6)
    for i in range(1, n_drift):
        F = step[:, i - 1]
        Qacc[:, i] = F @ Qacc[:, i - 1] @ np.swapaxes(F, -1, -2) + process_noise_m2 * np.eye(6)
    MPhi = np.einsum("jiab,jibc->jiac", Mq, phi)
    H = np.einsum("jiba,jibc,jicd->jiad", MPhi, Qacc, MPhi)
    out = (tau, control_matrix(chief, t), rtn_map(chief, t)[:, :3, :], phi, S, H)
    for a in out:
        a.setflags(write=False)
    return out


@dataclass
class DriftGrid:
    """Per-node drift-sample matrices, built once per (scenario, N)."""

    t_nodes_s: np.ndarray   # (J,)  node epochs, J = N + 1
    tau_s: np.ndarray       # (I,)  drift offsets
    gamma: np.ndarray       # (J, 6, 3)
    psi_pos: np.ndarray     # (J, 3, 6)  position rows of Psi at the node epoch
    phi: np.ndarray         # (J, I, 6, 6)  Phi(t_j + tau_i, t_j)
    S: np.ndarray           # (J, I, 6, 6)
    H: np.ndarray           # (J, I, 6, 6)  Phi^T M Qacc_i M Phi (process part of sigma^2 / 4)
    s2: np.ndarray          # (6,)  nav std coefficients squared
    exe_mask: np.ndarray    # (J,)  1 where node j has an impulse (j < N)
    r_koz_m: float
    q: float

    @classmethod
    def build(cls, chief: KeplerElements, t_nodes_s: np.ndarray, r_koz_m: float, beta: float,
              n_drift: int = N_DRIFT, q: float = Q_SIGMA) -> DriftGrid:
        """Grid for node epochs t_nodes_s (must be j*dt, j = 0..N). The unit-radius matrices
        depend only on the chief and dt, so they are built once for N_MAX_NODES and sliced."""
        t = np.asarray(t_nodes_s, float)
        dt = float(t[1] - t[0]) if t.size > 1 else 900.0
        if not np.allclose(t, np.arange(t.size) * dt):
            raise ValueError("node epochs must be j * dt")
        n_max = max(N_MAX_NODES, t.size - 1)
        key = (tuple(chief.as_array()), dt, n_max, n_drift)
        tau, gam, psi_pos, phi, S1, H1 = _unit_grid(*key)
        J = t.size
        exe_mask = np.ones(J)
        exe_mask[-1] = 0.0
        return cls(t, tau, gam[:J], psi_pos[:J], phi[:J], S1[:J] / r_koz_m**2,
                   H1[:J] / r_koz_m**4, nav_std_coeffs(beta) ** 2, exe_mask, r_koz_m, q)

    # ---------------------------------------------------------------------------------
    def evaluate(self, x: np.ndarray, u: np.ndarray, grad: bool = False,
                 select: np.ndarray | None = None) -> dict[str, np.ndarray]:
        """Constraint values c (J, I) at states x (J, 6), impulses u (J-1, 3).

        With grad=True and select (J, K) sample indices, also the gradients of the selected
        c_jk with respect to x_j (J, K, 6) and u_j (J, K, 3)."""
        J = self.t_nodes_s.size
        uu = np.zeros((J, 3))
        uu[:-1] = u
        x0 = x + np.einsum("jab,jb->ja", self.gamma, uu)          # post-impulse states
        pos = np.einsum("jab,jb->ja", self.psi_pos, x)
        rho2 = np.sum(pos * pos, axis=-1)                          # (J,)
        S, H = self.S, self.H
        if select is not None:
            idx = select
            S = np.take_along_axis(S, idx[..., None, None], axis=1)
            H = np.take_along_axis(H, idx[..., None, None], axis=1)
        Sx = np.einsum("jiab,jb->jia", S, x0)                      # (J, I', 6)
        f = np.einsum("jia,ja->ji", Sx, x0)
        w = 2.0 * Sx                                               # df/dx0 = Phi^T g
        Hx = np.einsum("jiab,jb->jia", H, x0)
        proc = 4.0 * np.einsum("jia,ja->ji", Hx, x0)
        navw = np.einsum("jia,a->ji", w * w, self.s2)
        nav = rho2[:, None] * navw
        v = np.einsum("jab,jia->jib", self.gamma, w)               # Gamma^T w   (J, I', 3)
        ub = np.broadcast_to(uu[:, None, :], v.shape)
        exe, dexe_du, dexe_dv = exe_quad(ub, v)
        exe = exe * self.exe_mask[:, None]
        sig2 = nav + exe + proc
        sig = np.sqrt(np.maximum(sig2, 1e-300))
        c = 1.0 - f + self.q * sig
        out = {"c": c, "f": f, "sigma": sig, "x0": x0, "rho2": rho2}
        if not grad:
            return out
        m = self.exe_mask[:, None, None]
        # d sigma^2 / d x0 (through w = 2 S x0 and the process term)
        d_w = 2.0 * rho2[:, None, None] * self.s2 * w \
            + m * np.einsum("jab,jib->jia", self.gamma, dexe_dv)
        dsig2_dx0 = 2.0 * np.einsum("jiba,jib->jia", S, d_w) + 8.0 * Hx
        # explicit dependence through rho(x_j) and Sigma_exe(u_j)
        dsig2_dx = dsig2_dx0 + navw[..., None] * 2.0 * np.einsum(
            "jab,ja->jb", self.psi_pos, pos)[:, None, :]
        dsig2_du_expl = m * dexe_du
        k = self.q / (2.0 * sig)[..., None]
        dc_dx0 = -w + k * dsig2_dx0
        dc_dx = -w + k * dsig2_dx
        dc_du = np.einsum("jab,jia->jib", self.gamma, dc_dx0) + k * dsig2_du_expl
        out.update(dc_dx=dc_dx, dc_du=dc_du)
        return out

    def range_along_drift(self, x: np.ndarray, u: np.ndarray) -> np.ndarray:
        """Deterministic range [m] at every drift sample (J, I), from f = (range / r_koz)^2."""
        return self.r_koz_m * np.sqrt(np.maximum(self.evaluate(x, u)["f"], 0.0))
