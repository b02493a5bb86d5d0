"""Passive-safety constraint: values against direct evaluation, gradients against finite
differences, covariance models against their definitions."""

import numpy as np
import pytest

from intentguide.astro.elements import KeplerElements
from intentguide.astro.stm import control_matrix, rtn_map, stm_j2
from intentguide.safety.covariance import EXE_FIXED_MPS, exe_cov, exe_quad, nav_cov
from intentguide.safety.passive import DriftGrid

CHIEF = KeplerElements.from_degrees(6738140.0, 5.581e-4, 51.64, 301.04, 26.18, 40.0)
N = 12
T = np.arange(N + 1) * 900.0


@pytest.fixture(scope="module")
def grid():
    return DriftGrid.build(CHIEF, T, 30.0, 1.25)


@pytest.fixture(scope="module")
def state():
    rng = np.random.default_rng(3)
    return rng.normal(size=(N + 1, 6)) * 60.0, rng.normal(size=(N, 3)) * 0.01


def test_f_is_range_ratio_squared(grid, state):
    x, u = state
    ev = grid.evaluate(x, u)
    post = x.copy()
    post[:-1] += np.einsum("jab,jb->ja", control_matrix(CHIEF, T[:-1]), u)
    for j in (0, 5, N):
        ti = T[j] + grid.tau_s
        y = np.einsum("iab,b->ia", stm_j2(CHIEF, T[j], ti), post[j])
        r = np.linalg.norm(np.einsum("iab,ib->ia", rtn_map(CHIEF, ti)[:, :3], y), axis=1)
        np.testing.assert_allclose(grid.r_koz_m * np.sqrt(ev["f"][j]), r, rtol=1e-10)


def test_sigma_matches_covariance_propagation(grid, state):
    """sigma^2 = g^T Sigma_ji g with Sigma propagated sample by sample (the recursion)."""
    x, u = state
    ev = grid.evaluate(x, u)
    j = 4
    rho = np.linalg.norm(rtn_map(CHIEF, T[j])[:3] @ x[j])
    G = control_matrix(CHIEF, T[j])
    Sig = nav_cov(rho, 1.25) + G @ exe_cov(u[j]) @ G.T
    post = x[j] + G @ u[j]
    t_prev = T[j]
    Sig_i = Sig.copy()
    for i, tau in enumerate(grid.tau_s):
        F = stm_j2(CHIEF, t_prev, T[j] + tau)
        # recursion of the supplement: Sigma_{i+1} = F Sigma_i F^T + Q
        Sig_i = F @ Sig_i @ F.T + 1e-6 * np.eye(6)
        t_prev = T[j] + tau
        if i in (0, 10, 49):
            y = stm_j2(CHIEF, T[j], T[j] + tau) @ post
            Pp = rtn_map(CHIEF, T[j] + tau)[:3]
            g = 2 * Pp.T @ Pp @ y / 30.0**2
            np.testing.assert_allclose(ev["sigma"][j, i], np.sqrt(g @ Sig_i @ g), rtol=1e-6)


@pytest.mark.parametrize("j", [0, 6, N])
def test_gradients_match_finite_differences(grid, state, j):
    x, u = state
    full = grid.evaluate(x, u)["c"]
    sel = np.argsort(-full, axis=1)[:, :4]
    out = grid.evaluate(x, u, grad=True, select=sel)
    for a in range(6):
        xp, xm = x.copy(), x.copy()
        xp[j, a] += 1e-4
        xm[j, a] -= 1e-4
        fd = (grid.evaluate(xp, u, select=sel)["c"][j]
              - grid.evaluate(xm, u, select=sel)["c"][j]) / 2e-4
        np.testing.assert_allclose(out["dc_dx"][j, :, a], fd, rtol=1e-5, atol=1e-9)
    if j < N:
        for a in range(3):
            up, um = u.copy(), u.copy()
            up[j, a] += 1e-7
            um[j, a] -= 1e-7
            fd = (grid.evaluate(x, up, select=sel)["c"][j]
                  - grid.evaluate(x, um, select=sel)["c"][j]) / 2e-7
            np.testing.assert_allclose(out["dc_du"][j, :, a], fd, rtol=1e-5, atol=1e-6)


def test_execution_covariance_definition():
    # at u = 0 both Gates stds equal the fixed part: Sigma = (0.3e-3)^2 I, no division by 0
    np.testing.assert_allclose(exe_cov(np.zeros(3)), EXE_FIXED_MPS**2 * np.eye(3))
    u = np.array([0.01, -0.02, 0.005])
    uh = u / np.linalg.norm(u)
    sm2 = (2e-3 * np.linalg.norm(u)) ** 2 + EXE_FIXED_MPS**2
    sd2 = (3e-4 * np.linalg.norm(u)) ** 2 + EXE_FIXED_MPS**2
    ref = sm2 * np.outer(uh, uh) + sd2 * (np.eye(3) - np.outer(uh, uh))
    np.testing.assert_allclose(exe_cov(u), ref, rtol=1e-12)
    v = np.array([1.0, 2.0, -0.5])
    val, du, dv = exe_quad(u, v)
    np.testing.assert_allclose(val, v @ ref @ v, rtol=1e-12)
    eps = 1e-7
    fd = [(exe_quad(u + eps * e, v)[0] - exe_quad(u - eps * e, v)[0]) / (2 * eps)
          for e in np.eye(3)]
    np.testing.assert_allclose(du, fd, rtol=1e-5)


def test_nav_covariance_units():
    # std of each component = rho * beta * 1e-3 * [0.1, 4, 2, 2, 2, 2]  [m]
    S = nav_cov(np.array(100.0), 2.0)
    np.testing.assert_allclose(np.sqrt(np.diag(S)), 100 * 2e-3 * np.array([0.1, 4, 2, 2, 2, 2]))
