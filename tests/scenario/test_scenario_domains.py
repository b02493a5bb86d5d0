"""Domains a-e (Table 1): membership, distance, sampling, bounded parametrisation."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from intentguide.scenario.domains import (
    DOMAIN_BOXES,
    distance_to_domain,
    domain_of,
    domain_param_to_roe,
    ei_sign,
    nearest_point,
    roe_to_domain_param,
    sample_in_domain,
)
from intentguide.vocab import DOMAINS

domains = st.sampled_from(DOMAINS)
signs = st.sampled_from([1, -1])
unit = st.floats(0.0, 1.0)
coord = st.floats(-400.0, 400.0, allow_nan=False)


def test_table1_boxes():
    assert DOMAIN_BOXES["a"].dlambda_m == (-5.0, 5.0)
    for d in "bc":
        assert DOMAIN_BOXES[d].dlambda_m == (100.0, 250.0)
    for d in "de":
        assert DOMAIN_BOXES[d].dlambda_m == (-250.0, -100.0)
    for d in "abd":
        assert DOMAIN_BOXES[d].safe and DOMAIN_BOXES[d].ei_m == (30.0, 70.0)
    for d in "ce":
        assert not DOMAIN_BOXES[d].safe and DOMAIN_BOXES[d].ei_m == (-5.0, 5.0)


def test_domain_of_examples():
    assert domain_of(np.array([0, 180, 0, 50, 0, 50.0]))[0] == "b"
    assert domain_of(np.array([0, 180, 0, -50, 0, -50.0]))[0] == "b"  # anti-parallel
    assert domain_of(np.array([0, -120, 0, 4, 0, 4.0]))[0] == "e"
    assert domain_of(np.array([0, 0, 0, 30, 0, 30.0]))[0] == "a"      # boundary
    name, nearest, dist = domain_of(np.array([0, 180, 0, 20, 0, 20.0]))
    assert name is None and nearest == "b"
    assert dist == pytest.approx(10 * np.sqrt(2))
    # da, dex, dix must be zero; dey != diy is off the set
    name, nearest, dist = domain_of(np.array([3.0, 0, 4.0, 50, 0, 50]))
    assert name is None and nearest == "a" and dist == pytest.approx(5.0)
    assert domain_of(np.array([3.0, 0, 4.0, 50, 0, 50]), tol_m=5.0)[0] == "a"
    _, _, dist = domain_of(np.array([0, 0, 0, 40, 0, 60.0]))
    assert dist == pytest.approx(np.sqrt(200.0))


def test_distance_vectorised():
    x = np.array([[0, 180, 0, 50, 0, 50.0], [0, 300, 0, 50, 0, 50], [0, 0, 0, 0, 0, 0]])
    d = distance_to_domain(x, "b")
    assert d.shape == (3,)
    assert d[0] == 0 and d[1] == pytest.approx(50.0)
    assert d[2] == pytest.approx(np.sqrt(100.0**2 + 2 * 30.0**2))


def test_ei_sign():
    assert ei_sign(np.array([0, 0, 0, 50, 0, 50.0])) == 1
    assert ei_sign(np.array([0, 0, 0, -50, 0, -50.0])) == -1
    assert ei_sign(np.array([0, 150, 0, 3, 0, -1.0])) == 0


@settings(max_examples=60, deadline=None, database=None)
@given(st.integers(0, 2**32 - 1), domains, st.one_of(st.none(), signs))
def test_samples_lie_in_domain(seed, name, sign):
    x = sample_in_domain(np.random.default_rng(seed), name, sign)
    assert x.shape == (6,)
    assert domain_of(x)[0] == name
    if DOMAIN_BOXES[name].safe and sign is not None:
        assert ei_sign(x) == sign


@settings(max_examples=60, deadline=None, database=None)
@given(domains, unit, unit, signs)
def test_param_roundtrip(name, p0, p1, sign):
    x = domain_param_to_roe(name, np.array([p0, p1]), sign)
    assert float(distance_to_domain(x, name)) <= 1e-9
    p, s = roe_to_domain_param(name, x)
    assert np.allclose(p, [p0, p1], atol=1e-12)
    if DOMAIN_BOXES[name].safe:
        assert s == sign
        assert np.allclose(domain_param_to_roe(name, p, s), x)


def test_param_batched():
    p = np.random.default_rng(0).uniform(size=(7, 2))
    sign = np.array([1, -1, 1, -1, 1, -1, 1])
    x = domain_param_to_roe("d", p, sign)
    assert x.shape == (7, 6)
    assert np.all(distance_to_domain(x, "d") <= 1e-9)
    assert np.all(np.sign(x[:, 3]) == sign)


@settings(max_examples=60, deadline=None, database=None)
@given(st.lists(coord, min_size=6, max_size=6), domains, st.integers(0, 1000))
def test_distance_is_to_nearest_point(xs, name, seed):
    x = np.array(xs)
    d = float(distance_to_domain(x, name))
    y = nearest_point(x, name)
    assert float(distance_to_domain(y, name)) <= 1e-9
    assert d == pytest.approx(np.linalg.norm(x - y), abs=1e-9)
    rng = np.random.default_rng(seed)
    others = np.stack([sample_in_domain(rng, name) for _ in range(20)])
    assert np.all(np.linalg.norm(others - x, axis=1) >= d - 1e-9)


def test_sample_in_domain_rejects_bad_sign():
    with pytest.raises(ValueError):
        sample_in_domain(np.random.default_rng(0), "a", 0)
    with pytest.raises(ValueError):
        sample_in_domain(np.random.default_rng(0), "z")
