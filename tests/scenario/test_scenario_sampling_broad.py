"""The broadened scenario distribution (waypointer training): its draws stay in the stated
ranges, cover them, depend only on (seed, index), derive dt from the chief period with the
paper's steps per orbit, and always give a start clear of the keep-out zone."""

from __future__ import annotations

import math

import numpy as np
import pytest

from intentguide.astro.constants import R_E_M
from intentguide.astro.elements import KeplerElements
from intentguide.errors import InputError
from intentguide.safety.start import check_start_clear
from intentguide.scenario import sampling as sp
from intentguide.scenario.admissibility import check_plan
from intentguide.scenario.domains import domain_of, domain_scale
from intentguide.scenario.heuristics import heuristic_plan
from intentguide.scenario.inputs import STEPS_PER_ORBIT

N = 300


@pytest.fixture(scope="module")
def cases():
    return [sp.sample_case(7, i, distribution="broad") for i in range(N)]


def test_ranges_and_coverage(cases):
    alt = np.array([(s.chief.a_m - R_E_M) / 1e3 for s, _ in cases])
    inc = np.array([s.chief.i_deg for s, _ in cases])
    ecc = np.array([s.chief.e for s, _ in cases])
    rk = np.array([s.r_koz_m for s, _ in cases])
    beta = np.array([s.beta for s, _ in cases])
    for v, (lo, hi) in ((alt, sp.BROAD_ALTITUDE_KM), (inc, sp.BROAD_INCLINATION_DEG),
                        (ecc, sp.BROAD_ECCENTRICITY), (rk, sp.BROAD_R_KOZ_M),
                        (beta, sp.BROAD_BETA)):
        assert lo <= v.min() and v.max() <= hi
        # each quarter of the range is populated (a constant or a narrow draw fails)
        q = np.histogram(v, bins=4, range=(lo, hi))[0]
        assert q.min() >= N / 16, q
    assert {s.mission for s, _ in cases} == {"circumnavigation", "flyby", "ducking"}
    assert len({tuple(s.intent) for s, _ in cases}) > 12


def test_dt_from_period_and_plans_admissible(cases):
    for s, spec in cases[:60]:
        kep = KeplerElements.from_degrees(**s.chief.model_dump())
        assert math.isclose(kep.period_s / s.dt_s, STEPS_PER_ORBIT, rel_tol=1e-12)
        assert domain_of(np.asarray(s.x0_roe_m), scale=domain_scale(s.r_koz_m))[0] == spec.start
        check_plan(s, heuristic_plan(s, np.random.default_rng(0)))


def test_starts_are_clear(cases):
    for s, _ in cases:
        check_start_clear(s, KeplerElements.from_degrees(**s.chief.model_dump()))
    # the rejection matters: large keep-out zones are drawn, and kept only with a clear x0
    assert max(s.r_koz_m for s, _ in cases) > 90.0


def test_depends_only_on_seed_and_index():
    a = sp.sample_scenario(7, 5, distribution="broad")
    b = sp.sample_scenario(7, 5, distribution="broad")
    assert a == b
    assert sp.sample_scenario(7, 6, distribution="broad") != a
    assert sp.sample_scenario(8, 5, distribution="broad") != a
    # the paper's distribution is untouched by the option
    assert sp.sample_scenario(7, 5) == sp.sample_scenario(7, 5, distribution="paper")
    assert sp.sample_scenario(7, 5).chief.a_m == 6738140.0


def test_mission_forced_and_unknown_distribution():
    for i in range(10):
        assert sp.sample_scenario(2, i, "ducking", distribution="broad").mission == "ducking"
    with pytest.raises(InputError, match="distribution"):
        sp.sample_scenario(2, 0, distribution="wide")


def test_start_rule_is_plans():
    from intentguide.safety import start

    assert sp.START_CHECK_ORBITS == start.START_DRIFT_ORBITS
    assert sp.START_CHECK_SAMPLES_PER_ORBIT == start.START_SAMPLES_PER_ORBIT
