"""Passive-safety constraint: values against direct evaluation, gradients against finite
differences, covariance models against their definitions; both safety models (the paper's
quadratic row and the separating planes)."""

import dataclasses

import numpy as np
import pytest
from scipy.special import chdtri

from intentguide.astro.elements import KeplerElements
from intentguide.astro.stm import control_matrix, rtn_map, stm_j2
from intentguide.safety.covariance import (
    DRIFT_RISK,
    EXE_FIXED_MPS,
    MIN_IMPULSE_MPS,
    PROCESS_NOISE_RATE_M2PS,
    Q_DRIFT,
    exe_cov,
    exe_parts,
    exe_quad,
    nav_cov,
    q_for,
)
from intentguide.safety.koz import KeepOutZone
from intentguide.safety.passive import (
    PLANE_TILTS,
    DriftGrid,
    constraint_values,
    drift_process_cov,
)

CHIEF = KeplerElements.from_degrees(6738140.0, 5.581e-4, 51.64, 301.04, 26.18, 40.0)
N = 12
T = np.arange(N + 1) * 900.0


@pytest.fixture(scope="module")
def grid():
    return DriftGrid.build(CHIEF, T, 30.0, 1.25, model="paper")


@pytest.fixture(scope="module", params=["paper", "separation"])
def any_grid(request):
    return DriftGrid.build(CHIEF, T, 30.0, 1.25, model=request.param)


@pytest.fixture(scope="module")
def state():
    rng = np.random.default_rng(3)
    return rng.normal(size=(N + 1, 6)) * 60.0, rng.normal(size=(N, 3)) * 0.01


def test_f_is_range_ratio_squared(any_grid, state):
    grid = any_grid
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
    """sigma^2 = g^T Sigma_ji g, Sigma_ji = Phi Sigma_j0 Phi^T + int_0^tau Phi Qc Phi^T,
    the integral by a fine trapezoid rule on node j's own epochs (independent of the
    grid's Gauss-Legendre recursion and of its epoch simplification)."""
    x, u = state
    ev = grid.evaluate(x, u)
    j = 4
    rho = np.linalg.norm(rtn_map(CHIEF, T[j])[:3] @ x[j])
    G = control_matrix(CHIEF, T[j])
    Sig = nav_cov(rho, 1.25) + G @ exe_cov(u[j]) @ G.T
    post = x[j] + G @ u[j]
    assert grid.tau_s[0] == 0.0 and grid.tau_s.size == 51
    for i in (0, 1, 10, 50):
        tau = grid.tau_s[i]
        t_b = T[j] + tau
        s = np.linspace(T[j], t_b, 2001)
        F = stm_j2(CHIEF, s, t_b)
        integrand = PROCESS_NOISE_RATE_M2PS * F @ np.swapaxes(F, -1, -2)
        Q = np.trapezoid(integrand, s, axis=0) if tau > 0 else np.zeros((6, 6))
        Phi = stm_j2(CHIEF, T[j], t_b)
        Sig_i = Phi @ Sig @ Phi.T + Q
        y = Phi @ post
        Pp = rtn_map(CHIEF, t_b)[:3]
        g = 2 * Pp.T @ Pp @ y / 30.0**2
        np.testing.assert_allclose(ev["sigma"][j, i], np.sqrt(g @ Sig_i @ g), rtol=1e-6)


def test_process_noise_depends_on_drift_time_not_sample_count(state):
    """The same drift time on a 50- and a 500-sample grid: the same sigma (the former
    per-sample noise gave sigma depending on the grid)."""
    x, u = state
    a = DriftGrid.build(CHIEF, T, 30.0, 1.25, 1.0, 50, model="paper").evaluate(x, u)["sigma"]
    b = DriftGrid.build(CHIEF, T, 30.0, 1.25, 1.0, 500, dense=True,
                        model="paper").evaluate(x, u)["sigma"]
    np.testing.assert_allclose(b[:, ::10], a, rtol=1e-9)
    Qa = drift_process_cov(CHIEF, np.linspace(0, CHIEF.period_s, 51)[1:])
    Qb = drift_process_cov(CHIEF, np.linspace(0, CHIEF.period_s, 501)[1:])
    np.testing.assert_allclose(Qb[9::10], Qa, rtol=1e-8, atol=1e-14)


def test_horizon_scales_the_samples():
    g3 = DriftGrid.build(CHIEF, T, 30.0, 1.0, drift_orbits=3.0)
    assert g3.tau_s.size == 151 and g3.tau_s[-1] == pytest.approx(3 * CHIEF.period_s)
    g = DriftGrid.build(CHIEF, T, 30.0, 1.0, drift_orbits=1.5, samples_per_orbit=500,
                        dense=True)
    assert g.tau_s.size == 751
    with pytest.raises(ValueError, match="drift_orbits"):
        DriftGrid.build(CHIEF, T, 30.0, 1.0, drift_orbits=0.0)


@pytest.mark.parametrize("j", [0, 6, N])
def test_gradients_match_finite_differences(any_grid, state, j):
    grid = any_grid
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


@pytest.mark.parametrize("model", ["paper", "separation"])
@pytest.mark.parametrize("axes", [(30.0, 30.0, 30.0), (20.0, 60.0, 35.0)])
def test_fast_dense_values_equal_the_grid(state, axes, model, monkeypatch):
    """constraint_values (in blocks, no per-sample matrices) == DriftGrid.evaluate, sphere
    and ellipsoid, both models; blocks smaller than the grid."""
    import intentguide.safety.passive as passive
    monkeypatch.setattr(passive, "_CHUNK_SAMPLES", 700)
    x, u = state
    koz = KeepOutZone(axes)
    ev = DriftGrid.build(CHIEF, T, koz, 1.25, 1.5, 500, dense=True, model=model).evaluate(x, u)
    c, f = constraint_values(CHIEF, T, x, u, koz, 1.25, 1.5, 500, model=model)
    np.testing.assert_allclose(f, ev["f"], rtol=1e-10)
    np.testing.assert_allclose(c, ev["c"], rtol=1e-10, atol=1e-10)


def test_interpolated_peak_between_samples():
    from intentguide.safety.passive import interpolated_peak
    s = np.linspace(0.0, 1.0, 11)
    q = 1.0 - 50.0 * (s - 0.537) ** 2                  # a parabola: its peak is exact
    assert interpolated_peak(q[None])[0] == pytest.approx(1.0, abs=1e-12)
    tau = np.linspace(0, 2 * np.pi, 40)
    c = np.cos(3 * tau + 0.3)[None]
    assert c.max() < 0.99 and interpolated_peak(c)[0] == pytest.approx(1.0, abs=2e-3)


def test_keep_out_zone():
    from intentguide.safety.koz import KeepOutZone
    z = KeepOutZone((20.0, 80.0, 40.0))
    assert not z.is_sphere and z.scale_m == 20.0 and z.shape == (1.0, 4.0, 2.0)
    assert z.distance_ratio(np.array([0.0, 80.0, 0.0])) == pytest.approx(1.0)
    assert KeepOutZone.sphere(30.0).describe() == "keep-out sphere r = 30 m"
    with pytest.raises(ValueError, match="semi-axes"):
        KeepOutZone((1.0, -1.0, 1.0))


# --- the separating-plane model -------------------------------------------------------

Q_ELLIPSOID = float(np.sqrt(chdtri(6, 1.35e-3)))  # chi2_6 quantile of 1 - 1.35e-3


def test_the_drift_bound_is_the_six_dimensional_ellipsoid():
    assert Q_DRIFT == pytest.approx(Q_ELLIPSOID, rel=1e-12)
    assert DRIFT_RISK == 1.35e-3
    assert q_for("paper") == 3.0 and q_for("separation") == Q_DRIFT


def _plane_reference(x, u, j, tau, axes=(30.0, 30.0, 30.0), beta=1.25):
    """c of every candidate plane at node j, drift offset tau, from the covariance
    definitions: Sigma_j0 = nav + Gamma Sigma_exe(u, burn only) Gamma^T, propagated, plus
    the process noise integral (trapezoid); p' = W^1/2 Psi y; c_n = 1 - n.p' + 3 sqrt(n^T
    W^1/2 Psi Sigma Psi^T W^1/2 n) with q the radius of the 6-D 1 - 1.35e-3 confidence
    ellipsoid, from scipy's chi-square quantile."""
    rho = np.linalg.norm(rtn_map(CHIEF, T[j])[:3] @ x[j])
    G = control_matrix(CHIEF, T[j])
    uj = u[j] if j < N else np.zeros(3)
    Sig = nav_cov(rho, beta) + (G @ exe_cov(uj, burn_only=True) @ G.T if j < N else 0.0)
    t_b = T[j] + tau
    s = np.linspace(T[j], t_b, 2001)
    F = stm_j2(CHIEF, s, t_b)
    Q = (np.trapezoid(PROCESS_NOISE_RATE_M2PS * F @ np.swapaxes(F, -1, -2), s, axis=0)
         if tau > 0 else np.zeros((6, 6)))
    Phi = stm_j2(CHIEF, T[j], t_b)
    B = rtn_map(CHIEF, t_b)[:3] / np.asarray(axes)[:, None]
    p = B @ Phi @ (x[j] + G @ uj)
    Sp = B @ (Phi @ Sig @ Phi.T + Q) @ B.T
    out = []
    for tilt in PLANE_TILTS:
        m = p * np.array([1.0, tilt, 1.0])
        n = m / np.linalg.norm(m)
        out.append(1.0 - n @ p + Q_ELLIPSOID * np.sqrt(n @ Sp @ n))
    return np.array(out)


@pytest.mark.parametrize("axes", [(30.0, 30.0, 30.0), (20.0, 60.0, 35.0)])
def test_plane_rows_match_their_definition(state, axes):
    x, u = state
    g = DriftGrid.build(CHIEF, T, KeepOutZone(axes), 1.25, model="separation")
    ev = g.evaluate(x, u)
    for j in (0, 4, N):
        for i in (0, 1, 17, 50):
            ref = _plane_reference(x, u, j, g.tau_s[i], axes)
            np.testing.assert_allclose(ev["c"][j, i], ref.min(), rtol=1e-6, atol=1e-9)


def test_planes_never_stricter_than_the_paper_row(state):
    """At the same q: the sphere's normal is a candidate, 2 d c_n <= c_quad (d = |p'|),
    and the execution term is smaller: wherever the paper's row holds, the separation row
    holds (the separation model's q, the drift bound, is the larger)."""
    x, u = state
    x = x * np.linspace(0.2, 3.0, N + 1)[:, None]
    evq = DriftGrid.build(CHIEF, T, 30.0, 1.25, q=Q_DRIFT, model="paper").evaluate(x, u)
    cq = evq["c"]
    cs = DriftGrid.build(CHIEF, T, 30.0, 1.25, model="separation").evaluate(x, u)["c"]
    assert np.any(cq <= 0.0) and np.any(cq > 0.0)
    assert np.all(cs[cq <= 0.0] <= 0.0)
    assert np.all(cs <= cq / (2.0 * np.sqrt(evq["f"])) + 1e-12)


def test_plane_row_is_a_conservative_chance_constraint():
    """Monte Carlo of the linear model at one drift sample: where c <= 0, the fraction of
    draws inside the keep-out sphere is at most the design risk (1.35e-3); the along-track
    uncertainty that the radial-normal plane ignores is made large on purpose."""
    rng = np.random.default_rng(11)
    p = np.array([1.0, 3.0, 1.0])                  # unit-sphere position: R-N distance 1.41
    Sp = np.diag([0.01, 4.0, 0.01])                # along-track std 2 zone radii
    from intentguide.safety.passive import plane_normals
    n = plane_normals(p)
    c = 1.0 - n @ p + 3.0 * np.sqrt(np.einsum("ca,ab,cb->c", n, Sp, n))
    assert c.min() <= 0.0 and c[0] > 0.0         # only the tilted planes certify it
    draws = rng.multivariate_normal(p, Sp, size=400_000)
    inside = np.mean(np.sum(draws * draws, axis=1) < 1.0)
    assert inside <= 1.35e-3


@pytest.mark.parametrize("burn_only", [False, True])
def test_execution_covariance_is_isotropic_plus_rank_one(burn_only):
    """exe_parts: Sigma_exe(u) = alpha I + gamma u u^T (what the plane rows use), below,
    at and above the minimum impulse and at u = 0."""
    u = np.array([[0.0, 0.0, 0.0], [3e-5, -2e-5, 1e-5], [1e-4, 0.0, 0.0],
                  [4e-3, 1e-2, -2e-3]])
    alpha, gamma = exe_parts(u, burn_only)
    want = exe_cov(u, burn_only)
    got = alpha[:, None, None] * np.eye(3) + gamma[:, None, None] * u[:, :, None] * u[:, None]
    np.testing.assert_allclose(got, want, rtol=1e-12, atol=1e-24)


def test_no_execution_error_without_a_burn():
    assert np.all(exe_cov(np.zeros(3), burn_only=True) == 0.0)
    u = np.array([0.01, -0.02, 0.005])
    np.testing.assert_allclose(exe_cov(u, burn_only=True), exe_cov(u), rtol=1e-12)
    small = np.array([3e-5, -2e-5, 1e-5])       # below the minimum impulse: ramped
    frac = np.sum(small**2) / MIN_IMPULSE_MPS**2
    ref = exe_cov(small) - (1.0 - frac) * EXE_FIXED_MPS**2 * np.eye(3)
    np.testing.assert_allclose(exe_cov(small, burn_only=True), ref, rtol=1e-12)
    v = np.array([1.0, 2.0, -0.5])
    for uu in (u, small):
        val, du, _ = exe_quad(uu, v, burn_only=True)
        np.testing.assert_allclose(val, v @ exe_cov(uu, burn_only=True) @ v, rtol=1e-12)
        eps = 1e-9
        fd = [(exe_quad(uu + eps * e, v, True)[0] - exe_quad(uu - eps * e, v, True)[0])
              / (2 * eps) for e in np.eye(3)]
        np.testing.assert_allclose(du, fd, rtol=1e-5)


@pytest.mark.parametrize("model", ["paper", "separation"])
@pytest.mark.parametrize("orbits", [1.0, 4.0])
def test_windowed_dense_values_find_the_full_grids_peak(model, orbits):
    """dense_values (coarse samples, then windows around the maxima that can reach 0)
    gives every node the full dense grid's peak, on states near the keep-out zone."""
    from intentguide.safety.passive import dense_values, interpolated_peak
    rng = np.random.default_rng(5)
    for _ in range(4):
        x = rng.normal(size=(N + 1, 6)) * np.array([2.0, 40.0, 20.0, 20.0, 20.0, 20.0])
        u = rng.normal(size=(N, 3)) * 0.003
        full, _ = constraint_values(CHIEF, T, x, u, KeepOutZone.sphere(20.0), 1.0, orbits,
                                    500, model=model)
        win, _ = dense_values(CHIEF, T, x, u, KeepOutZone.sphere(20.0), 1.0, orbits, 500,
                              model=model)
        known = np.isfinite(win)
        np.testing.assert_allclose(win[known], full[known], rtol=1e-12, atol=1e-12)
        assert known.mean() < 0.6
        reach = full.max(axis=1) > -WINDOW_RISE
        np.testing.assert_allclose(win.max(axis=1)[reach], full.max(axis=1)[reach],
                                   rtol=0, atol=1e-12)
        np.testing.assert_allclose(interpolated_peak(win)[reach],
                                   interpolated_peak(full)[reach], rtol=0, atol=1e-12)


@pytest.mark.parametrize("model", ["paper", "separation"])
@pytest.mark.parametrize("orbits", [1.0, 4.0])
def test_dense_values_take_the_optimizer_grids_samples(model, orbits):
    """The optimizer grid's values (DriftGrid.evaluate, 50 samples per orbit) are the
    dense grid's every 10th sample: given as coarse_cf (what the SCP's dense pass does)
    they give the dense values computed from scratch, to rounding, after a burn and with
    every burn missed; coarse_matches says when the samples coincide."""
    from intentguide.safety.passive import coarse_matches, dense_values
    assert coarse_matches(orbits, 50, 10) and coarse_matches(16.0, 50, 10)
    assert not coarse_matches(0.33, 50, 10)       # 165 dense samples, 17 coarse ones
    rng = np.random.default_rng(6)
    koz = KeepOutZone.sphere(20.0)
    x = rng.normal(size=(N + 1, 6)) * np.array([2.0, 40.0, 20.0, 20.0, 20.0, 20.0])
    u = rng.normal(size=(N, 3)) * 0.003
    grid = DriftGrid.build(CHIEF, T, koz, 1.0, orbits, 50, model=model)
    missed_grid = dataclasses.replace(grid, exe_mask=np.zeros_like(grid.exe_mask))
    for missed, g, uu in ((False, grid, u), (True, missed_grid, np.zeros_like(u))):
        ev = g.evaluate(x, uu)
        ref = dense_values(CHIEF, T, x, u, koz, 1.0, orbits, 500, model=model, missed=missed)
        got = dense_values(CHIEF, T, x, u, koz, 1.0, orbits, 500, model=model, missed=missed,
                           coarse_cf=(ev["c"], ev["f"]))
        for a, b in zip(got, ref, strict=True):
            assert np.array_equal(np.isfinite(a), np.isfinite(b))
            np.testing.assert_allclose(a[np.isfinite(a)], b[np.isfinite(b)], rtol=1e-9,
                                       atol=1e-9)


WINDOW_RISE = 0.05
