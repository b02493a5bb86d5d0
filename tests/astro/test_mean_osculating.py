"""truth.mean_to_osculating: all-elements mean -> osculating map by one-orbit numerical
averaging (dynamics.md, "Mean versus osculating"). Numbers measured with this file's
helpers on the default chief; the map's cost is in docs/VALIDATION.md."""

from __future__ import annotations

import math

import numpy as np
import pytest

from intentguide.astro import roe, truth
from intentguide.astro.elements import KeplerElements

CHIEF = dict(a_m=6738140.0, e=5.581e-4, i_rad=math.radians(51.64),
             raan_rad=math.radians(301.04), argp_rad=math.radians(26.18))
GENERAL = np.array([5.0, 100.0, 30.0, 20.0, 25.0, 40.0])  # dynamics.md's general row


def pair(mean_anomaly_rad: float, x0: np.ndarray = GENERAL) -> np.ndarray:
    c = KeplerElements(mean_anomaly_rad=mean_anomaly_rad, **CHIEF).as_array()
    return np.stack([c, roe.roe_to_oe(c, x0)])


def test_secular_mean_is_kepler_elements_at() -> None:
    oe = np.concatenate([pair(0.4), pair(5.0, np.array([-3.0, 0, 60.0, -20.0, 10.0, 0]))])
    t = np.array([0.0, 900.0, 5504.5, 9e4])
    got = truth.secular_mean(oe, t)
    for k in range(oe.shape[0]):
        np.testing.assert_allclose(got[:, k], KeplerElements(*oe[k]).at(t), rtol=0,
                                   atol=1e-12)


def test_nonsingular_round_trip() -> None:
    oe = pair(2.0)
    back = truth.from_nonsingular(truth.to_nonsingular(oe))
    np.testing.assert_allclose(roe.oe_to_eci(back), roe.oe_to_eci(oe), rtol=0, atol=1e-6)


@pytest.mark.parametrize("M", [0.0, 1.7, 4.0])
def test_residuals_after_matching(M: float) -> None:
    """Residual (target - truth average, in m) of every element after 3 iterations:
    measured <= 1.6e-3 m per body and <= 2.7e-5 m between chief and deputy (the part the
    relative motion sees). Tolerances 5e-3 m and 1e-4 m. Matching a only leaves
    0.07-0.17 m between the two (in e, i, RAAN, u; asserted >= 0.05 m), which is where
    the RTN offset of docs/VALIDATION.md's 'a only' columns comes from."""
    oe = pair(M)
    r = truth.mean_residual_m(oe, truth.mean_to_osculating(oe))
    assert np.abs(r).max() <= 5e-3, r
    assert np.abs(r[1] - r[0]).max() <= 1e-4, r
    r_a = truth.mean_residual_m(oe, truth.mean_to_osculating_a(oe))
    assert np.abs(r_a[1] - r_a[0]).max() >= 0.05, r_a


def test_iterations_converge() -> None:
    """Residual per body after 1 / 2 / 3 / 4 iterations, M = 0: measured 37 / 0.80 /
    1.6e-3 / 5.4e-5 m (the last is the quadrature floor of the check)."""
    oe = pair(0.0)
    res = [np.abs(truth.mean_residual_m(oe, truth.mean_to_osculating(oe, iterations=k))).max()
           for k in (1, 2, 3, 4)]
    assert res[0] > 10.0 and res[1] < 2.0 and res[2] < 5e-3 and res[3] < 3e-4, res


def test_batched_equals_single() -> None:
    """All bodies in one propagation (as scp.verify does) gives the same states as each
    chief/deputy pair on its own (each body keeps its own averaging window): measured
    6e-6 m in ECI position (integrator steps differ; tolerance 1e-4 m) and 5e-8 m in the
    relative RTN position (tolerance 1e-6 m)."""
    a, b = pair(0.3), pair(3.3, np.array([0.0, -200.0, 0.0, 50.0, 0.0, 50.0]))
    both = roe.oe_to_eci(truth.mean_to_osculating(np.concatenate([a, b])))
    single = roe.oe_to_eci(np.concatenate([truth.mean_to_osculating(a),
                                           truth.mean_to_osculating(b)]))
    np.testing.assert_allclose(both[:, :3], single[:, :3], rtol=0, atol=1e-4)
    for k in (0, 2):
        rel_both, _ = roe.eci_to_rtn_relative(both[k], both[k + 1])
        rel_single, _ = roe.eci_to_rtn_relative(single[k], single[k + 1])
        np.testing.assert_allclose(rel_both, rel_single, rtol=0, atol=1e-6)


def test_initial_eci_match_options() -> None:
    ch = KeplerElements(mean_anomaly_rad=1.0, **CHIEF)
    oe = np.stack([ch.as_array(), roe.roe_to_oe(ch.as_array(), GENERAL)])
    for match, ref in (("all", truth.mean_to_osculating(oe)),
                       ("a", truth.mean_to_osculating_a(oe)), ("none", oe)):
        c, d = truth.initial_eci(ch, GENERAL, match=match)
        np.testing.assert_allclose(np.stack([c, d]), roe.oe_to_eci(ref), rtol=0, atol=1e-9)
    c, d = truth.initial_eci(ch, GENERAL)
    np.testing.assert_allclose(np.stack([c, d]), roe.oe_to_eci(truth.mean_to_osculating(oe)),
                               rtol=0, atol=1e-9)
    with pytest.raises(ValueError, match="match"):
        truth.initial_eci(ch, GENERAL, match="mean")  # type: ignore[arg-type]
