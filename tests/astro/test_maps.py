"""Control input matrix Gamma and RTN map Psi (D'Amico 2010, near-circular, first order)
against the exact conversions of roe.py (two-body osculating, no J2)."""

from __future__ import annotations

import numpy as np
import pytest

from intentguide.astro import roe, stm
from intentguide.astro.elements import KeplerElements

DEFAULT = dict(a_m=6738140.0, i_deg=51.64, raan_deg=301.04, argp_deg=26.18)
ANOMALIES_DEG = np.degrees(np.linspace(0.0, 2.0 * np.pi, 12, endpoint=False))


def chief(mean_anomaly_deg: float, e: float = 5.581e-4) -> KeplerElements:
    d = DEFAULT
    return KeplerElements.from_degrees(d["a_m"], e, d["i_deg"], d["raan_deg"], d["argp_deg"],
                                       float(mean_anomaly_deg))


def gamma_fd(ch: KeplerElements, x0_m: np.ndarray, dv_mps: float = 1e-3) -> np.ndarray:
    """d(qnsROE)/d(dv_RTN) by central differences of the exact ROE definitions (6, 3)."""
    c = ch.as_array()
    chief_eci = roe.oe_to_eci(c)
    deputy_eci = roe.oe_to_eci(roe.roe_to_oe(c, x0_m))
    R = roe.rtn_basis(chief_eci)  # rows: R, T, N in ECI
    chief_oe = roe.eci_to_oe(chief_eci)
    cols = []
    for k in range(3):
        kick = np.zeros(6)
        kick[3:] = R[k] * dv_mps
        plus = roe.oe_to_roe(chief_oe, roe.eci_to_oe(deputy_eci + kick))
        minus = roe.oe_to_roe(chief_oe, roe.eci_to_oe(deputy_eci - kick))
        cols.append((plus - minus) / (2.0 * dv_mps))
    return np.stack(cols, axis=-1)


@pytest.mark.parametrize("mean_anomaly_deg", ANOMALIES_DEG)
@pytest.mark.parametrize("x0", [np.zeros(6), np.array([0.0, 200.0, 0.0, 50.0, 0.0, 50.0])])
def test_gamma_against_finite_differences(mean_anomaly_deg: float, x0: np.ndarray) -> None:
    """Gamma is the near-circular GVE: its error is O(e) relative to the 1/n scale.

    Measured max |Gamma - FD| over these 12 chief anomalies and both deputies: 1.33 m per
    m/s (1.38 over 20 anomalies; 2.8 e/n: e.g. the exact da row has 2/(n eta) e sin(nu)
    for a radial dv), against entries of size 2/n = 1752 m per m/s. Tolerance 2.0 m per
    m/s (about 4 e/n).
    """
    ch = chief(mean_anomaly_deg)
    err = np.abs(gamma_fd(ch, x0) - stm.control_matrix(ch, 0.0))
    assert err.max() <= 2.0


@pytest.mark.parametrize("mean_anomaly_deg", ANOMALIES_DEG[::3])
def test_gamma_error_vanishes_with_e(mean_anomaly_deg: float) -> None:
    """Near-circular chief (e = 1e-7), deputy at the chief: Gamma is exact up to the FD
    and rounding error. Measured 2.4e-4 m per m/s; tolerance 1e-2 (the O(e) terms of the
    default chief give 1.3, so this separates the first-order model from a wrong entry)."""
    ch = chief(mean_anomaly_deg, e=1e-7)
    err = np.abs(gamma_fd(ch, np.zeros(6)) - stm.control_matrix(ch, 0.0))
    assert err.max() <= 1e-2


def test_psi_velocity_rows_invert_gamma() -> None:
    """An impulse changes the velocity only: Psi(u) Gamma(u) = [0; I] exactly (algebra)."""
    ch = chief(0.0)
    t = np.linspace(0.0, ch.period_s, 17)
    prod = np.einsum("tij,tjk->tik", stm.rtn_map(ch, t), stm.control_matrix(ch, t))
    expect = np.vstack([np.zeros((3, 3)), np.eye(3)])
    np.testing.assert_allclose(prod, np.broadcast_to(expect, prod.shape), atol=1e-12)


def exact_rtn(ch: KeplerElements, x_m: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    c = ch.as_array()
    return roe.eci_to_rtn_relative(roe.oe_to_eci(c), roe.oe_to_eci(roe.roe_to_oe(c, x_m)))


def random_states(rng: np.random.Generator, size_m: float, count: int) -> np.ndarray:
    x = rng.normal(size=(count, 6))
    return x * (size_m / np.linalg.norm(x, axis=1, keepdims=True))


@pytest.mark.parametrize("size_m", [10.0, 50.0, 100.0, 300.0])
def test_psi_against_exact_rtn(size_m: float) -> None:
    """Psi vs the exact relative RTN state, |x| = size_m, 12 anomalies x 20 directions.

    The first-order map neglects O(e |x|) and O(|x|^2 / a) terms. Measured (240 random
    states per size): position error <= 1.45e-3 |x| (0.41 m at 300 m), velocity error
    <= 2.17e-6 |x| m/s (6.5e-4 m/s at 300 m), i.e. ~2.6 e |x| and ~3.4 e n |x|.
    Tolerances: 2e-3 |x| m and 3e-6 |x| m/s.
    """
    rng = np.random.default_rng(int(size_m))
    for M in ANOMALIES_DEG:
        ch = chief(M)
        psi = stm.rtn_map(ch, 0.0)
        for x in random_states(rng, size_m, 20):
            rho, rho_dot = exact_rtn(ch, x)
            y = psi @ x
            assert np.linalg.norm(y[:3] - rho) <= 2e-3 * size_m
            assert np.linalg.norm(y[3:] - rho_dot) <= 3e-6 * size_m


@pytest.mark.parametrize("size_m", [50.0, 300.0])
def test_psi_near_circular_is_second_order(size_m: float) -> None:
    """With e = 1e-7 only the O(|x|^2 / a) terms remain. Measured position error 0.017 m
    at 300 m and 4.7e-4 m at 50 m, both 1.27 |x|^2 / a (quadratic scaling). Tolerance:
    2 |x|^2 / a (0.027 m at 300 m, against 0.41 m from the O(e) terms at e = 5.6e-4)."""
    rng = np.random.default_rng(7)
    for M in ANOMALIES_DEG:
        ch = chief(M, e=1e-7)
        psi = stm.rtn_map(ch, 0.0)
        for x in random_states(rng, size_m, 10):
            rho, _ = exact_rtn(ch, x)
            assert np.linalg.norm(psi[:3] @ x - rho) <= 2.0 * size_m**2 / ch.a_m


def test_psi_components_single_elements() -> None:
    """Each qnsROE component maps to its textbook RTN pattern (D'Amico 2010, eq. 2.11):
    pure dlambda is along-track; pure da is radial offset; dix gives r_N = dix sin u."""
    ch = chief(37.0)
    u = float(ch.mean_arg_lat(0.0))
    psi = stm.rtn_map(ch, 0.0)
    np.testing.assert_allclose(psi[:3] @ [0, 100.0, 0, 0, 0, 0], [0, 100.0, 0], atol=1e-12)
    np.testing.assert_allclose(psi[:3] @ [10.0, 0, 0, 0, 0, 0], [10.0, 0, 0], atol=1e-12)
    np.testing.assert_allclose(psi[:3] @ [0, 0, 0, 0, 40.0, 0], [0, 0, 40.0 * np.sin(u)],
                               atol=1e-12)
    # ... and the exact map agrees to the first-order accuracy stated above
    rho, _ = exact_rtn(ch, np.array([0, 100.0, 0, 0, 0, 0]))
    assert np.linalg.norm(rho - [0, 100.0, 0]) <= 2e-3 * 100.0
