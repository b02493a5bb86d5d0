"""Batched chief/deputy truth (truth.propagate_pairs, truth.min_range_pairs) against the
reference truth.propagate_eci (DOP853, rtol 1e-12) from the same initial ECI states.

Requirement (truth.propagate_pairs docstring, docs/VALIDATION.md): RTN relative position
error <= 1 mm over 16 chief orbits for separations up to 500 m, default chief and
perturbed chiefs (e up to 0.005, i 20-98 deg, a 6.6e6-7.6e6 m). Asserted here at the
0.1 mm aim; measured about 0.02 mm at the default 32 steps per orbit.
"""

from __future__ import annotations

import numpy as np
import pytest

from intentguide.astro import truth
from intentguide.astro.constants import MU_M3PS2
from intentguide.astro.elements import KeplerElements
from intentguide.astro.roe import eci_to_rtn_relative, oe_to_eci, roe_to_oe

DEFAULT = KeplerElements.from_degrees(6738140.0, 5.581e-4, 51.64, 301.04, 26.18, 0.0)
PERTURBED = [
    KeplerElements.from_degrees(6.6e6, 0.005, 20.0, 10.0, 200.0, 1.0),
    KeplerElements.from_degrees(7.6e6, 0.005, 98.0, 100.0, 80.0, 4.0),
    KeplerElements.from_degrees(7.0e6, 0.003, 70.0, 250.0, 300.0, 2.5),
]
CHIEFS = [DEFAULT, *PERTURBED]
# qnsROE [m], taken as osculating: RTN separations up to about 500 m at t = 0, growing to
# 800 m over 16 orbits by the J2 drift of osculating (not mean) differences and, for the
# last, da = 2 m
ROES = np.array([[0.0, 300.0, 0.0, 150.0, 0.0, 150.0],
                 [0.0, -200.0, 100.0, 100.0, -150.0, 120.0],
                 [0.0, 0.0, 200.0, 200.0, 200.0, -200.0],
                 [2.0, -150.0, 50.0, 30.0, 40.0, 60.0]])
TOL_RTN_M = 1e-4  # the 0.1 mm aim (the requirement is 1 mm)


def _period(a_m: float) -> float:
    return 2.0 * np.pi * np.sqrt(a_m**3 / MU_M3PS2)


def _states(chiefs: list[KeplerElements], roes: np.ndarray
            ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    c_oe = np.array([c.as_array() for c in chiefs])
    owner = np.repeat(np.arange(len(chiefs)), len(roes))
    d_oe = roe_to_oe(c_oe[owner], np.tile(roes, (len(chiefs), 1)))
    return oe_to_eci(c_oe), oe_to_eci(d_oe), owner


@pytest.fixture(scope="module")
def reference():
    """All chiefs and deputies over 16 orbits of the longest chief period, 40 samples per
    orbit, one propagate_eci run."""
    chief, dep, owner = _states(CHIEFS, ROES)
    t = np.linspace(0.0, 16.0 * _period(7.6e6), 16 * 40 + 1)
    ref = truth.propagate_eci(np.concatenate([chief, dep]), (0.0, t[-1]), t_eval=t)
    return chief, dep, owner, t, ref[:, :len(chief)], ref[:, len(chief):]


def _rtn_error(c, d, owner, ref_c, ref_d):
    rho, _ = eci_to_rtn_relative(c[:, owner], d)
    rho_ref, _ = eci_to_rtn_relative(ref_c[:, owner], ref_d)
    return np.linalg.norm(rho - rho_ref, axis=-1), np.linalg.norm(rho_ref, axis=-1)


@pytest.mark.parametrize("ci", range(len(CHIEFS)))
def test_rtn_error_within_tenth_of_a_millimetre_over_16_orbits(reference, ci):
    """One chief with its deputies at a time (the step follows that chief's period)."""
    chief, dep, owner, t, ref_c, ref_d = reference
    sel = np.flatnonzero(owner == ci)
    c, d = truth.propagate_pairs(chief[ci:ci + 1], dep[sel], np.zeros(sel.size, int), t)
    err, rng = _rtn_error(c, d, np.zeros(sel.size, int), ref_c[:, ci:ci + 1], ref_d[:, sel])
    assert rng[0].max() < 600.0 and rng.max() < 900.0   # osculating ROE: J2 drift
    assert err.max() < TOL_RTN_M, err.max(axis=0)
    # the chiefs themselves (absolute ECI): about 1 cm after 16 orbits, the quintic
    # Hermite interpolation between steps (the integration itself is mm-level)
    assert np.linalg.norm(c[..., :3] - ref_c[:, ci:ci + 1, :3], axis=-1).max() < 0.03


def test_all_chiefs_in_one_batch(reference):
    """Several chiefs together (the step follows the shortest period) and unsorted owners."""
    chief, dep, owner, t, ref_c, ref_d = reference
    perm = np.random.default_rng(3).permutation(owner.size)
    c, d = truth.propagate_pairs(chief, dep[perm], owner[perm], t)
    err, _ = _rtn_error(c, d, owner[perm], ref_c, ref_d[:, perm])
    assert err.max() < TOL_RTN_M
    np.testing.assert_array_equal(c[0], chief)
    np.testing.assert_array_equal(d[0], dep[perm])


def test_t_eval_is_hit_exactly():
    """Irregular epochs (not on the step grid) agree with the reference at those epochs; the
    step grid depends only on t_eval[-1], so an epoch's state does not depend on which
    other epochs are asked for, and the end state is the last step's state."""
    chief, dep, owner = _states([DEFAULT], ROES[:2])
    t_end = 3.0 * _period(DEFAULT.a_m)
    rng = np.random.default_rng(7)
    t = np.concatenate([[0.0], np.sort(rng.uniform(0.0, t_end, 25)), [t_end]])
    c, d = truth.propagate_pairs(chief, dep, owner, t)
    ref = truth.propagate_eci(np.concatenate([chief, dep]), (0.0, t_end), t_eval=t)
    err, _ = _rtn_error(c, d, owner, ref[:, :1], ref[:, 1:])
    assert err.max() < 1e-5
    assert np.linalg.norm(c[..., :3] - ref[:, :1, :3], axis=-1).max() < 0.02
    np.testing.assert_array_equal(d[0], dep)
    sub = np.array([0, 5, 17, t.size - 1])
    c2, d2 = truth.propagate_pairs(chief, dep, owner, t[sub])
    np.testing.assert_array_equal(c2, c[sub])
    np.testing.assert_array_equal(d2, d[sub])


def test_chunking_is_bit_identical():
    chief, dep, owner = _states([DEFAULT, PERTURBED[0]], ROES)
    t = np.linspace(0.0, 2.0 * _period(6.6e6), 61)
    one = truth.propagate_pairs(chief, dep, owner, t, chunk=10_000)
    for chunk in (1, 3):
        parts = truth.propagate_pairs(chief, dep, owner, t, chunk=chunk)
        np.testing.assert_array_equal(parts[0], one[0])
        np.testing.assert_array_equal(parts[1], one[1])
    axes = np.array([40.0, 120.0, 40.0])
    a = truth.min_range_pairs(chief, dep, owner, t, axes, chunk=10_000)
    b = truth.min_range_pairs(chief, dep, owner, t, axes, chunk=3)
    for x, y in zip(a, b, strict=True):
        np.testing.assert_array_equal(x, y)


def test_min_range_matches_the_full_states():
    chief, dep, owner = _states([DEFAULT, PERTURBED[2]], ROES)
    t = np.linspace(0.0, 2.0 * _period(DEFAULT.a_m), 201)
    c, d = truth.propagate_pairs(chief, dep, owner, t)
    rho, _ = eci_to_rtn_relative(c[:, owner], d)
    cols = np.arange(owner.size)
    per_dep = np.array([30.0, 80.0, 50.0]) * np.linspace(1.0, 2.0, owner.size)[:, None]
    for axes in (np.array([30.0, 80.0, 50.0]), per_dep, 100.0):
        s = np.sqrt(np.sum((rho / axes) ** 2, axis=-1))           # (T, k)
        j = np.argmin(s, axis=0)
        got = truth.min_range_pairs(chief, dep, owner, t, axes)
        np.testing.assert_allclose(got.distance, s[j, cols], rtol=1e-9)
        np.testing.assert_array_equal(got.t_s, t[j])
        np.testing.assert_allclose(got.rtn_m, rho[j, cols], rtol=0, atol=1e-6)


def test_relative_formulation_keeps_a_co_located_deputy_on_its_chief():
    """d = 0 stays exactly 0: the deputy is the chief bit for bit."""
    chief, _, _ = _states([DEFAULT], ROES[:1])
    t = np.linspace(0.0, _period(DEFAULT.a_m), 11)
    c, d = truth.propagate_pairs(chief, chief.copy(), np.array([0]), t)
    np.testing.assert_array_equal(d[:, 0], c[:, 0])
    # no deputies at all: the chiefs alone
    c0, d0 = truth.propagate_pairs(chief, np.zeros((0, 6)), np.zeros(0, int), t)
    np.testing.assert_array_equal(c0, c)
    assert d0.shape == (t.size, 0, 6)


@pytest.mark.parametrize("kwargs", [
    dict(t_eval=np.array([1.0, 2.0])),                 # does not start at 0
    dict(t_eval=np.array([0.0, 2.0, 2.0])),            # not strictly increasing
    dict(owner=np.array([0, 1])),                      # no chief 1
    dict(owner=np.array([0])),                         # one index per deputy
])
def test_rejects_bad_inputs(kwargs):
    chief, dep, owner = _states([DEFAULT], ROES[:2])
    args = dict(chief_eci=chief, deputy_eci=dep, owner=owner, t_eval=np.array([0.0, 10.0]))
    args.update(kwargs)
    with pytest.raises(ValueError):
        truth.propagate_pairs(**args)
    with pytest.raises(ValueError):
        truth.min_range_pairs(chief, dep, owner, np.array([0.0, 10.0]), [1.0, -1.0, 1.0])


@pytest.mark.parametrize("n_dep", [1, 3, 6])
def test_the_scalar_path_is_the_array_path_bit_for_bit(monkeypatch, n_dep):
    """Chunks of few columns are stepped in Python floats (`truth._scalar_chunk`): the
    states, the interpolated samples, the minimum ranges and the open-loop truth with
    impulses are those of the numpy path, bit for bit."""
    chief = KeplerElements(6_778_137.0, 0.001, np.deg2rad(51.6), 0.3, 1.1, 0.2)
    rng = np.random.default_rng(n_dep)
    x0 = np.array([0.0, 180.0, 0.0, 40.0, 0.0, 40.0])
    c0, d0 = truth.initial_eci(chief, x0)
    c = np.stack([c0, oe_to_eci(np.asarray(chief.as_array()) + [2e3, 0, 0, 0, 0, 0.5])])
    d = d0 + rng.normal(size=(n_dep, 6)) * [80.0, 80.0, 80.0, 0.08, 0.08, 0.08]
    own = (np.arange(n_dep) % 2).astype(np.intp)
    te = np.sort(np.r_[0.0, rng.uniform(0.0, 2.5 * chief.period_s, 9)])
    t = np.arange(0.0, 6 * 900.0 + 1.0, 900.0)
    imp = [(t[j], rng.normal(size=3) * 0.01) for j in range(len(t) - 1)]

    def run():
        return (truth.propagate_pairs(c, d, own, te), truth.propagate_pairs(c, d, own, te,
                                                                            at_nodes=True),
                tuple(truth.min_range_pairs(c, d, own, te, 30.0)),
                truth.propagate_relative(chief, x0, t, impulses=imp).rtn_m)

    assert 2 + n_dep <= truth.PAIRS_SCALAR_COLUMNS  # the scalar path runs
    scalar = run()
    monkeypatch.setattr(truth, "PAIRS_SCALAR_COLUMNS", 0)
    vector = run()
    flat_s, flat_v = [], []
    for tree, out in ((scalar, flat_s), (vector, flat_v)):
        for part in tree:
            out.extend(np.asarray(x) for x in (part if isinstance(part, tuple) else (part,)))
    assert len(flat_s) == len(flat_v) and all(
        a.shape == b.shape and np.array_equal(a, b) for a, b in zip(flat_s, flat_v, strict=True))
