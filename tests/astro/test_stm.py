"""J2 state transition matrix (Koenig et al. 2017): identity, composition, J2 -> 0 limit,
vectorisation. The comparison with the nonlinear truth is in test_truth_validation.py."""

from __future__ import annotations

import math

import numpy as np
import pytest

from intentguide.astro import stm
from intentguide.astro.elements import KeplerElements

DEFAULT = dict(a_m=6738140.0, e=5.581e-4, i_deg=51.64, raan_deg=301.04, argp_deg=26.18)


def chief(mean_anomaly_deg: float = 0.0, **over: float) -> KeplerElements:
    kw = {**DEFAULT, **over}
    return KeplerElements.from_degrees(kw["a_m"], kw["e"], kw["i_deg"], kw["raan_deg"],
                                       kw["argp_deg"], mean_anomaly_deg)


class NoJ2Elements(KeplerElements):
    """Same chief with kappa = 0: no secular J2 in the rates nor in the STM."""

    @property
    def kappa(self) -> float:
        return 0.0


# Chiefs: the default one, a higher and more eccentric one, a near-polar one.
CHIEFS = [chief(0.0), chief(123.0, a_m=7200e3, e=0.01, i_deg=97.5), chief(40.0, e=0.1,
                                                                           a_m=8000e3)]


@pytest.mark.parametrize("ch", CHIEFS)
@pytest.mark.parametrize("t0", [0.0, 900.0, 3.7e4])
def test_identity_at_zero_tau(ch: KeplerElements, t0: float) -> None:
    np.testing.assert_array_equal(stm.stm_j2(ch, t0, t0), np.eye(6))
    np.testing.assert_array_equal(stm.stm_keplerian(ch.n_radps, 0.0), np.eye(6))


@pytest.mark.parametrize("ch", CHIEFS)
def test_composition(ch: KeplerElements) -> None:
    """Phi(t2, t0) = Phi(t2, t1) Phi(t1, t0).

    The STM is first order in kappa*tau, so one might expect a residual O((kappa tau)^2).
    Multiplying out shows the second-order products cancel: the e-vector columns multiply
    (ey, -ex) against (ex, ey), and the rotation by w'*tau is exact. Measured residual,
    relative to the largest entry (up to ~190 = 1.5 n tau at 20 orbits): 1.6e-16 for
    e = 5.6e-4, 0.01 and 0.1, i.e. rounding, while (kappa tau)^2 reaches 8.4e-3 here.
    Tolerance: 1e-13 relative (rounding with headroom; a genuine O((kappa tau)^2) defect
    would exceed it by 1e10).
    """
    T = ch.period_s
    triples = [(0.0, 900.0, 1800.0), (0.0, T, 2 * T), (1234.0, 3 * T, 10 * T),
               (0.0, 10 * T, 20 * T), (5 * T, 5.5 * T, 6.2 * T), (0.0, 0.3 * T, 0.7 * T)]
    for t0, t1, t2 in triples:
        direct = stm.stm_j2(ch, t0, t2)
        composed = stm.stm_j2(ch, t1, t2) @ stm.stm_j2(ch, t0, t1)
        scale = np.abs(direct).max()
        assert np.abs(direct - composed).max() <= 1e-13 * scale, (t0, t1, t2)
    # backwards: Phi(t0, t1) is the inverse of Phi(t1, t0)
    inv = stm.stm_j2(ch, 2 * T, 0.0) @ stm.stm_j2(ch, 0.0, 2 * T)
    np.testing.assert_allclose(inv, np.eye(6), atol=1e-12)


@pytest.mark.parametrize("mean_anomaly_deg", [0.0, 100.0, 250.0])
def test_j2_zero_limit_is_keplerian(mean_anomaly_deg: float) -> None:
    """With kappa = 0 the J2 STM reduces exactly to the Keplerian one (drift only)."""
    ref = chief(mean_anomaly_deg)
    ch0 = NoJ2Elements(ref.a_m, ref.e, ref.i_rad, ref.raan_rad, ref.argp_rad,
                       ref.mean_anomaly_rad)
    assert ch0.kappa == 0.0 and ch0.secular_rates()[1] == 0.0
    tau = np.linspace(0.0, 10 * ref.period_s, 37)
    np.testing.assert_allclose(stm.stm_j2(ch0, 0.0, tau),
                               stm.stm_keplerian(ref.n_radps, tau), rtol=0, atol=1e-12)
    # ... and the J2 part for the real chief is first order in kappa tau, not zero
    diff = np.abs(stm.stm_j2(ref, 0.0, tau[-1]) - stm.stm_keplerian(ref.n_radps, tau[-1]))
    ktau = ref.kappa * tau[-1]
    # measured 6.8 ktau: the dlambda/dix entry -kappa F S tau, F = 4 + 3 eta ~ 7
    assert 0.1 * ktau < diff[:, 2:].max() < 10 * ktau


def test_j2_entries_scale_with_kappa() -> None:
    """The J2 terms are linear in kappa: halving J2 (through kappa) halves Phi - Phi_kep
    (except the cos/sin(w' tau) rotation, second order: compared at small w' tau)."""
    ref = chief(0.0)

    class HalfJ2(KeplerElements):
        @property
        def kappa(self) -> float:
            return 0.5 * ref.kappa

    half = HalfJ2(*ref.as_array())
    tau = ref.period_s
    d_full = stm.stm_j2(ref, 0.0, tau) - stm.stm_keplerian(ref.n_radps, tau)
    d_half = stm.stm_j2(half, 0.0, tau) - stm.stm_keplerian(ref.n_radps, tau)
    # measured max |d_full - 2 d_half| = 4.5e-6 (the (w' tau)^2 / 2 term of cos) for
    # max |d_full| = 3.1e-2
    np.testing.assert_allclose(d_full, 2.0 * d_half, atol=2e-5)


@pytest.mark.parametrize("ch", CHIEFS)
def test_vectorised_equals_loop(ch: KeplerElements) -> None:
    """Stacked (T, 6, 6) / (T, 6, 3) builders equal per-step scalar calls."""
    t = np.linspace(0.0, 8 * ch.period_s, 41)
    t0, t1 = t[:-1], t[1:]
    phi = stm.stm_j2(ch, t0, t1)
    gam = stm.control_matrix(ch, t0)
    psi = stm.rtn_map(ch, t)
    assert phi.shape == (40, 6, 6) and gam.shape == (40, 6, 3) and psi.shape == (41, 6, 6)
    for j in range(t0.size):
        np.testing.assert_allclose(phi[j], stm.stm_j2(ch, float(t0[j]), float(t1[j])),
                                   rtol=1e-14, atol=1e-14)
        np.testing.assert_allclose(gam[j], stm.control_matrix(ch, float(t0[j])),
                                   rtol=1e-14, atol=1e-14)
    for j in range(t.size):
        np.testing.assert_allclose(psi[j], stm.rtn_map(ch, float(t[j])), rtol=1e-14,
                                   atol=1e-14)
    # broadcasting: nodes x drift samples -> (N, S, 6, 6)
    tau = ch.period_s * np.arange(1, 51) / 50
    grid = stm.stm_j2(ch, t0[:, None], t0[:, None] + tau[None, :])
    assert grid.shape == (40, 50, 6, 6)
    np.testing.assert_allclose(grid[7, 13], stm.stm_j2(ch, t0[7], t0[7] + tau[13]),
                               rtol=1e-14, atol=1e-14)


def test_propagate_linear_recursion() -> None:
    """propagate_linear = x_{j+1} = Phi(t_{j+1}, t_j)(x_j + Gamma_j u_j); without impulses it
    equals Phi(t_N, t_0) x_0 (composition)."""
    ch = chief(30.0)
    t = 900.0 * np.arange(13)
    x0 = np.array([0.0, 180.0, 0.0, 50.0, 0.0, 50.0])
    free = stm.propagate_linear(ch, x0, t)
    assert free.shape == (13, 6)
    np.testing.assert_allclose(free[-1], stm.stm_j2(ch, 0.0, t[-1]) @ x0, rtol=1e-13,
                               atol=1e-10)
    rng = np.random.default_rng(3)
    dv = rng.normal(scale=0.02, size=(12, 3))
    x = stm.propagate_linear(ch, x0, t, dv)
    ref = x0.copy()
    for j in range(12):
        ref = stm.stm_j2(ch, t[j], t[j + 1]) @ (ref + stm.control_matrix(ch, t[j]) @ dv[j])
        np.testing.assert_allclose(x[j + 1], ref, rtol=1e-13, atol=1e-10)


def test_kappa_matches_rates() -> None:
    """kappa = 3/4 n J2 (R_E/p)^2 and the secular rates of dynamics.md (Vallado 9-41)."""
    from intentguide.astro.constants import J2, R_E_M

    ch = chief(0.0)
    p = ch.a_m * (1 - ch.e**2)
    assert math.isclose(ch.kappa, 0.75 * ch.n_radps * J2 * (R_E_M / p) ** 2, rel_tol=1e-13)
    draan, dargp, dM = ch.secular_rates()
    ci = math.cos(ch.i_rad)
    assert math.isclose(draan, -1.5 * ch.n_radps * J2 * (R_E_M / p) ** 2 * ci, rel_tol=1e-13)
    assert math.isclose(dargp, 0.75 * ch.n_radps * J2 * (R_E_M / p) ** 2
                        * (4 - 5 * math.sin(ch.i_rad) ** 2), rel_tol=1e-12)
    assert math.isclose(dM - ch.n_radps, 0.75 * ch.n_radps * J2 * (R_E_M / p) ** 2 * ch.eta
                        * (2 - 3 * math.sin(ch.i_rad) ** 2), rel_tol=1e-12)
