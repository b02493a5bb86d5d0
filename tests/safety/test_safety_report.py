"""The safety report: truth drift against an independent propagation, the linear model
against the truth within the documented tolerance, the Monte Carlo and its intervals, the
guarantee's words, the figure and the JSON."""

import json
from dataclasses import replace

import numpy as np
import pytest

from intentguide.astro.elements import KeplerElements
from intentguide.astro.truth import propagate_relative
from intentguide.metrics.trajectory import trajectory_of
from intentguide.safety.koz import KeepOutZone
from intentguide.safety.montecarlo import clopper_pearson, drift_hits
from intentguide.safety.report import (
    LINEAR_VS_TRUTH_M_PER_ORBIT,
    SAFETY_SCHEMA,
    guarantee_sentence,
    safety_report,
)
from intentguide.schemas import Scenario, default_scenario, dump
from intentguide.scp.certify import trajectory_safety, write_safety
from intentguide.scp.solver import SCPSolver, TransferProblem

CHIEF = KeplerElements.from_degrees(6738140.0, 5.581e-4, 51.64, 301.04, 26.18, 0.0)
X0 = [0, 150, 0, 2, 0, 2]
# an independent pairwise propagation (truth.propagate_relative, one chief-deputy pair
# each) and the report's batch agree to this [m]; measured 4e-7 m (1 orbit) and 1.1e-6 m
# (3 orbits): the mean -> osculating map of a pair vs of the whole batch
TRUTH_AGREEMENT_M = 1e-3


@pytest.fixture(scope="module")
def solved():
    p = TransferProblem(CHIEF, np.asarray(X0, float), 900.0, [25],
                        np.asarray([[0, 0, 0, 50, 0, 50]], float), 30.0, 1.0)
    res = SCPSolver(p).solve()
    assert res.status == "converged"
    return p, res


@pytest.fixture(scope="module")
def report(solved):
    p, res = solved
    return safety_report(CHIEF, p.t_s, res.x, res.u, KeepOutZone.sphere(30.0), 1.0, 1.0,
                         mc=300, seed=7)


def test_truth_drift_agrees_with_an_independent_propagation(solved, report):
    p, res = solved
    arcs = report.arcs
    tau = arcs.tau_s
    post = res.x[:-1] + np.einsum("jab,jb->ja", SCPSolver(p).grid.gamma[:-1], res.u)
    checked = 0
    for e, (j, kind) in enumerate(zip(arcs.nodes, arcs.kinds, strict=True)):
        if e % 4 and kind != "missed_burn":
            continue
        start = res.x[j] if kind != "after_burn" else post[j]
        chief_j = KeplerElements(*CHIEF.at(p.t_s[j]))
        ref = propagate_relative(chief_j, start, tau).rtn_m
        err = np.max(np.linalg.norm(arcs.truth_rtn_m[e] - ref, axis=1))
        assert err <= TRUTH_AGREEMENT_M, (j, kind, err)
        checked += 1
    assert checked >= 3
    assert arcs.source == "truth" and arcs.rtn_m is arcs.truth_rtn_m
    for row in report.entries:
        assert row["truth"]["linear_vs_truth_max_m"] <= LINEAR_VS_TRUTH_M_PER_ORBIT
        r = np.linalg.norm(arcs.truth_rtn_m[report.entries.index(row)], axis=1)
        assert row["truth"]["min_range_m"] == pytest.approx(r.min())


def test_report_content_and_words(report):
    doc = report.to_json()
    assert doc["schema"] == SAFETY_SCHEMA and report.chance_constraint_holds
    kinds = {r["kind"] for r in report.entries}
    assert kinds == {"after_burn", "final", "missed_burn"}
    assert report.n_burns == sum(r["kind"] == "after_burn" for r in report.entries)
    assert report.design_risk_per_drift == 1.35e-3
    assert report.q_sigma == pytest.approx(4.6625, abs=1e-4)
    assert report.design_risk_per_sample == pytest.approx(1.56e-6, rel=1e-2)
    mc = report.monte_carlo
    assert mc is not None and mc["draws_per_burn"] == 300 and mc["seed"] == 7
    assert report.guarantee.startswith(
        "no keep-out violation for 1 orbit of free drift after any burn, with probability at "
        "least 99.865 % for each drift under the stated navigation and execution errors "
        "(separating-plane model); Monte Carlo estimate in the nonlinear J2 truth p = ")
    json.dumps(doc, allow_nan=False)
    # the file's fields in their order, the arcs not among them
    assert list(doc)[:3] == ["schema", "keep_out", "drift_orbits"]
    assert list(doc)[-3:] == ["status", "chance_constraint_holds_missed", "guarantee"]
    assert "arcs" not in doc and "burn_plan" not in doc
    assert report.with_burn_plan({"n_burns": 1}).to_json()["burn_plan"] == {"n_burns": 1}


def test_guarantee_sentence():
    assert guarantee_sentence(3.0) == (
        "no keep-out violation for 3 orbits of free drift after any burn, with probability at "
        "least 99.865 % for each drift under the stated navigation and execution errors "
        "(separating-plane model); Monte Carlo not run")
    s = guarantee_sentence(1.0, 0.002, (0.001, 0.004), 2000)
    assert s.endswith("Monte Carlo estimate in the nonlinear J2 truth p = 2.00e-03 (95 % "
                      "interval [1.00e-03, 4.00e-03], 2000 draws per burn)")
    s = guarantee_sentence(16.0, model="paper", missed=True, mc_truth=False)
    assert "after any burn and if any burn is missed" in s and "(the paper's quadratic model)" \
        in s
    assert "linear model" not in s     # no Monte Carlo, nothing said of it
    assert "in the linear model p" in guarantee_sentence(1.0, 0.0, (0.0, 0.01), 300,
                                                         mc_truth=False)


def test_clopper_pearson_matches_scipy():
    from scipy.stats import binomtest  # heavy: here, not while every worker collects

    for k, n in ((0, 200), (3, 200), (200, 200), (17, 1000)):
        lo, hi = clopper_pearson(k, n)
        ref = binomtest(k, n).proportion_ci(confidence_level=0.95, method="exact")
        assert float(lo) == pytest.approx(ref.low, abs=1e-12)
        assert float(hi) == pytest.approx(ref.high, abs=1e-12)


def test_closed_forms_agree_with_scipys_special_functions():
    """The interval's closed forms at k = 0 and k = n and the normal tail that replace
    scipy.special in a plan agree with scipy's routines to 1e-15 relative."""
    from scipy.special import betaincinv, ndtr

    from intentguide.safety.covariance import Q_DRIFT, Q_SIGMA, normal_sf

    a = 0.025
    for n in (1, 2, 7, 200, 500, 2000, 10_000):
        lo0, hi0 = clopper_pearson(0, n)
        lon, hin = clopper_pearson(n, n)
        assert (float(lo0), float(hin)) == (0.0, 1.0)
        assert float(hi0) == pytest.approx(float(betaincinv(1.0, n, 1 - a)), rel=1e-15)
        assert float(lon) == pytest.approx(float(betaincinv(n, 1.0, a)), rel=1e-15)
    k = np.array([0, 1, 250, 499, 500])
    lo, hi = clopper_pearson(k, 500)
    assert lo.shape == hi.shape == (5,) and np.all(lo < hi)
    for q in (0.0, 1.0, Q_SIGMA, Q_DRIFT, 6.0, -2.0):
        assert normal_sf(q) == pytest.approx(float(ndtr(-q)), rel=1e-14)


def test_monte_carlo_finds_an_unsafe_drift_and_is_seeded():
    """A state on a 31 m E/I orbit around a 30 m sphere: 3-sigma unsafe, so draws enter;
    a 200 m orbit: none do. The same seed gives the same draws."""
    koz = KeepOutZone.sphere(30.0)
    x = np.array([[0, 0, 0, 31.0, 0, 31.0], [0, 0, 0, 200.0, 0, 200.0]])
    t = np.array([0.0, 900.0])
    tau = np.linspace(0, CHIEF.period_s, 101)
    args = (CHIEF, t, x, np.zeros((2, 3)), np.array([True, True]), koz, 2.0, tau, 400)
    a = drift_hits(*args, np.random.default_rng(3))
    b = drift_hits(*args, np.random.default_rng(3))
    np.testing.assert_array_equal(a, b)
    assert a[0].mean() > 0.05 and a[1].mean() == 0.0


def test_trajectory_level_report_writes_json_and_figure(solved, tmp_path):
    p, res = solved
    sc = Scenario.model_validate({**dump(default_scenario()), "x0_roe_m": X0,
                                  "mission": None, "intent": None})
    traj = trajectory_of(sc, p.t_s, res.x, res.u, res.status)
    rep = trajectory_safety(traj, mc=50, seed=1)
    paths = write_safety(rep, tmp_path)
    assert [q.name for q in paths] == ["safety.json", "safety.png"]
    back = json.loads((tmp_path / "safety.json").read_text())
    assert back == json.loads(json.dumps(rep.to_json()))
    assert back["schema"] == SAFETY_SCHEMA and list(back)[-1] == "burn_plan"
    assert paths[1].stat().st_size > 10_000
    bad = replace(traj, status="infeasible")
    assert trajectory_safety(bad, mc=0).guarantee.startswith("no passive-safety guarantee")
