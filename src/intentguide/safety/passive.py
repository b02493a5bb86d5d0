"""Chance-constrained passive safety over free-drift samples (supplement eqs. 2-3).

For node j with post-impulse state x_j0 = x_j + Gamma_j u_j and drift samples
tau_i = i H T / n (i = 0..n, T the chief period, H the horizon in orbits, n =
samples_per_orbit * H rounded up; tau_0 = 0 is the node itself), the constraint is
    c_ji = 1 - f_ji + q sigma_ji <= 0,    f_ji = x_j0^T S_ji x_j0,
    S_ji = (Psi_ji Phi_ji)^T P (Psi_ji Phi_ji),  P = diag(W, 0),
    sigma_ji^2 = g^T Sigma_ji g,  g = grad_y f = 2 Psi^T P Psi y, y = Phi_ji x_j0,
    Sigma_ji = Phi_ji Sigma_j0 Phi_ji^T + Qacc(tau_i),
    Sigma_j0 = Sigma_nav(x_j) + Gamma Sigma_exe(u_j) Gamma^T,
with W = I / r_koz^2 for the keep-out sphere or diag(1 / a_R^2, 1 / a_T^2, 1 / a_N^2) for
an RTN ellipsoid (koz.py), and Qacc(tau) the process noise integrated over the drift time
(covariance.py): Qacc(tau_{i+1}) = F Qacc(tau_i) F^T + int_{tau_i}^{tau_{i+1}} Phi Qc Phi^T,
the increment by 2-point Gauss-Legendre, so that Qacc depends on tau, not on n. Node N
(the final, pinned state) drifts from x_N without an impulse: no execution term.
Everything is batched over (node, sample) with numpy; the only Python loop is the
covariance recursion along the drift, done once per grid.

Two safety models (`SAFETY_MODELS`; docs/CONCEPTS.md, "Passive safety"):
- "paper": the constraint above as the supplement writes it: the keep-out zone's quadratic
  form f, its first-order standard deviation along the zone's normal, and the fixed Gates
  execution error at every node (also where no burn is made). The paper's evaluations use
  it (their numbers stay comparable).
- "separation" (the operator default): per drift sample, a separating plane. In the
  zone's unit-sphere coordinates p' = W^(1/2) p (W = diag(1 / a^2): the zone is the unit
  ball) every unit vector n gives a half-space {n . p' >= 1} that contains no point of the
  zone, so n . p'_true >= 1 implies p'_true outside it. With p' Gaussian (the linear
  model), P(n . p'_true < 1) <= Delta is the deterministic row
      c_n = 1 - n . p' + q sqrt(n^T Sigma_p' n) <= 0,
  which is exact (no linearisation of the zone) for a fixed n; n is a function of the mean
  state only, so choosing it per sample keeps the bound. The model takes the best of
  PLANE_TILTS candidates, n proportional to (p'_R, t p'_T, p'_N) for t in PLANE_TILTS: t = 1
  is the sphere's normal (never worse than the paper's quadratic row at the same q: c_quad
  >= 2 d c_n with d = |p'|), t = 0 the radial-normal plane of an E/I-vector separation
  (D'Amico & Montenbruck 2006), which along-track error cannot close. The execution error
  enters only where a burn is made (covariance.exe_quad, burn_only).
  Its q bounds the whole drift, not each sample: the start error dx ~ N(0, Sigma_j0) lies
  in the ellipsoid E = {dx^T Sigma_j0^-1 dx <= q^2} with probability 1 - DRIFT_RISK for q
  = Q_DRIFT (chi-square, 6 degrees of freedom), and the least of n . A dx over E is -q
  sqrt(n^T A Sigma_j0 A^T n); so where every sample's row holds, no dx in E ever crosses
  any sample's plane, and P(the drift enters at any sample) <= DRIFT_RISK = 1.35e-3
  (covariance.py). With q = 3 per sample, as the paper's, an active row lets about that
  many drifts in per sample, several times it over a long drift (tests/safety). The
  process noise, a process rather than a start error, is added to the variance at the
  same q.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import cached_property, lru_cache

import numpy as np

from ..astro.elements import KeplerElements
from ..astro.stm import control_matrix, rtn_map, stm_j2
from ..errors import InputError
from .covariance import (
    NAV_SHAPE,
    PROCESS_NOISE_RATE_M2PS,
    exe_parts,
    exe_quad,
    nav_std_coeffs,
    q_for,
)
from .koz import KeepOutZone

SAMPLES_PER_ORBIT = 50   # optimizer drift samples per orbit of horizon (paper: 50, 1 orbit)
N_DRIFT = SAMPLES_PER_ORBIT
DENSE_FACTOR = 10        # verification drift grid / optimizer drift grid (samples per orbit)
N_MAX_NODES = 100        # paper Table 4: N_max
DRIFT_ORBITS_DEFAULT = 1.0
DRIFT_ORBITS_MAX = 32.0  # two days at the ISS-like chief; the dense checks are chunked
SAFETY_MODELS = ("separation", "paper")
SAFETY_MODEL_DEFAULT = "separation"
PLANE_TILTS = (1.0, 0.5, 0.2, 0.0)  # separating-plane candidates (module docstring)
_CHUNK_SAMPLES = 60_000  # (node, sample) pairs per block of the dense evaluation
WINDOW_RISE_MIN = 0.05   # dense_values: the least rise of c between coarse samples allowed
_GL2 = (0.5 - 0.5 / math.sqrt(3.0), 0.5 + 0.5 / math.sqrt(3.0))  # Gauss-Legendre nodes on
#                                                                 [0, 1], weights 1/2 each
_COARSE_CACHE = 32       # grids kept: chiefs x horizons of the optimizer (about 7 MB each)
_DENSE_CACHE = 4         # dense grids kept (up to ~100 MB each at 5 orbits)


def drift_samples(drift_orbits: float, samples_per_orbit: int = SAMPLES_PER_ORBIT) -> int:
    """Number n of drift intervals over H orbits: samples_per_orbit per orbit, rounded up
    (samples tau_i = i H T / n, i = 0..n)."""
    return max(1, math.ceil(samples_per_orbit * float(drift_orbits) - 1e-9))


def process_step_cov(chief: KeplerElements, t_a_s: np.ndarray, t_b_s: np.ndarray,
                     rate_m2ps: float = PROCESS_NOISE_RATE_M2PS) -> np.ndarray:
    """int_{t_a}^{t_b} Phi(t_b, s) (rate I) Phi(t_b, s)^T ds, batched (..., 6, 6).

    2-point Gauss-Legendre: exact for integrands cubic in s; Phi(t_b, s) is linear in
    t_b - s up to the slow J2 rotation of the eccentricity vector (stm.py)."""
    t_a, t_b = np.broadcast_arrays(np.asarray(t_a_s, float), np.asarray(t_b_s, float))
    h = t_b - t_a
    out = np.zeros(h.shape + (6, 6))
    for g in _GL2:
        F = stm_j2(chief, t_a + g * h, t_b)
        out += (0.5 * h)[..., None, None] * (F @ np.swapaxes(F, -1, -2))
    return rate_m2ps * out


def drift_process_cov(chief: KeplerElements, tau_s: np.ndarray,
                      rate_m2ps: float = PROCESS_NOISE_RATE_M2PS) -> np.ndarray:
    """Qacc(tau_i) (I, 6, 6) at drift offsets tau (I,), increasing from 0.

    Computed once from the chief's epoch t = 0 and used for every node: Phi depends on
    the epoch only through the J2 rotation of the chief's eccentricity vector (terms of
    order kappa tau e, below 1e-6 of Phi's entries here), which is dropped for the process
    noise, itself a small part of sigma^2."""
    tau = np.concatenate([[0.0], np.asarray(tau_s, float)])
    step = stm_j2(chief, tau[:-1], tau[1:])                          # (I, 6, 6)
    inc = process_step_cov(chief, tau[:-1], tau[1:], rate_m2ps)
    Q = np.empty_like(step)
    Q[0] = inc[0]
    for i in range(1, step.shape[0]):
        Q[i] = step[i] @ Q[i - 1] @ step[i].T + inc[i]
    return Q


def _unit_arrays(chief_oe: tuple[float, ...], dt_s: float, n_nodes: int, n_drift: int,
                 horizon_s: float, shape: tuple[float, float, float], rate_m2ps: float,
                 model: str = "paper") -> tuple[np.ndarray, ...]:
    """Drift-sample matrices for the keep-out shape `shape` (scale 1) on nodes j * dt,
    j = 0..n_nodes - 1 (read-only arrays): (tau, Gamma, Psi_pos, M1, M2) with (M1, M2) =
    (S, H) for the paper's model and (A, G) = (W^1/2 Psi Phi, W^1/2 Psi Qacc Psi^T W^1/2)
    for the separating planes."""
    chief = KeplerElements(*chief_oe)
    t = np.arange(n_nodes) * dt_s
    tau = np.arange(n_drift + 1) * (horizon_s / n_drift)
    ti = t[:, None] + tau[None, :]
    phi = stm_j2(chief, t[:, None], ti)                                # (J, I, 6, 6)
    psi = rtn_map(chief, ti)[..., :3, :]                               # (J, I, 3, 6)
    Qacc = drift_process_cov(chief, tau, rate_m2ps)                    # (I, 6, 6)
    mats = _sample_matrices(psi, phi, Qacc, shape, model)
    gam = control_matrix(chief, t)
    extra = _plane_extras(mats[0], gam) if model != "paper" else ()
    out = (tau, gam, rtn_map(chief, t)[:, :3, :], *mats, *extra)
    for a in out:
        a.setflags(write=False)
    return out


def _plane_extras(A: np.ndarray, gam: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """N1 = A diag(NAV_SHAPE^2) A^T (the navigation covariance of p' per unit range^2 and
    beta^2) and K = A Gamma (p' per unit impulse), (J, I, 3, 3) each."""
    return (A * NAV_SHAPE**2) @ np.swapaxes(A, -1, -2), A @ gam[:, None]


_ENTRIES = ((0, 0), (2, 2), (0, 2), (0, 1), (1, 2), (1, 1))  # the entries of Sigma_p' used


def _plane_entries(N1: np.ndarray, K: np.ndarray, G: np.ndarray) -> np.ndarray:
    """(3, 6, J, I) contiguous: the _ENTRIES of N1, G and K K^T (what `_plane_c` reads)."""
    out = np.empty((3, len(_ENTRIES), *N1.shape[:-2]))
    for e, (a, b) in enumerate(_ENTRIES):
        out[0, e] = N1[..., a, b]
        out[1, e] = G[..., a, b]
        out[2, e] = np.einsum("...k,...k->...", K[..., a, :], K[..., b, :])
    return out


def _plane_c(p: np.ndarray, ent: np.ndarray, K: np.ndarray, nav: np.ndarray,
             u: np.ndarray, on: np.ndarray, q: float) -> np.ndarray:
    """The separating-plane row's value (J, I) (the best of PLANE_TILTS) from the
    unit-sphere positions p (J, I, 3) and their covariance Sigma_p' = nav_j N1 + K E_j K^T
    + G (nav (J,) = rho_j^2 beta^2, E_j = on_j Sigma_exe(u_j) the execution covariance of
    node j, burn only, written alpha_j I + gamma_j u_j u_j^T: K E K^T = alpha K K^T + gamma
    (K u)(K u)^T; ent = `_plane_entries(N1, K, G)`): for m = D p, D = diag(1, t, 1), n =
    m / |m|, n . p = (p_R^2 + t p_T^2 + p_N^2) / |m| and n^T Sigma n = m^T Sigma m / |m|^2,
    written out per tilt on the six entries of Sigma that enter (no per-plane arrays;
    equal to `_plane_values` to rounding)."""
    alpha, gamma = exe_parts(u, burn_only=True)
    alpha, gamma = alpha * on, gamma * on
    burn = np.flatnonzero(alpha > 0.0)                                 # nodes with a burn
    S = nav[None, :, None] * ent[0] + ent[1]                           # (6, J, I)
    if burn.size:
        ku = np.einsum("biak,bk->bia", K[burn], u[burn])               # K u (B, I, 3)
        S[:, burn] += alpha[burn, None] * ent[2][:, burn]
        g = gamma[burn, None]
        for e, (i, k) in enumerate(_ENTRIES):
            S[e, burn] += g * ku[..., i] * ku[..., k]
    a, b, c = p[..., 0], p[..., 1], p[..., 2]
    ac, bb = a * a + c * c, b * b
    p1 = a * a * S[0] + c * c * S[1] + 2.0 * a * c * S[2]
    p2 = 2.0 * b * (a * S[3] + c * S[4])
    p3 = bb * S[5]
    best = np.full(a.shape, np.inf)
    for t in PLANE_TILTS:
        m2 = np.maximum(ac + t * t * bb, 1e-300)
        var = np.maximum((p1 + t * p2 + t * t * p3) / m2, 1e-300)
        np.minimum(best, 1.0 - (ac + t * bb) / np.sqrt(m2) + q * np.sqrt(var), out=best)
    return best


def _sample_matrices(psi: np.ndarray, phi: np.ndarray, Qacc: np.ndarray,
                     shape: tuple[float, float, float] | np.ndarray, model: str
                     ) -> tuple[np.ndarray, np.ndarray]:
    """Per-sample matrices of a model from Psi (J, I, 3, 6), Phi (J, I, 6, 6) and the
    process covariance Qacc (I, 6, 6) or (J, I, 6, 6), for semi-axes `shape`."""
    if model == "paper":
        w = (1.0 / np.asarray(shape, float) ** 2)[:, None]             # W of the shape
        PsiPhi = psi @ phi
        S = np.swapaxes(PsiPhi, -1, -2) @ (w * PsiPhi)                 # Phi^T Psi^T W Psi Phi
        MPhi = np.swapaxes(psi, -1, -2) @ (w * PsiPhi)                 # (Psi^T W Psi) Phi
        return S, np.swapaxes(MPhi, -1, -2) @ Qacc @ MPhi
    r = (1.0 / np.asarray(shape, float))[:, None]                      # W^(1/2)
    B = r * psi
    return B @ phi, B @ Qacc @ np.swapaxes(B, -1, -2)


_coarse_arrays = lru_cache(maxsize=_COARSE_CACHE)(_unit_arrays)
_dense_arrays = lru_cache(maxsize=_DENSE_CACHE)(_unit_arrays)


def check_model(model: str, field: str = "safety_model") -> str:
    """`model` if it is one of SAFETY_MODELS, else InputError naming `field`."""
    if model not in SAFETY_MODELS:
        raise InputError(field, f"unknown safety model {model!r} (expected one of "
                         f"{', '.join(SAFETY_MODELS)})")
    return model


def plane_normals(p: np.ndarray) -> np.ndarray:
    """Unit normals (..., C, 3) of the separating-plane candidates at unit-sphere positions
    p (..., 3): n proportional to (p_R, t p_T, p_N), t in PLANE_TILTS (a zero vector where
    that direction is undefined: its row is c = 1, never the chosen one while another
    candidate separates)."""
    tilt = np.ones((len(PLANE_TILTS), 3))
    tilt[:, 1] = PLANE_TILTS
    m = p[..., None, :] * tilt
    norm = np.sqrt(np.sum(m * m, axis=-1, keepdims=True))
    return m / np.maximum(norm, 1e-300)


def _plane_values(p: np.ndarray, A: np.ndarray, G: np.ndarray, rho2: np.ndarray,
                  s2: np.ndarray, gamma: np.ndarray, uu: np.ndarray, exe_on: np.ndarray,
                  q: float, grad: bool = False) -> dict[str, np.ndarray]:
    """The separating-plane rows at unit-sphere positions p (J, I, 3) with A = dp/dx0
    (J, I, 3, 6), the process covariance of p G (J, I, 3, 3), node ranges squared rho2
    (J,), Gamma (J, 6, 3), impulses uu (J, 3) and exe_on (J,) (1 where node j has an
    impulse): per sample, the best candidate plane's c (J, I) and sigma; with grad, the
    gradient of that plane's c with respect to the post-impulse state (the plane's normal
    moving with p included) and the parts of d sigma^2 through rho and Sigma_exe(u)."""
    n = plane_normals(p)                                               # (J, I, C, 3)
    d = np.sum(n * p[:, :, None, :], axis=-1)                          # (J, I, C)
    w = n @ A                                                          # (J, I, C, 6)
    navw = (w * w) @ s2
    v = w @ gamma[:, None]                                             # Gamma^T w
    exe, dexe_du, dexe_dv = exe_quad(uu[:, None, None, :], v, burn_only=True)
    on = exe_on[:, None, None]
    exe = exe * on
    proc = np.sum((n @ G) * n, axis=-1)
    sig = np.sqrt(np.maximum(rho2[:, None, None] * navw + exe + proc, 1e-300))
    call = 1.0 - d + q * sig
    k = np.argmin(call, axis=-1)[..., None]                            # (J, I, 1)

    def pick(a: np.ndarray) -> np.ndarray:
        if a.ndim == 3:
            return np.take_along_axis(a, k, axis=-1)[..., 0]
        return np.take_along_axis(a, k[..., None], axis=2)[:, :, 0]

    out = {"c": pick(call), "sigma": pick(sig)}
    if not grad:
        return out
    nk, wk, sk = pick(n), pick(w), out["sigma"]
    # Sigma_p n = A (Sigma_0 w) + G n, Sigma_0 w = rho^2 s^2 w + Gamma Sigma_exe Gamma^T w
    s0w = rho2[:, None, None] * s2 * wk + np.einsum(
        "jab,jib->jia", gamma, 0.5 * pick(dexe_dv) * on)
    spn = (A @ s0w[..., None])[..., 0] + (G @ nk[..., None])[..., 0]
    # dn/dp = (I - n n^T) D / |D p| with D = diag(1, t, 1): dc/dp = -n + D (I - n n^T)
    # (-p + q Sigma_p n / sigma) / |D p|
    tilt = np.ones((len(PLANE_TILTS), 3))
    tilt[:, 1] = PLANE_TILTS
    dk = tilt[k[..., 0]]                                               # (J, I, 3)
    mnorm = np.maximum(np.linalg.norm(dk * p, axis=-1), 1e-300)[..., None]
    z = -p + q * spn / sk[..., None]
    z = z - nk * np.sum(nk * z, axis=-1, keepdims=True)
    r = dk * z / mnorm
    out["dc_dx0"] = -wk + (r[..., None, :] @ A)[..., 0, :]
    out["navw"] = pick(navw)
    out["dexe_du"] = pick(dexe_du) * on
    return out


@dataclass
class DriftGrid:
    """Per-node drift-sample matrices, built once per (scenario, N, horizon, density,
    model): S and H for the paper's quadratic row, A and G for the separating planes."""

    t_nodes_s: np.ndarray   # (J,)  node epochs, J = N + 1
    tau_s: np.ndarray       # (I,)  drift offsets, tau_0 = 0
    gamma: np.ndarray       # (J, 6, 3)
    psi_pos: np.ndarray     # (J, 3, 6)  position rows of Psi at the node epoch
    M1: np.ndarray          # (J, I, 6, 6) S = Phi^T Psi^T W Psi Phi | (J, I, 3, 6) A
    M2: np.ndarray          # (J, I, 6, 6) H = Phi^T M Qacc M Phi | (J, I, 3, 3) G
    s2: np.ndarray          # (6,)  nav std coefficients squared
    exe_mask: np.ndarray    # (J,)  1 where node j has an impulse (j < N)
    koz: KeepOutZone
    q: float
    drift_orbits: float = DRIFT_ORBITS_DEFAULT
    model: str = SAFETY_MODEL_DEFAULT
    N1: np.ndarray | None = None  # (J, I, 3, 3) separation: _plane_extras
    K: np.ndarray | None = None   # (J, I, 3, 3)
    beta2: float = 1.0

    @classmethod
    def build(cls, chief: KeplerElements, t_nodes_s: np.ndarray, koz: KeepOutZone | float,
              beta: float, drift_orbits: float = DRIFT_ORBITS_DEFAULT,
              samples_per_orbit: int = SAMPLES_PER_ORBIT, q: float | None = None,
              dense: bool = False, model: str = SAFETY_MODEL_DEFAULT) -> DriftGrid:
        """Grid for node epochs t_nodes_s (must be j*dt, j = 0..N) and a keep-out zone
        (a KeepOutZone, or a sphere radius in metres).

        The matrices of the zone's shape at scale 1 depend only on the chief, dt, the
        horizon, the sample count and the model, so the optimizer's (dense=False) are built
        once for N_MAX_NODES and sliced; dense grids are built for the J nodes at hand and
        kept in a smaller cache (long dense checks use `constraint_values`, in blocks)."""
        zone = koz if isinstance(koz, KeepOutZone) else KeepOutZone.sphere(float(koz))
        check_model(model)
        q = q_for(model) if q is None else q
        t = np.asarray(t_nodes_s, float)
        dt = float(t[1] - t[0]) if t.size > 1 else 900.0
        if not np.allclose(t, np.arange(t.size) * dt):
            raise ValueError("node epochs must be j * dt")
        if not 0.0 < drift_orbits <= DRIFT_ORBITS_MAX:
            raise ValueError(f"drift_orbits = {drift_orbits} must lie in (0, "
                             f"{DRIFT_ORBITS_MAX:g}]")
        n = drift_samples(drift_orbits, samples_per_orbit)
        J = t.size
        key = (tuple(chief.as_array()), dt, J if dense else max(N_MAX_NODES, J - 1) + 1, n,
               float(drift_orbits) * chief.period_s, zone.shape, PROCESS_NOISE_RATE_M2PS,
               model)
        tau, gam, psi_pos, M1, M2, *extra = (_dense_arrays if dense else _coarse_arrays)(*key)
        exe_mask = np.ones(J)
        exe_mask[-1] = 0.0
        s = zone.scale_m
        p1, p2 = (2, 4) if model == "paper" else (1, 2)
        N1 = K = None
        if extra:
            N1, K = extra[0][:J] / s**2, extra[1][:J] / s
        return cls(t, tau, gam[:J], psi_pos[:J], M1[:J] / s**p1, M2[:J] / s**p2,
                   nav_std_coeffs(beta) ** 2, exe_mask, zone, q, float(drift_orbits), model,
                   N1, K, float(beta) ** 2)

    def with_dense_samples(self, idx: np.ndarray, chief: KeplerElements,
                           samples_per_orbit: int) -> DriftGrid:
        """This grid plus, per node j, the samples idx[j] (J, E) of the dense grid of
        `samples_per_orbit` over the same horizon (tau = idx * H T / n_dense): the
        exchange step of the SCP's dense pass. tau_s keeps listing this grid's uniform
        samples only; the added columns follow them."""
        t = self.t_nodes_s
        n = drift_samples(self.drift_orbits, samples_per_orbit)
        T = self.drift_orbits * chief.period_s
        tau = np.asarray(idx, float) * (T / n)                           # (J, E)
        ti = t[:, None] + tau
        phi = stm_j2(chief, t[:, None], ti)
        psi = rtn_map(chief, ti)[..., :3, :]
        Q = _process_cov_cached(tuple(chief.as_array()), T, n, PROCESS_NOISE_RATE_M2PS)[idx]
        M1, M2 = _sample_matrices(psi, phi, Q, self.koz.semi_axes_rtn_m, self.model)
        N1 = K = None
        if self.N1 is not None and self.K is not None:
            n1, k1 = _plane_extras(M1, self.gamma)
            N1 = np.concatenate([self.N1, n1], axis=1)
            K = np.concatenate([self.K, k1], axis=1)
        return DriftGrid(t, self.tau_s, self.gamma, self.psi_pos,
                         np.concatenate([self.M1, M1], axis=1),
                         np.concatenate([self.M2, M2], axis=1), self.s2, self.exe_mask,
                         self.koz, self.q, self.drift_orbits, self.model, N1, K, self.beta2)

    @cached_property
    def entries(self) -> np.ndarray:
        """`_plane_entries` of the separating planes (computed once per grid)."""
        assert self.N1 is not None and self.K is not None
        return _plane_entries(self.N1, self.K, self.M2)

    @property
    def r_koz_m(self) -> float:
        """The keep-out scale: the sphere's radius (an ellipsoid's smallest semi-axis)."""
        return self.koz.scale_m

    def describe_distance(self, f: float) -> str:
        """f = d^2 (keep-out distance ratio squared) in words: a range for the sphere."""
        d = math.sqrt(max(f, 0.0))
        if self.koz.is_sphere:
            return f"{self.r_koz_m * d:.1f} m"
        return f"keep-out distance ratio {d:.3f}"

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
        M1, M2 = self.M1, self.M2
        rows = np.arange(J)[:, None]
        if select is not None:   # (J, K) samples: index the node and sample axes only
            M1 = M1[rows, select]
            if self.model == "paper" or grad:
                M2 = M2[rows, select]
        if self.model == "paper":
            return self._evaluate_quadratic(x0, uu, pos, rho2, M1, M2, grad)
        # (J, I', 3) unit-sphere positions: one (I' 3, 6) x (6,) product per node
        p = (M1.reshape(J, -1, 6) @ x0[:, :, None]).reshape(*M1.shape[:3])
        if not grad and self.N1 is not None and self.K is not None:
            ent, K = self.entries, self.K
            if select is not None:   # the selected samples' entries and K only
                ent, K = ent[:, :, rows, select], K[rows, select]
            c = _plane_c(p, ent, K, rho2 * self.beta2, uu, self.exe_mask, self.q)
            return {"c": c, "f": np.einsum("jia,jia->ji", p, p), "x0": x0, "rho2": rho2}
        pv = _plane_values(p, M1, M2, rho2, self.s2, self.gamma, uu, self.exe_mask, self.q,
                           grad)
        out = {"c": pv["c"], "f": np.sum(p * p, axis=-1), "sigma": pv["sigma"], "x0": x0,
               "rho2": rho2}
        if not grad:
            return out
        # through the post-impulse state (plane and drifted position), and explicitly
        # through the range rho(x_j) (navigation) and Sigma_exe(u_j) (execution)
        k = self.q / (2.0 * pv["sigma"])[..., None]
        drho2 = 2.0 * np.einsum("jab,ja->jb", self.psi_pos, pos)[:, None, :]
        out["dc_dx"] = pv["dc_dx0"] + k * pv["navw"][..., None] * drho2
        out["dc_du"] = np.einsum("jab,jia->jib", self.gamma, pv["dc_dx0"]) + k * pv["dexe_du"]
        return out

    def _evaluate_quadratic(self, x0: np.ndarray, uu: np.ndarray, pos: np.ndarray,
                            rho2: np.ndarray, S: np.ndarray, H: np.ndarray, grad: bool
                            ) -> dict[str, np.ndarray]:
        """The paper's row c = 1 - f + q sigma (module docstring)."""
        Sx = (S @ x0[:, None, :, None])[..., 0]                    # (J, I', 6)
        f = np.einsum("jia,ja->ji", Sx, x0)
        w = 2.0 * Sx                                               # df/dx0 = Phi^T g
        Hx = (H @ x0[:, None, :, None])[..., 0]
        proc = 4.0 * np.einsum("jia,ja->ji", Hx, x0)
        navw = (w * w) @ self.s2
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
        """Deterministic keep-out distance at every drift sample (J, I), from f = d^2: the
        range [m] for a sphere, r_koz_m * d for an ellipsoid."""
        return self.r_koz_m * np.sqrt(np.maximum(self.evaluate(x, u)["f"], 0.0))


@lru_cache(maxsize=_COARSE_CACHE)
def _process_cov_cached(chief_oe: tuple[float, ...], horizon_s: float, n_drift: int,
                        rate_m2ps: float) -> np.ndarray:
    tau = np.arange(1, n_drift + 1) * (horizon_s / n_drift)
    Q = np.concatenate([np.zeros((1, 6, 6)),
                        drift_process_cov(KeplerElements(*chief_oe), tau, rate_m2ps)])
    Q.setflags(write=False)
    return Q


def constraint_values(chief: KeplerElements, t_nodes_s: np.ndarray, x: np.ndarray,
                      u: np.ndarray, koz: KeepOutZone, beta: float,
                      drift_orbits: float = DRIFT_ORBITS_DEFAULT,
                      samples_per_orbit: int = SAMPLES_PER_ORBIT * DENSE_FACTOR,
                      q: float | None = None, model: str = SAFETY_MODEL_DEFAULT
                      ) -> tuple[np.ndarray, np.ndarray]:
    """(c, f) on the drift grid of DriftGrid.build with the same arguments, (J, I) each,
    computed in blocks of drift samples without storing per-sample matrices (memory
    bounded at any horizon; no gradients): y = Phi x0, p = Psi y. Equal to
    DriftGrid.evaluate to rounding (tests)."""
    ev = _NodeData(chief, t_nodes_s, x, u, koz, beta, drift_orbits, samples_per_orbit, q,
                   model)
    return ev.blocks(np.broadcast_to(np.arange(ev.n + 1), (ev.J, ev.n + 1)))


def dense_values(chief: KeplerElements, t_nodes_s: np.ndarray, x: np.ndarray,
                 u: np.ndarray, koz: KeepOutZone, beta: float,
                 drift_orbits: float = DRIFT_ORBITS_DEFAULT,
                 samples_per_orbit: int = SAMPLES_PER_ORBIT * DENSE_FACTOR,
                 q: float | None = None, model: str = SAFETY_MODEL_DEFAULT,
                 factor: int = DENSE_FACTOR, missed: bool = False,
                 coarse_cf: tuple[np.ndarray, np.ndarray] | None = None
                 ) -> tuple[np.ndarray, np.ndarray]:
    """(c, f) (J, I) on the dense grid of `constraint_values`, evaluated where c can be
    largest: every `factor`-th sample (the optimizer's grid), then, around each local
    maximum of those that could reach 0 and around the largest one of every node, every
    dense sample within one coarse interval. Elsewhere c = f = -inf.

    c is a smooth function of the drift time whose variation is at the orbital rate and
    its second harmonic, so between two coarse samples it rises by about h^2 |c''| / 8
    (h the coarse spacing): a dense maximum lies within one coarse interval of a coarse
    local maximum, and a local maximum c_i can reach 0 only if c_i + |c_{i-1} - 2 c_i +
    c_{i+1}| / 8 >= 0; it is refined when c_i + max(WINDOW_RISE_MIN, 4 times that rise)
    >= 0. (The minimum over planes is smooth between the points where the chosen plane
    changes; a maximum there is still bracketed by the coarse samples around it.) At one
    orbit this evaluates about a fifth of the dense samples, at a day a few per cent; the
    tests compare it with the full grid. missed: the rows of the drift from the
    pre-impulse states x_j (every burn missed: u = 0, no execution error). coarse_cf: (c, f)
    (J, n / factor + 1) at the coarse samples when the caller has them (the optimizer's
    DriftGrid.evaluate at the same states, horizon and model, whose samples are these
    when n = factor n_grid: `coarse_matches`); they are not recomputed."""
    if missed:
        u = np.zeros_like(u)
    ev = _NodeData(chief, t_nodes_s, x, u, koz, beta, drift_orbits, samples_per_orbit, q,
                   model, exe=not missed)
    n, J = ev.n, ev.J
    coarse = np.arange(0, n + 1, factor)
    if coarse[-1] != n:
        coarse = np.append(coarse, n)
    if coarse_cf is not None:
        if coarse_cf[0].shape != (J, coarse.size):
            raise ValueError(f"coarse_cf is {coarse_cf[0].shape}, the coarse samples "
                             f"{(J, coarse.size)}")
        cc, fc = coarse_cf
    else:
        cc, fc = ev.blocks(np.broadcast_to(coarse, (J, coarse.size)))
    pad = np.pad(cc, ((0, 0), (1, 1)), constant_values=-np.inf)
    left, mid, right = pad[:, :-2], pad[:, 1:-1], pad[:, 2:]
    is_max = (mid >= left) & (mid >= right)
    sec = np.where(np.isfinite(left) & np.isfinite(right), np.abs(left - 2 * mid + right),
                   0.0)
    grow = np.maximum(WINDOW_RISE_MIN, 0.5 * sec)
    sel = is_max & (mid + grow >= 0.0)
    sel[np.arange(J), np.argmax(cc, axis=1)] = True
    c = np.full((J, n + 1), -np.inf)
    f = np.full((J, n + 1), -np.inf)
    c[:, coarse], f[:, coarse] = cc, fc
    rows: list[np.ndarray] = []
    for j in range(J):
        centres = coarse[np.flatnonzero(sel[j])]
        lo = np.searchsorted(coarse, centres) - 1
        hi = lo + 2
        lo_i = coarse[np.clip(lo, 0, coarse.size - 1)]
        hi_i = coarse[np.clip(hi, 0, coarse.size - 1)]
        win = np.unique(np.concatenate([np.arange(a, b + 1) for a, b in
                                        zip(lo_i, hi_i, strict=True)]))
        rows.append(win)
    width = max(r.size for r in rows)
    idx = np.stack([np.pad(r, (0, width - r.size), mode="edge") for r in rows])
    cv, fv = ev.blocks(idx)
    np.put_along_axis(c, idx, cv, axis=1)
    np.put_along_axis(f, idx, fv, axis=1)
    return c, f


def coarse_matches(drift_orbits: float, samples_per_orbit: int, factor: int) -> bool:
    """Whether the optimizer's drift samples (samples_per_orbit per orbit) are every
    factor-th sample of the dense grid (samples_per_orbit * factor per orbit): the
    `coarse` values `dense_values` may take from DriftGrid.evaluate."""
    return (drift_samples(drift_orbits, samples_per_orbit * factor)
            == factor * drift_samples(drift_orbits, samples_per_orbit))


class _NodeData:
    """What the per-sample rows of every node share: post-impulse states, node ranges,
    Gamma, the impulses and the process covariance of the grid (constraint_values)."""

    def __init__(self, chief: KeplerElements, t_nodes_s: np.ndarray, x: np.ndarray,
                 u: np.ndarray, koz: KeepOutZone, beta: float, drift_orbits: float,
                 samples_per_orbit: int, q: float | None, model: str, exe: bool = True
                 ) -> None:
        check_model(model)
        self.chief, self.koz, self.model = chief, koz, model
        self.q = q_for(model) if q is None else q
        self.t = np.asarray(t_nodes_s, float)
        self.J = J = self.t.size
        self.n = drift_samples(drift_orbits, samples_per_orbit)
        T = float(drift_orbits) * chief.period_s
        self.h = T / self.n
        self.uu = np.zeros((J, 3))
        self.uu[:-1] = u
        self.gam = control_matrix(chief, self.t)
        self.x0 = x + np.einsum("jab,jb->ja", self.gam, self.uu)
        pos = np.einsum("jab,jb->ja", rtn_map(chief, self.t)[:, :3, :], x)
        self.rho2 = np.sum(pos * pos, axis=-1)
        self.s2 = nav_std_coeffs(beta) ** 2
        self.exe_on = np.ones(J) if exe else np.zeros(J)
        self.exe_on[-1] = 0.0                                          # no burn at node N
        self.Q = _process_cov_cached(tuple(chief.as_array()), T, self.n,
                                     PROCESS_NOISE_RATE_M2PS)

    def blocks(self, idx: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """`values` at idx (J, E), in blocks of about _CHUNK_SAMPLES (node, sample) pairs
        (memory bounded at any horizon)."""
        c, f = np.empty(idx.shape), np.empty(idx.shape)
        step = max(1, _CHUNK_SAMPLES // max(self.J, 1))
        for a in range(0, idx.shape[1], step):
            c[:, a:a + step], f[:, a:a + step] = self.values(idx[:, a:a + step])
        return c, f

    def values(self, idx: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(c, f) (J, E) at the drift samples idx (J, E) of each node."""
        ti = self.t[:, None] + idx * self.h
        phi = stm_j2(self.chief, self.t[:, None], ti)                  # (J, E, 6, 6)
        y = (phi @ self.x0[:, None, :, None])[..., 0]                  # (J, E, 6)
        Q = self.Q[idx]                                                # (J, E, 6, 6)
        if self.model == "paper":
            return _quadratic_block(self.chief, ti, phi, y, Q, self.koz, self.rho2, self.s2,
                                    self.gam, self.uu, self.q, self.exe_on)
        psi = rtn_map(self.chief, ti)[..., :3, :] / np.asarray(self.koz.semi_axes_rtn_m
                                                                )[:, None]
        A = psi @ phi                                                  # (J, E, 3, 6)
        G = psi @ Q @ np.swapaxes(psi, -1, -2)
        p = (psi @ y[..., None])[..., 0]
        N1, K = _plane_extras(A, self.gam)
        c = _plane_c(p, _plane_entries(N1, K, G), K, self.rho2 * self.s2[1] / NAV_SHAPE[1] ** 2,
                     self.uu, self.exe_on, self.q)
        return c, np.sum(p * p, axis=-1)


def _quadratic_block(chief: KeplerElements, ti: np.ndarray, phi: np.ndarray, y: np.ndarray,
                     Q: np.ndarray, koz: KeepOutZone, rho2: np.ndarray, s2: np.ndarray,
                     gam: np.ndarray, uu: np.ndarray, q: float, exe_on: np.ndarray
                     ) -> tuple[np.ndarray, np.ndarray]:
    """The paper's row on one block of samples: p = Psi_pos y and g = Psi_pos^T W p written
    out (stm.rtn_map's position rows), grad_x0 f = 2 Phi^T g, process part of sigma^2 =
    4 g^T Qacc g."""
    w = koz.weights()
    arg = chief.mean_arg_lat(ti)
    cu, su = np.cos(arg), np.sin(arg)
    pr = y[..., 0] - cu * y[..., 2] - su * y[..., 3]
    pt = y[..., 1] + 2.0 * su * y[..., 2] - 2.0 * cu * y[..., 3]
    pn = su * y[..., 4] - cu * y[..., 5]
    f = w[0] * pr * pr + w[1] * pt * pt + w[2] * pn * pn
    wr, wt, wn = w[0] * pr, w[1] * pt, w[2] * pn
    g = np.stack([wr, wt, -cu * wr + 2.0 * su * wt, -su * wr - 2.0 * cu * wt, su * wn,
                  -cu * wn], axis=-1)                                  # (J, I, 6)
    gw = 2.0 * (np.swapaxes(phi, -1, -2) @ g[..., None])[..., 0]       # grad_x0 f
    proc = 4.0 * np.einsum("jia,jiab,jib->ji", g, Q, g)
    nav = rho2[:, None] * ((gw * gw) @ s2)
    v = np.einsum("jab,jia->jib", gam, gw)
    exe = exe_quad(np.broadcast_to(uu[:, None, :], v.shape), v)[0] * exe_on[:, None]
    return 1.0 - f + q * np.sqrt(np.maximum(nav + exe + proc, 1e-300)), f


def interpolated_peak(c: np.ndarray) -> np.ndarray:
    """Per node (J,), the largest c between samples estimated by the parabola through each
    sample and its two neighbours (exact for quadratics; c samples (J, I) of a smooth
    function of tau): max over i of c_i + (c_{i+1} - c_{i-1})^2 / (8 (2 c_i - c_{i-1} -
    c_{i+1})) where that curvature is negative, never below max_i c_i."""
    peak = c.max(axis=1)
    if c.shape[1] < 3:
        return peak
    cm, c0, cp = c[:, :-2], c[:, 1:-1], c[:, 2:]
    known = np.isfinite(cm) & np.isfinite(c0) & np.isfinite(cp)       # -inf: not evaluated
    with np.errstate(divide="ignore", invalid="ignore"):
        curv = np.where(known, 2.0 * c0 - cm - cp, 0.0)                # > 0: a local max
        excess = np.where(curv > 0, (cp - cm) ** 2 / (8.0 * curv), 0.0)
        # the vertex lies within one sample of i only if |cp - cm| <= 2 curv; else the
        # neighbour sample itself is the larger and is already counted
        excess = np.where(np.abs(cp - cm) <= 2.0 * curv, excess, 0.0)
    return np.maximum(peak, (c0 + excess).max(axis=1))
