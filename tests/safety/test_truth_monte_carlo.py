"""The separating-plane chance constraint against a nonlinear-truth Monte Carlo: where the
constraint holds (c <= 0 at every drift sample), no draw of the stated navigation and
execution errors, integrated in the two-body + J2 truth over the whole horizon, enters the
keep-out zone; where the paper's quadratic row is violated only by along-track error
(which cannot close an E/I separation), the truth agrees with the separation row."""

import numpy as np
import pytest

from intentguide.astro.elements import KeplerElements
from intentguide.astro.stm import control_matrix
from intentguide.safety.covariance import Q_DRIFT
from intentguide.safety.koz import KeepOutZone
from intentguide.safety.montecarlo import drift_hits, truth_drift_hits
from intentguide.safety.passive import constraint_values, dense_values

CHIEF = KeplerElements.from_degrees(6738140.0, 5.581e-4, 51.64, 301.04, 26.18, 0.0)
KOZ = KeepOutZone.sphere(30.0)
DRAWS = 2000


def _after_burn(z, u, t=0.0):
    """Pre-impulse state x = z - Gamma u whose burn u ends at the post-impulse state z."""
    g = control_matrix(CHIEF, np.array([t]))[0]
    return np.asarray(z, float) - g @ np.asarray(u, float)


def _values(x, u, orbits, model):
    t = np.array([0.0, 900.0])
    xs = np.vstack([x, x])       # node 1 is a dummy (x_N, no burn), node 0 carries the burn
    return constraint_values(CHIEF, t, xs, np.asarray(u, float)[None], KOZ, 1.0, orbits, 50,
                             model=model)[0][0]


@pytest.mark.parametrize("v", [40.0, 55.0])
def test_a_day_after_a_burn_on_an_ei_orbit(v):
    """A 1 cm/s along-track burn that leaves the deputy on an E/I orbit of separation v:
    the paper's row, paying 3 sigma of the along-track error that the fixed 0.3 mm/s
    execution error builds over 16 orbits, is violated; the separation row holds; 2000
    truth draws over the day never enter the 30 m sphere."""
    z = np.array([0.0, 0.0, 0.0, v, 0.0, v])
    u = np.array([0.0, 0.01, 0.0])
    x = _after_burn(z, u)
    assert _values(x, u, 16.0, "paper").max() > 0.0
    assert _values(x, u, 16.0, "separation").max() <= 0.0
    tau = np.linspace(0.0, 16.0 * CHIEF.period_s, 16 * 100 + 1)
    hits, d = truth_drift_hits(CHIEF, np.zeros(1), x[None], u[None], np.ones(1, bool), KOZ,
                               1.0, tau, DRAWS, np.random.default_rng(7), burn_only=True,
                               method="nonlinear")
    assert hits.sum() == 0
    assert d.min() > 1.0 and d.min() < v / 30.0          # the drift does come close


def test_truth_and_linear_monte_carlo_agree_where_it_is_unsafe():
    """A V-bar hold 110 m along track after a burn (no E/I separation): the separation row
    is violated over 8 orbits, and both Monte Carlos find entries at similar rates (the
    truth integrator and the draw mapping are the linear model's, to first order)."""
    z = np.array([0.0, 110.0, 0.0, 2.0, 0.0, 2.0])
    u = np.array([0.0, 0.005, 0.0])
    x = _after_burn(z, u)
    assert _values(x, u, 8.0, "separation").max() > 0.0
    tau = np.linspace(0.0, 8.0 * CHIEF.period_s, 8 * 100 + 1)
    hit_t, _ = truth_drift_hits(CHIEF, np.zeros(1), x[None], u[None], np.ones(1, bool), KOZ,
                                1.0, tau, 1000, np.random.default_rng(3), burn_only=True,
                                method="nonlinear")
    hit_l = drift_hits(CHIEF, np.zeros(1), x[None], u[None], np.ones(1, bool), KOZ, 1.0, tau,
                       1000, np.random.default_rng(3), burn_only=True)
    pt, pl = hit_t.mean(), hit_l.mean()
    assert pt > 0.02 and pl > 0.02
    assert abs(pt - pl) < 0.05 + 0.2 * pl


@pytest.mark.parametrize("draws", [500, pytest.param(DRAWS, marks=pytest.mark.slow)])
def test_converged_three_orbit_plan_has_no_truth_entries(draws):
    """The default scenario through three fixed waypoints, solved for 3 orbits (the
    separation model): every burn's drift, `draws` truth draws each over the 3 orbits
    (500 in the default suite, 2000 in the slow one), stays outside the zone, and so does
    every missed burn's."""
    from intentguide.schemas import Waypoints, default_scenario
    from intentguide.scp.api import solve
    from intentguide.scp.solver import SCPSettings

    sc = default_scenario().model_copy(update={"drift_orbits": 3.0})
    wp = Waypoints.model_validate({"dt_s": 900.0, "waypoints": [
        {"behavior": "drift_minus_v", "domain": "a", "roe_m": [0, 0, 0, 45, 0, 45], "steps": 16},
        {"behavior": "station_keeping", "domain": "a", "roe_m": [0, 1, 0, 45, 0, 45],
         "steps": 16},
        {"behavior": "drift_plus_v", "domain": "b", "roe_m": [0, 180, 0, 50, 0, 50],
         "steps": 16}]})
    sol = solve(sc, wp, None, SCPSettings(waypoint_regions="none", missed_burn_safe=True))
    assert sol.status == "converged"
    t, x, u = sol.t_s, sol.roe_m, sol.dv_rtn_mps
    c, _ = dense_values(_chief(sc), t, x, u, KOZ, sc.beta, 3.0)
    assert c.max() <= 0.0
    burns = np.flatnonzero(np.linalg.norm(u, axis=1) > 1e-4)
    assert burns.size >= 2
    tau = np.linspace(0.0, 3.0 * _chief(sc).period_s, 301)
    rng = np.random.default_rng(0)
    post, _ = truth_drift_hits(_chief(sc), t[burns], x[burns], u[burns],
                               np.ones(burns.size, bool), KOZ, sc.beta, tau, draws, rng, True,
                               method="nonlinear")
    miss, _ = truth_drift_hits(_chief(sc), t[burns], x[burns], np.zeros((burns.size, 3)),
                               np.zeros(burns.size, bool), KOZ, sc.beta, tau, draws, rng,
                               True, method="nonlinear")
    assert post.sum() == 0 and miss.sum() == 0


def _chief(sc):
    from intentguide.scenario.context import chief_elements
    return chief_elements(sc)


# A 16-orbit flyby plan's burn (seed 27182, scenario 24 of the horizon benchmark): node 12,
# the chief at that epoch, the pre-impulse state and the burn; beta 1.5, 40 m sphere.
DAY_CHIEF = KeplerElements(6738140.0, 0.0005581, 0.9012880257298718, 5.25413918020373,
                           0.45692719817211547, 4.6297154895007475)
DAY_T = 10800.0
DAY_X = np.array([-0.2412292284406875, 242.4050967675401, -2.3183379290905703,
                  -6.963615309733286, -4.267910939493839, -7.937143809378247])
DAY_U = np.array([0.0023079442182753836, 0.010801833734679219, 0.02023035171896701])


def _active_at(q):
    """The burn's post-impulse state with da and the e/i vectors scaled until the
    separation row is active (max c = 0 over the day) at this q: (x, max c)."""
    koz = KeepOutZone.sphere(40.0)
    g = control_matrix(DAY_CHIEF, np.array([DAY_T]))[0]
    z = DAY_X + g @ DAY_U

    def cmax(s):
        x = z * np.array([s, 1.0, s, s, s, s]) - g @ DAY_U
        c = constraint_values(DAY_CHIEF, np.array([DAY_T, DAY_T + 900.0]), np.vstack([x, x]),
                              DAY_U[None], koz, 1.5, 16.0, 50, q=q)[0][0]
        return float(c.max()), x

    lo, hi = 1.6, 2.1
    assert cmax(lo)[0] > 0.0 >= cmax(hi)[0]
    for _ in range(12):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if cmax(mid)[0] > 0.0 else (lo, mid)
    return cmax(hi)[1], cmax(hi)[0]


def test_per_sample_rows_bound_no_drift_the_ellipsoid_rows_do():
    """At 3 sigma per sample (the paper's q) a row can be active at a day while the whole
    drift enters at about the design risk: a Monte Carlo of 2000 draws would see entries.
    At Q_DRIFT (the 6-D confidence ellipsoid: the whole drift's risk <= 1.35e-3) the
    active row's drift never enters in 6000 linear and 2000 truth draws."""
    koz = KeepOutZone.sphere(40.0)
    tau = np.linspace(0.0, 16.0 * DAY_CHIEF.period_s, 1601)
    t, one = np.array([DAY_T]), np.ones(1, bool)
    x3, c3 = _active_at(3.0)
    assert -2e-3 <= c3 <= 0.0
    hits3 = drift_hits(DAY_CHIEF, t, x3[None], DAY_U[None], one, koz, 1.5, tau, 6000,
                       np.random.default_rng(3), burn_only=True)
    assert hits3.sum() >= 3                        # about 1e-3 of the drifts enter
    xq, cq = _active_at(Q_DRIFT)
    assert -2e-3 <= cq <= 0.0
    hits = drift_hits(DAY_CHIEF, t, xq[None], DAY_U[None], one, koz, 1.5, tau, 6000,
                      np.random.default_rng(3), burn_only=True)
    assert hits.sum() == 0
    th, d = truth_drift_hits(DAY_CHIEF, t, xq[None], DAY_U[None], one, koz, 1.5, tau, DRAWS,
                             np.random.default_rng(4), burn_only=True, method="nonlinear")
    assert th.sum() == 0 and d.min() < 1.2           # it does come close


def test_tangent_draws_match_integrated_draws_over_a_day():
    """The report's truth Monte Carlo ("tangent": the nominal drift integrated, each draw
    on the truth's tangent map about it) against every draw integrated ("nonlinear"), on
    the same draws over 16 orbits: the active flyby burn above (its drifts come within
    1.25 of the zone's radius) and a V-bar hold whose drifts do enter. The distance ratio
    agrees within 1e-4 (4 mm at 40 m), and the same draws enter."""
    koz = KeepOutZone.sphere(40.0)
    tau = np.linspace(0.0, 16.0 * DAY_CHIEF.period_s, 1601)
    t, one = np.array([DAY_T, DAY_T]), np.ones(2, bool)
    xq, _ = _active_at(Q_DRIFT)
    g = control_matrix(DAY_CHIEF, np.array([DAY_T]))[0]
    hold = np.array([0.0, 110.0, 0.0, 2.0, 0.0, 2.0]) - g @ DAY_U
    xs, us = np.vstack([xq, hold]), np.vstack([DAY_U, DAY_U])
    out = {m: truth_drift_hits(DAY_CHIEF, t, xs, us, one, koz, 1.5, tau, 300,
                               np.random.default_rng(11), burn_only=True, method=m)
           for m in ("tangent", "nonlinear")}
    (ht, dt), (hn, dn) = out["tangent"], out["nonlinear"]
    assert dn[0].min() < 1.25 and hn[1].sum() > 10   # close, and entering
    np.testing.assert_allclose(dt, dn, rtol=0, atol=1e-4)
    assert np.array_equal(ht, hn)


@pytest.mark.parametrize("ei_m", [5.0, -5.0])
def test_no_v_bar_state_reached_by_a_burn_is_safe_for_a_day(ei_m):
    """Why no ducking plan is passively safe for a day (docs/CONCEPTS.md, "What a day
    needs"): the farthest state of domain c (250 m along +V-bar, |de| = |di| = 5 m, the
    box's limits at scale 1) reached by any burn at or above the minimum impulse violates
    the separation row over 16 orbits, while it holds over 3; and the mean da, which the
    waypoint pins to 0, does not change along a free drift, so the last burn before a
    V-bar waypoint always leaves the deputy there."""
    from intentguide.astro.stm import stm_j2
    from intentguide.safety.covariance import MIN_IMPULSE_MPS

    z = np.array([0.0, 250.0, 0.0, ei_m, 0.0, ei_m])
    for mag in (MIN_IMPULSE_MPS, 1e-3, 1e-2):
        for axis in range(3):
            u = np.zeros(3)
            u[axis] = mag
            x = _after_burn(z, u)
            assert _values(x, u, 16.0, "separation").max() > 0.0
            assert _values(x, u, 3.0, "separation").max() <= 0.0
    phi = stm_j2(CHIEF, 0.0, np.array([900.0, 16.0 * CHIEF.period_s]))
    np.testing.assert_allclose(phi[:, 0, :], np.tile(np.eye(6)[0], (2, 1)), atol=1e-12)
