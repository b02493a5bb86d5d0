"""Passive safety at the solver: the horizon changes what is enforced, the keep-out ellipsoid is
enforced and checked, and the dense guarantee (c <= 0 on the verification grid and on a
grid 4x finer, no tolerance) holds on converged solutions."""

import numpy as np
import pytest

from intentguide.astro.elements import KeplerElements
from intentguide.metrics.trajectory import trajectory_of
from intentguide.safety.koz import KeepOutZone
from intentguide.safety.passive import DriftGrid
from intentguide.scenario.heuristics import heuristic_plan, heuristic_waypoints
from intentguide.scenario.sampling import sample_scenario
from intentguide.schemas import Scenario, default_scenario, dump
from intentguide.scp.api import transfer_problem
from intentguide.scp.certify import trajectory_safety
from intentguide.scp.solver import SCPSettings, SCPSolver, TransferProblem
from intentguide.scp.verify import verify

CHIEF = KeplerElements.from_degrees(6738140.0, 5.581e-4, 51.64, 301.04, 26.18, 0.0)
SEED = 20261213
VERIFY_GRID = 2000       # samples per orbit of the independent dense check (4x verify's)


def prob(x0, nodes, wps, r_koz=30.0, beta=1.0, **kw):
    return TransferProblem(CHIEF, np.asarray(x0, float), 900.0, nodes, np.asarray(wps, float),
                           r_koz, beta, **kw)


def scenario(x0, **kw):
    return Scenario.model_validate({**dump(default_scenario()), "x0_roe_m": list(x0),
                                    "mission": None, "intent": None, **kw})


# da = 3 m drifts the final relative orbit 28 m per orbit toward the chief (dlambda' =
# -1.5 n da): 72 m away after 1 orbit, ~15 m after 3 (inside r_koz = 30 m)
DRIFTING = dict(x0=[0, 150, 0, 10, 0, 10], nodes=[25], wps=[[3.0, 100, 0, 10, 0, 10]])


def test_horizon_changes_what_is_enforced():
    one = SCPSolver(prob(**DRIFTING)).solve()
    assert one.status == "converged"
    three = SCPSolver(prob(**DRIFTING, drift_orbits=3.0)).solve()
    assert three.status == "infeasible"
    assert "within 3 orbit(s)" in three.diagnosis and "waypoint 1 (final)" in three.diagnosis
    # the 1-orbit plan, checked over 3 orbits in the nonlinear truth, does enter the zone
    sc = scenario(DRIFTING["x0"])
    p = prob(**DRIFTING)
    traj = trajectory_of(sc, p.t_s, one.x, one.u, one.status, with_metrics=False)
    rep3 = trajectory_safety(traj, mc=0, drift_orbits=3.0)
    assert rep3.worst_after_burn["min_range_m"] < 30.0
    assert not rep3.chance_constraint_holds and rep3.guarantee.startswith("NOT")
    rep1 = trajectory_safety(traj, mc=0)
    assert rep1.chance_constraint_holds and rep1.worst_after_burn["min_range_m"] > 30.0


def _heuristic_case(i, **over):
    sc = sample_scenario(SEED, i)
    if over:
        sc = Scenario.model_validate({**dump(sc), **over})
    rng = np.random.default_rng([SEED, i, 1])
    pl = heuristic_plan(sc, rng)
    return sc, pl, heuristic_waypoints(sc, pl, rng)


def test_three_orbit_plan_is_safe_for_three_orbits_in_truth():
    x0, wps = [0, 150, 0, 50, 0, 50], [[0, 0, 0, 60, 0, 60]]
    sc = scenario(x0, drift_orbits=3.0)
    p = prob(x0, [25], wps, drift_orbits=3.0)
    res = SCPSolver(p).solve()
    assert res.status == "converged" and res.drift_orbits == 3.0
    traj = trajectory_of(sc, p.t_s, res.x, res.u, res.status)
    rep = verify(traj, truth=True)
    assert rep.passed, rep.lines()
    assert any("over 3 orbit(s)" in c.name for c in rep.checks)
    truth = next(c for c in rep.checks if c.name.startswith("truth drift arcs"))
    assert "arcs of 3 orbit(s)" in truth.detail and truth.value >= 0.0


def test_keep_out_ellipsoid_is_enforced_and_checked():
    # V-bar approach to a 50 m E/I orbit; an ellipsoid long in T (along-track)
    base = dict(x0=[0, 150, 0, 2, 0, 2], nodes=[25], wps=[[0, 0, 0, 50, 0, 50]])
    axes = (35.0, 110.0, 35.0)
    sph = SCPSolver(prob(**base)).solve()
    ell = SCPSolver(prob(**base, koz_semi_axes_rtn_m=axes)).solve()
    assert sph.status == ell.status == "converged"
    assert ell.fuel_mps > sph.fuel_mps
    p = prob(**base)
    sc_ell = scenario(base["x0"], koz_semi_axes_rtn_m=list(axes))
    ok = verify(trajectory_of(sc_ell, p.t_s, ell.x, ell.u, ell.status))
    assert ok.passed, ok.lines()
    # the sphere's solution violates the ellipsoid: verify (with the ellipsoid) rejects it
    bad = verify(trajectory_of(sc_ell, p.t_s, sph.x, sph.u, sph.status),
                            truth=False)
    fine = next(c for c in bad.checks if c.name.startswith("passive safety"))
    assert not fine.passed and "ellipsoid" in fine.detail
    # the ellipsoid's distance ratio, recomputed from RTN positions
    g = DriftGrid.build(CHIEF, p.t_s, KeepOutZone(axes), 1.0)
    f = g.evaluate(ell.x, ell.u)["f"]
    post = ell.x[3] + g.gamma[3] @ ell.u[3]
    from intentguide.astro.stm import rtn_map, stm_j2
    y = np.einsum("iab,b->ia", stm_j2(CHIEF, p.t_s[3], p.t_s[3] + g.tau_s), post)
    pos = np.einsum("iab,ib->ia", rtn_map(CHIEF, p.t_s[3] + g.tau_s)[:, :3], y)
    np.testing.assert_allclose(f[3], np.sum((pos / np.array(axes)) ** 2, axis=1), rtol=1e-10)


def _dense_check(cases):
    n_conv = 0
    for i in cases:
        sc, _pl, wp = _heuristic_case(i)
        p = transfer_problem(sc, wp)
        res = SCPSolver(p).solve()
        if res.status != "converged":
            continue
        n_conv += 1
        g = DriftGrid.build(p.chief, p.t_s, p.koz, p.beta, p.drift_orbits, VERIFY_GRID,
                            dense=True, model=res.safety_model)
        c = g.evaluate(res.x, res.u)["c"].max()
        assert c <= 0.0, (i, c)
        assert res.dense_max_c <= 0.0
    return n_conv


def test_dense_guarantee_on_ten_cases():
    """The default suite's ten cases (8 converge); 320 more in the slow test."""
    assert _dense_check(range(10)) >= 8


@pytest.mark.slow
def test_dense_guarantee_on_three_hundred_cases():
    assert _dense_check(range(10, 340)) >= 257


def test_without_the_dense_pass_some_solutions_violate_between_samples():
    """The reason for the pass: the optimizer's 50 samples per orbit miss close approaches
    between them (5 of 47 had c > 0 at 2000 samples)."""
    worst = -np.inf
    for i in range(6, 12):
        sc, _pl, wp = _heuristic_case(i)
        p = transfer_problem(sc, wp)
        res = SCPSolver(p, SCPSettings(dense_check=False)).solve()
        if res.status == "converged":
            g = DriftGrid.build(p.chief, p.t_s, p.koz, p.beta, 1.0, VERIFY_GRID, dense=True,
                                model=res.safety_model)
            worst = max(worst, g.evaluate(res.x, res.u)["c"].max())
    assert worst > 0.0


@pytest.mark.parametrize("field,value", [("drift_orbits", 0.0), ("drift_orbits", 32.5),
                                         ("koz_semi_axes_rtn_m", [30.0, -1.0, 30.0]),
                                         ("koz_semi_axes_rtn_m", [30.0, 30.0])])
def test_scenario_safety_fields_are_validated(field, value):
    from intentguide.errors import InputError
    from intentguide.schemas import parse_model
    with pytest.raises(InputError, match=field):
        parse_model({**dump(default_scenario()), field: value}, Scenario, "scenario")


def test_schema_bound_is_the_grid_bound():
    from intentguide.safety.passive import DRIFT_ORBITS_MAX
    les = [m.le for m in Scenario.model_fields["drift_orbits"].metadata if hasattr(m, "le")]
    assert les == [DRIFT_ORBITS_MAX]
