"""Exact conversions: ROE -> OE -> ECI -> OE -> ROE round trips (hypothesis properties)."""

from __future__ import annotations

import math

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from intentguide.astro import roe
from intentguide.astro.elements import KeplerElements

CHIEF = KeplerElements.from_degrees(6738140.0, 5.581e-4, 51.64, 301.04, 26.18, 0.0)

component = st.floats(-300.0, 300.0, allow_nan=False)
roe_states = st.lists(component, min_size=6, max_size=6).map(np.array)
anomaly = st.floats(0.0, 2.0 * math.pi, allow_nan=False, exclude_max=True)

# Measured over 2,000 random draws (ROE components in +-300 m, any chief anomaly):
# ROE -> OE -> ROE max error 1.1e-8 m; through ECI and back 1.8e-8 m (float64 positions
# of 6.7e6 m carry ~1e-9 m of rounding, amplified by the angle conversions).
# Tolerance 1e-7 m.
TOL_M = 1e-7


def chief_oe(mean_anomaly_rad: float, raan_rad: float | None = None) -> np.ndarray:
    c = CHIEF.as_array()
    c[5] = mean_anomaly_rad
    if raan_rad is not None:
        c[3] = raan_rad
    return c


@settings(max_examples=300, deadline=None)
@given(x=roe_states, M=anomaly)
def test_roe_oe_roe(x: np.ndarray, M: float) -> None:
    c = chief_oe(M)
    np.testing.assert_allclose(roe.oe_to_roe(c, roe.roe_to_oe(c, x)), x, rtol=0, atol=TOL_M)


@settings(max_examples=300, deadline=None)
@given(x=roe_states, M=anomaly, raan=anomaly)
def test_roe_oe_eci_oe_roe(x: np.ndarray, M: float, raan: float) -> None:
    """Both spacecraft through ECI and back (osculating two-body elements)."""
    c = chief_oe(M, raan)
    d = roe.roe_to_oe(c, x)
    c2 = roe.eci_to_oe(roe.oe_to_eci(c))
    d2 = roe.eci_to_oe(roe.oe_to_eci(d))
    np.testing.assert_allclose(roe.oe_to_roe(c2, d2), x, rtol=0, atol=TOL_M)


@settings(max_examples=300, deadline=None)
@given(M=anomaly, raan=anomaly, e=st.floats(1e-5, 0.3), i=st.floats(0.05, 3.09))
def test_oe_eci_oe(M: float, raan: float, e: float, i: float) -> None:
    """Elements -> ECI -> elements, angles compared on the circle (argp and M each lose
    accuracy as e -> 0, their sum u does not). Measured over 5,000 random draws: a 1.1e-8 m,
    e 1.4e-15, i 3.1e-15 rad, RAAN 8.9e-16 rad, e * argp 1.0e-15, u 2.7e-15 rad.
    Tolerances: a 1e-6 m, e 1e-13, i 1e-13 rad, RAAN and u 1e-12 rad, argp 1e-12 / e rad."""
    oe = np.array([7000e3, e, i, raan, 1.0, M])
    back = roe.eci_to_oe(roe.oe_to_eci(oe))
    assert abs(back[0] - oe[0]) <= 1e-6
    assert abs(back[1] - oe[1]) <= 1e-13
    assert abs(back[2] - oe[2]) <= 1e-13
    assert abs(roe.wrap_pi(back[3] - oe[3])) <= 1e-12
    assert abs(roe.wrap_pi(back[4] - oe[4])) <= 1e-12 / e
    assert abs(roe.wrap_pi(back[4] + back[5] - oe[4] - oe[5])) <= 1e-12


@settings(max_examples=100, deadline=None)
@given(x=roe_states, M=anomaly)
def test_batched_equals_single(x: np.ndarray, M: float) -> None:
    """The conversions are vectorised over a leading axis with identical results."""
    c = chief_oe(M)
    xs = np.stack([x, -x, 0.5 * x])
    cs = np.broadcast_to(c, xs.shape)
    batch = roe.eci_to_oe(roe.oe_to_eci(roe.roe_to_oe(cs, xs)))
    for k in range(3):
        single = roe.eci_to_oe(roe.oe_to_eci(roe.roe_to_oe(c, xs[k])))
        np.testing.assert_allclose(batch[k], single, rtol=1e-15, atol=1e-12)


def test_zero_roe_is_the_chief() -> None:
    c = chief_oe(1.3)
    np.testing.assert_allclose(roe.roe_to_oe(c, np.zeros(6)), c, rtol=0, atol=1e-12)
    np.testing.assert_array_equal(roe.oe_to_roe(c, c), np.zeros(6))
