"""Start states from navigation: x0's domain within the x0 tolerance,
waypoints exact, the real cause when no sequence fits (dt_s / chief period against the
N_max cap), the keep-out refusal of an unsafe x0, and perturbed states planned end to end
with the SCP starting from the exact x0."""

from __future__ import annotations

import math

import numpy as np
import pytest

from intentguide.errors import InputError
from intentguide.pipeline import (
    SCPStageSolver,
    make_reasoner,
    make_waypointer,
    prepare,
    run_pipeline,
)
from intentguide.safety.koz import KeepOutZone
from intentguide.safety.start import start_clearance
from intentguide.scenario import heuristic_plan
from intentguide.scenario.admissibility import (
    check_plan,
    check_waypoints_alone,
    start_sequences,
    x0_domain,
)
from intentguide.scenario.context import chief_elements
from intentguide.scenario.describe import describe_scenario
from intentguide.scenario.domains import (
    DOMAIN_BOXES,
    DOMAIN_TOL_M,
    X0_TOL_M,
    distance_to_domain,
    sample_in_domain,
)
from intentguide.scenario.missions import PHASE_WINDOWS_ORBITS, admissible_sequences
from intentguide.scenario.sampling import sample_scenario
from intentguide.schemas import Plan, Waypoints, default_scenario
from intentguide.scp.api import solve
from intentguide.vocab import DOMAINS, METRICS, STATUSES

GEO_A_M = 42_164_000.0
START_DOMAINS = ("b", "c", "d", "e")  # domain a starts no sequence of Table 3


def _with(sc, **upd):
    return sc.model_copy(update=upd)


def _x0(sc, x):
    return _with(sc, x0_roe_m=[float(v) for v in x])


def _unit(rng):
    u = rng.normal(size=6)
    return u / np.linalg.norm(u)


# --- the x0 tolerance rule ---------------------------------------------------------------
def test_default_tolerance_is_a_few_metres():
    assert 5.0 <= X0_TOL_M < 25 * math.sqrt(2) / 2  # start domain unique
    assert DOMAIN_TOL_M == 1e-6                      # waypoints stay exact


@pytest.mark.parametrize("name", START_DOMAINS)
def test_x0_within_tolerance_belongs_to_its_domain(name):
    rng = np.random.default_rng([12, DOMAINS.index(name)])
    sc = default_scenario()
    for _ in range(20):
        x = sample_in_domain(rng, name)
        # a direction with every component, scaled to 0.9 tol from the nearest point
        y = x + 0.9 * X0_TOL_M * _unit(rng)
        d = float(distance_to_domain(y, name))
        assert d <= 0.9 * X0_TOL_M + 1e-9
        assert x0_domain(_x0(sc, y)) == name


def test_farther_state_names_nearest_distance_tolerance():
    sc = default_scenario()
    x = np.array(sc.x0_roe_m, float)
    x[0] += 6.0
    x[2] -= 6.0
    x[4] += 6.0   # 10.39 m from b: da, dex, dix count against zero
    with pytest.raises(InputError) as e:
        x0_domain(_x0(sc, x))
    assert e.value.field == "scenario.x0_roe_m"
    assert "nearest: 'b' at 10.4 m" in e.value.expected
    assert f"tolerance {X0_TOL_M:g} m" in e.value.expected
    # the tolerance is configurable
    assert x0_domain(_x0(sc, x), tol_m=11.0) == "b"
    # plan and the heuristic stage refuse with the same line
    with pytest.raises(InputError, match="nearest: 'b' at 10.4 m"):
        heuristic_plan(_x0(sc, x), np.random.default_rng(0))


def test_distance_counts_box_and_zero_components():
    """0.4 m past the dlambda bound and 0.3 m of da: distance 0.5 m, accepted."""
    sc = default_scenario()
    y = [0.3, 250.4, 0.0, 50.0, 0.0, 50.0]
    assert float(distance_to_domain(np.array(y), "b")) == pytest.approx(0.5)
    assert x0_domain(_x0(sc, y)) == "b"


def test_waypoints_stay_exact():
    sc = default_scenario()
    wps = Waypoints.model_validate({"schema": "intentguide.waypoints/1", "dt_s": sc.dt_s,
                                    "waypoints": [{"behavior": "drift_minus_v", "domain": "a",
                                                   "roe_m": [0.01, 0, 0, 50, 0, 50],
                                                   "steps": 20}]})
    with pytest.raises(InputError, match=r"waypoints\[0\]\.roe_m"):
        check_waypoints_alone(sc, wps)


def test_anti_parallel_branch_is_a_start_state():
    sc = _x0(default_scenario(), [0.2, 180.0, -0.3, -50.0, 0.1, -49.6])
    start, specs = start_sequences(sc)
    assert start == "b" and specs
    plan = heuristic_plan(sc, np.random.default_rng(1))
    check_plan(sc, plan)


def test_domain_a_names_the_start_domains():
    sc = _x0(default_scenario(), [0.0, 0.0, 0.0, 50.0, 0.0, 50.0])
    with pytest.raises(InputError, match="where no sequence of mission 'circumnavigation' "
                                         "starts .*b, c, d, e"):
        start_sequences(sc)


# --- errors naming the real cause: dt_s / chief period against N_max ----------------------
def _cap_message(sc) -> str:
    with pytest.raises(InputError) as e:
        start_sequences(sc)
    assert e.value.field == "scenario.dt_s"
    msg = e.value.expected
    assert "N_max = 100" in msg and "chief period T" in msg
    assert "where no" not in msg
    return msg


def test_dt_60_names_dt_and_cap():
    sc = _with(default_scenario(), dt_s=60.0)
    msg = _cap_message(sc)
    assert msg.startswith("60 s is too short")
    # the shortest circumnavigation is 2 + 3 + 2 orbits; T / 60 s steps each, rounded up
    T = chief_elements(sc.chief).period_s
    n = sum(math.ceil(o * T / 60.0) for o in (2, 3, 2))
    assert f"lasts 7 orbits = {n} steps" in msg
    assert f"dt_s >= {7 * T / 100:.0f} s" in msg
    # every entry point gives the same cause
    for call in (lambda: heuristic_plan(sc, np.random.default_rng(0)),
                 lambda: check_plan(sc, Plan.model_validate(
                     {"schema": "intentguide.plan/1", "reasoning": "r", "tf_s": 60.0 * 50,
                      "b_seq": ["drift_minus_v", "station_keeping", "drift_plus_v"],
                      "source": "operator"}))):
        with pytest.raises(InputError, match="N_max = 100"):
            call()


def test_geo_chief_names_period_and_cap():
    sc = default_scenario()
    sc = _with(sc, chief=sc.chief.model_copy(update={"a_m": GEO_A_M, "e": 1e-4}),
               mission="flyby")
    msg = _cap_message(sc)
    T = chief_elements(sc.chief).period_s
    assert f"T = {T:.0f} s" in msg and "mission 'flyby'" in msg


def test_long_dt_that_fits_is_accepted():
    """dt_s = 2000 s: 7 orbits = 20 steps, admissible."""
    start, specs = start_sequences(_with(default_scenario(), dt_s=2000.0))
    assert start == "b" and specs


# --- keep-out refusal ------------------------------------------------------------------------
def test_clearance_matches_the_closed_form():
    """x0 = (0, dl, 0, v, 0, v): |p|^2 = v^2 + (dl - 2 v cos u)^2 (D'Amico 2010), closest
    sqrt(v^2 + (dl - 2v)^2) for dl >= 2v; the J2 drift over one orbit moves it < 1 %."""
    sc = default_scenario()
    chief = chief_elements(sc.chief)
    for dl, v in ((100.0, 40.0), (180.0, 50.0), (100.0, 30.0)):
        c = start_clearance(chief, np.array([0, dl, 0, v, 0, v], float),
                            KeepOutZone.sphere(1.0))
        assert c.range_m == pytest.approx(math.hypot(v, dl - 2 * v), rel=1e-2)
        assert c.ratio == pytest.approx(c.range_m)


def _wps(sc):
    plan = heuristic_plan(sc, np.random.default_rng(0))
    return plan, make_waypointer("heuristic").waypoints(sc, plan)


def test_unsafe_drift_refused_by_plan_and_solve():
    # A start in Table 1 clears every r_koz (the domains grow above 40 m, `domains`), so the
    # larger keep-out zone is an ellipsoid (which does not scale the domains)
    safe = _x0(default_scenario(), [0.0, 100.0, 0.0, 40.0, 0.0, 40.0])  # closest 44.7 m
    plan, wps = _wps(safe)
    unsafe = _with(safe, koz_semi_axes_rtn_m=[50.0, 50.0, 50.0])
    for call in (lambda: solve(unsafe, wps, plan),
                 lambda: prepare(unsafe, list(METRICS), make_reasoner("heuristic"),
                                 make_waypointer("heuristic")),
                 lambda: run_pipeline(unsafe, list(METRICS), make_reasoner("heuristic"),
                                      make_waypointer("heuristic"), SCPStageSolver(),
                                      verify=False)):
        with pytest.raises(InputError) as e:
            call()
        assert e.value.field == "scenario.x0_roe_m"
        assert "keep-out" in e.value.expected and "44.7 m" in e.value.expected
        assert "\n" not in str(e.value)
    assert solve(_with(safe, koz_semi_axes_rtn_m=[44.0, 44.0, 44.0]), wps, plan
                 ).status in STATUSES


def test_unsafe_initial_range_and_ellipsoid():
    sc = _x0(default_scenario(), [0.0, 0.0, 0.0, 10.0, 0.0, 10.0])  # range 10 m at t = 0
    wps = Waypoints.model_validate({"schema": "intentguide.waypoints/1", "dt_s": sc.dt_s,
                                    "waypoints": [{"behavior": "station_keeping",
                                                   "domain": "a",
                                                   "roe_m": [0, 0, 0, 50, 0, 50],
                                                   "steps": 20}]})
    with pytest.raises(InputError, match="r_koz_m = 30 m"):
        solve(sc, wps)
    # the ellipsoid replaces the sphere: the drift clears r = 30 m, not R/T/N 40/60/50 m
    sc = _with(_x0(sc, [0.0, 100.0, 0.0, 40.0, 0.0, 40.0]),
               koz_semi_axes_rtn_m=[40.0, 60.0, 50.0])
    with pytest.raises(InputError, match=r"r_koz_m = 30 m \(the scenario's keep-out "
                                         r"ellipsoid"):
        prepare(sc, list(METRICS), make_reasoner("heuristic"), make_waypointer("heuristic"))


# --- perturbed states end to end --------------------------------------------------------
STAGES = {"learned": ("neural", "neural"), "heuristic": ("heuristic", "heuristic")}


def _plan_perturbed(i: int, stage: str, seed: int = 12):
    sc = sample_scenario(seed, i)
    rng = np.random.default_rng([seed, i, 1])
    sc = _x0(sc, np.asarray(sc.x0_roe_m) + rng.normal(0.0, 1.0, 6))
    r, w = STAGES[stage]
    res = run_pipeline(sc, list(sc.intent), make_reasoner(r), make_waypointer(w),
                       SCPStageSolver(), verify=False)
    assert res.status in STATUSES
    # the SCP starts from the exact x0, not from its domain's nearest point
    assert res.trajectory.roe_m[0].tolist() == sc.x0_roe_m
    assert res.trajectory.scenario.x0_roe_m == sc.x0_roe_m
    return res


@pytest.mark.parametrize("stage", STAGES)
@pytest.mark.parametrize("i", range(2))
def test_perturbed_states_plan_end_to_end(i, stage):
    _plan_perturbed(i, stage)


@pytest.mark.slow
@pytest.mark.parametrize("stage", STAGES)
@pytest.mark.parametrize("i", range(2, 30))
def test_perturbed_states_plan_end_to_end_more(i, stage):
    _plan_perturbed(i, stage)


@pytest.mark.parametrize("name", START_DOMAINS)
def test_each_start_domain_perturbed_plans(name):
    """A state sampled in each start domain (either E/I sign) plus N(0, 1 m) on all six
    components plans with the heuristic stages (the learned ones: above and slow)."""
    rng = np.random.default_rng([12, 7, DOMAINS.index(name)])
    sc = default_scenario()
    missions = [m for m in ("circumnavigation", "flyby", "ducking")
                if admissible_sequences(m, name, period_s=chief_elements(sc.chief).period_s,
                                        dt_s=sc.dt_s)]
    sc = _with(_x0(sc, sample_in_domain(rng, name) + rng.normal(0.0, 1.0, 6)),
               mission=missions[0])
    res = run_pipeline(sc, list(METRICS), make_reasoner("heuristic", 3),
                       make_waypointer("heuristic", 3), SCPStageSolver(), verify=False)
    assert res.status in STATUSES
    assert res.trajectory.roe_m[0].tolist() == sc.x0_roe_m
    assert res.plan.b_seq and res.decision is not None


# --- describe ------------------------------------------------------------------------
def test_describe_recomputes_windows_and_bounds():
    sc = _x0(default_scenario(), [0.4, 180.0, 0.3, -50.0, -0.2, -50.5])
    rec = describe_scenario(sc)
    assert rec["x0"]["domain"] == "b" and rec["x0"]["tol_m"] == X0_TOL_M
    assert rec["x0"]["distance_m"] == pytest.approx(math.sqrt(0.4**2 + 0.3**2 + 0.2**2
                                                              + 2 * 0.25**2))
    for d in rec["domains"]:
        box = DOMAIN_BOXES[d["name"]]
        assert tuple(d["dlambda_m"]) == box.dlambda_m
    T, dt = chief_elements(sc.chief).period_s, sc.dt_s
    assert len(rec["sequences"]) == 4
    for s in rec["sequences"]:
        phases = PHASE_WINDOWS_ORBITS[s["mission"]]
        lo = sum(math.ceil(p[0] * T / dt) for p in phases)
        hi = min(100, sum(math.floor(p[1] * T / dt) for p in phases))
        assert (s["tf_min_s"], s["tf_max_s"]) == (lo * dt, hi * dt)
    far = describe_scenario(_x0(sc, [0, 180, 0, 50, 0, 70]))
    assert far["x0"]["domain"] is None and far["sequences"] == []
    assert "nearest: 'b' at 14.1 m" in far["no_sequence"]
