"""Exact (nonlinear) conversions: Keplerian elements <-> qnsROE, elements <-> ECI.

qnsROE definition: D'Amico (2010), PhD thesis, eq. 2.2; scaled by the chief a [m].
All functions are vectorised over a leading batch axis: element arrays have shape
(..., 6) ordered [a, e, i, raan, argp, M] (radians).
"""

from __future__ import annotations

import numpy as np

from .constants import MU_M3PS2


def wrap_pi(x: np.ndarray) -> np.ndarray:
    """Wrap angles to [-pi, pi)."""
    return (np.asarray(x) + np.pi) % (2.0 * np.pi) - np.pi


def oe_to_roe(chief: np.ndarray, deputy: np.ndarray) -> np.ndarray:
    """Exact qnsROE of deputy w.r.t. chief, scaled by a_c [m] (D'Amico 2010, eq. 2.2)."""
    c, d = np.asarray(chief, float), np.asarray(deputy, float)
    ac, ec, ic, Oc, wc, Mc = np.moveaxis(c, -1, 0)
    ad, ed, id_, Od, wd, Md = np.moveaxis(d, -1, 0)
    dO = wrap_pi(Od - Oc)
    du = wrap_pi((Md + wd) - (Mc + wc))
    roe = np.stack([
        (ad - ac) / ac,
        du + dO * np.cos(ic),
        ed * np.cos(wd) - ec * np.cos(wc),
        ed * np.sin(wd) - ec * np.sin(wc),
        id_ - ic,
        dO * np.sin(ic),
    ], axis=-1)
    return roe * ac[..., None]


def roe_to_oe(chief: np.ndarray, roe_m: np.ndarray) -> np.ndarray:
    """Deputy Keplerian elements from chief elements and scaled qnsROE (exact inverse)."""
    c = np.asarray(chief, float)
    ac, ec, ic, Oc, wc, Mc = np.moveaxis(c, -1, 0)
    x = np.asarray(roe_m, float) / ac[..., None]
    da, dl, dex, dey, dix, diy = np.moveaxis(x, -1, 0)
    ad = ac * (1.0 + da)
    id_ = ic + dix
    dO = diy / np.sin(ic)
    Od = Oc + dO
    exd = ec * np.cos(wc) + dex
    eyd = ec * np.sin(wc) + dey
    ed = np.hypot(exd, eyd)
    wd = np.arctan2(eyd, exd)
    ud = (Mc + wc) + dl - dO * np.cos(ic)
    Md = ud - wd
    return np.stack([ad, ed, id_, Od, wd, Md], axis=-1)


def kepler_E(M: np.ndarray, e: np.ndarray, tol: float = 1e-14) -> np.ndarray:
    """Solve Kepler's equation M = E - e sin E (Newton; vectorised)."""
    M = np.asarray(M, float)
    e = np.broadcast_to(np.asarray(e, float), M.shape)
    E = np.where(e < 0.8, M, np.pi * np.ones_like(M))
    for _ in range(50):
        f = E - e * np.sin(E) - M
        dE = f / (1.0 - e * np.cos(E))
        E = E - dE
        if np.all(np.abs(dE) < tol):
            break
    return E


def oe_to_eci(oe: np.ndarray, mu: float = MU_M3PS2) -> np.ndarray:
    """Keplerian elements (..., 6) -> ECI state (..., 6) [m, m/s]."""
    oe = np.asarray(oe, float)
    a, e, i, O, w, M = np.moveaxis(oe, -1, 0)
    E = kepler_E(M, e)
    cE, sE = np.cos(E), np.sin(E)
    eta = np.sqrt(1.0 - e**2)
    # perifocal position / velocity
    xp = a * (cE - e)
    yp = a * eta * sE
    r = a * (1.0 - e * cE)
    nfac = np.sqrt(mu * a) / r
    vxp = -nfac * sE
    vyp = nfac * eta * cE
    cO, sO, cw, sw, ci, si = np.cos(O), np.sin(O), np.cos(w), np.sin(w), np.cos(i), np.sin(i)
    # columns P and Q of the perifocal -> ECI rotation
    P = np.stack([cO * cw - sO * sw * ci, sO * cw + cO * sw * ci, sw * si], axis=-1)
    Q = np.stack([-cO * sw - sO * cw * ci, -sO * sw + cO * cw * ci, cw * si], axis=-1)
    rv = xp[..., None] * P + yp[..., None] * Q
    vv = vxp[..., None] * P + vyp[..., None] * Q
    return np.concatenate([rv, vv], axis=-1)


def eci_to_oe(state: np.ndarray, mu: float = MU_M3PS2) -> np.ndarray:
    """ECI state (..., 6) -> osculating Keplerian elements (..., 6), elliptic orbits."""
    s = np.asarray(state, float)
    r, v = s[..., :3], s[..., 3:]
    rn = np.linalg.norm(r, axis=-1)
    h = np.cross(r, v)
    hn = np.linalg.norm(h, axis=-1)
    i = np.arccos(np.clip(h[..., 2] / hn, -1.0, 1.0))
    O = np.arctan2(h[..., 0], -h[..., 1])
    evec = np.cross(v, h) / mu - r / rn[..., None]
    e = np.linalg.norm(evec, axis=-1)
    energy = 0.5 * np.sum(v * v, axis=-1) - mu / rn
    a = -mu / (2.0 * energy)
    # node vector
    nvec = np.stack([np.cos(O), np.sin(O), np.zeros_like(O)], axis=-1)
    hhat = h / hn[..., None]
    m_axis = np.cross(hhat, nvec)  # 90 deg ahead of the node in the orbit plane
    w = np.arctan2(np.sum(evec * m_axis, -1), np.sum(evec * nvec, -1))
    # argument of latitude
    u = np.arctan2(np.sum(r * m_axis, -1), np.sum(r * nvec, -1))
    nu = u - w
    E = 2.0 * np.arctan2(np.sqrt(1.0 - e) * np.sin(nu / 2.0), np.sqrt(1.0 + e) * np.cos(nu / 2.0))
    M = E - e * np.sin(E)
    return np.stack([a, e, i, O % (2 * np.pi), w % (2 * np.pi), M % (2 * np.pi)], axis=-1)


def rtn_basis(state_eci: np.ndarray) -> np.ndarray:
    """Rotation matrices (..., 3, 3) whose rows are the R, T, N unit vectors in ECI."""
    s = np.asarray(state_eci, float)
    r, v = s[..., :3], s[..., 3:]
    rhat = r / np.linalg.norm(r, axis=-1, keepdims=True)
    h = np.cross(r, v)
    nhat = h / np.linalg.norm(h, axis=-1, keepdims=True)
    that = np.cross(nhat, rhat)
    return np.stack([rhat, that, nhat], axis=-2)


def eci_to_rtn_relative(chief_eci: np.ndarray, deputy_eci: np.ndarray
                        ) -> tuple[np.ndarray, np.ndarray]:
    """Relative position [m] and velocity [m/s] of the deputy in the rotating chief RTN frame."""
    c, d = np.asarray(chief_eci, float), np.asarray(deputy_eci, float)
    R = rtn_basis(c)
    dr = d[..., :3] - c[..., :3]
    dv = d[..., 3:] - c[..., 3:]
    r, v = c[..., :3], c[..., 3:]
    omega = np.cross(r, v) / np.sum(r * r, axis=-1, keepdims=True)  # frame angular velocity
    rho = np.einsum("...ij,...j->...i", R, dr)
    rho_dot = np.einsum("...ij,...j->...i", R, dv - np.cross(omega, dr))
    return rho, rho_dot


def roe_eci_jacobian(chief_oe: np.ndarray, roe_m: np.ndarray, h_m: float = 1e-2
                     ) -> np.ndarray:
    """d(deputy ECI state)/d(qnsROE) (k, 6, 6) at the states roe_m (k, 6) of chiefs with
    elements chief_oe (k, 6): central differences of `roe_to_oe` and `oe_to_eci` with a
    step of h_m metres of qnsROE (the map's second-order term is below 1e-6 m for
    errors of metres)."""
    roe = np.asarray(roe_m, float)
    jac = np.empty(roe.shape[:-1] + (6, 6))
    for i in range(6):
        e = np.zeros(6)
        e[i] = h_m
        jac[..., :, i] = (oe_to_eci(roe_to_oe(chief_oe, roe + e))
                          - oe_to_eci(roe_to_oe(chief_oe, roe - e))) / (2.0 * h_m)
    return jac
