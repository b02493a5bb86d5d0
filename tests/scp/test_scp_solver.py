"""SCP solver: the convex limit, an active safety case verified independently, failure
statuses, determinism, and the two conic back-ends agreeing."""

import numpy as np
import pytest

from intentguide.astro.elements import KeplerElements
from intentguide.astro.stm import control_matrix, stm_j2
from intentguide.metrics.trajectory import solution_trajectory, trajectory_of
from intentguide.schemas import Scenario, Waypoints, default_scenario, dump
from intentguide.scp.api import solve
from intentguide.scp.solver import SCPSettings, SCPSolver, TransferProblem
from intentguide.scp.verify import verify

CHIEF = KeplerElements.from_degrees(6738140.0, 5.581e-4, 51.64, 301.04, 26.18, 0.0)
PAPER = SCPSettings(safety_model="paper")  # cases whose geometry binds the paper's row


def prob(x0, nodes, wps, r_koz=30.0, beta=1.0):
    return TransferProblem(CHIEF, np.asarray(x0, float), 900.0, nodes, np.asarray(wps, float),
                           r_koz, beta)


def plain_convex_fuel(p: TransferProblem) -> tuple[float, np.ndarray]:
    """Independent reference: min sum ||u|| s.t. dynamics and waypoints, written directly."""
    import cvxpy as cp  # about 1 s to import: here, not while every worker collects

    N = p.N
    t = p.t_s
    Phi = stm_j2(p.chief, t[:-1], t[1:])
    Gam = control_matrix(p.chief, t[:-1])
    X = cp.Variable((N + 1, 6))
    U = cp.Variable((N, 3))
    cons = [X[0] == p.x0_m]
    cons += [X[j + 1] == Phi[j] @ (X[j] + Gam[j] @ U[j]) for j in range(N)]
    cons += [X[j] == w for j, w in zip(p.wp_nodes, p.wp_states_m, strict=True)]
    pr = cp.Problem(cp.Minimize(cp.sum(cp.norm(U, 2, axis=1))), cons)
    pr.solve(solver=cp.CLARABEL)
    return pr.value, U.value


def test_inactive_safety_equals_plain_convex_solution():
    p = prob([0, 200, 0, 50, 0, 50], [20], [[0, 150, 0, 50, 0, 50]])
    res = SCPSolver(p).solve()
    assert res.status == "converged" and res.warm_start_safe and res.iterations == 0
    ref, u_ref = plain_convex_fuel(p)
    assert res.fuel_mps == pytest.approx(ref, rel=1e-6)
    np.testing.assert_allclose(res.u, u_ref, atol=1e-6)  # conic tolerance, m/s


def test_unsafe_convex_solution_is_made_passively_safe_and_verified():
    # approach from the +V-bar axis (c) to the central orbit (a): the minimum-fuel transfer
    # without the constraint cuts through the keep-out zone
    p = prob([0, 150, 0, 2, 0, 2], [25], [[0, 0, 0, 50, 0, 50]])
    s = SCPSolver(p, PAPER)
    res = s.solve()
    assert res.history[0].max_violation > 0.05          # the warm start violates
    assert res.status == "converged" and res.max_violation <= 1e-6
    plain, _ = plain_convex_fuel(p)
    assert res.fuel_mps > plain                         # safety costs fuel
    sc = Scenario.model_validate({**dump(default_scenario()), "x0_roe_m": [0, 150, 0, 2, 0, 2],
                                  "mission": None, "intent": None})
    traj = trajectory_of(sc, p.t_s, res.x, res.u, res.status)
    rep = verify(traj, mc=500, seed=1)
    assert rep.passed, rep.lines()


def test_pinned_waypoint_inside_koz_is_infeasible_status_not_exception():
    # E/I separation 20 m < r_koz = 30 m: the waypoint's own relative orbit enters the KOZ
    res = SCPSolver(prob([0, 150, 0, 2, 0, 2], [25], [[0, 0, 0, 20, 0, 20]])).solve()
    assert res.status == "infeasible"
    assert "structurally infeasible" in res.diagnosis and "waypoint 1" in res.diagnosis


def test_a_start_whose_own_drift_enters_cannot_be_missed_burn_safe():
    """With missed-burn rows, node 0's is the drift from x_0 itself (data): a start 150 m
    ahead on V-bar with da = 6 m (57 m per orbit toward the chief) enters the zone within 3
    orbits, so no plan can be safe if its first burn is missed (the solver's own row of
    that drift is violated). The solve ends before any conic solve, naming the start;
    without missed-burn rows the first burn can still fix it (no certificate), nor is there
    one for a start on a safe E/I orbit."""
    p = prob([6.0, 150, 0, 2, 0, 2], [25], [[0, 200, 0, 50, 0, 50]])
    p.drift_orbits = 3.0
    s = SCPSolver(p, SCPSettings(missed_burn_safe=True, waypoint_regions="none"))
    x = np.vstack([p.x0_m] * (p.N + 1))
    c0 = s._optimizer_phase().missed.evaluate(x, np.zeros((p.N, 3)))["c"][0].max()
    assert c0 > 0.0
    res = s.solve()
    assert res.status == "infeasible" and res.conic_solves == 0 and res.iterations == 0
    assert "start state with its first burn missed" in res.diagnosis
    assert SCPSolver(p, SCPSettings(waypoint_regions="none")).start_certificate() == ""
    safe = prob([0, 150, 0, 50, 0, 50], [25], [[0, 200, 0, 50, 0, 50]])
    safe.drift_orbits = 3.0
    assert SCPSolver(safe, SCPSettings(missed_burn_safe=True)).start_certificate() == ""


def test_three_sigma_margin_failure_is_diagnosed():
    # 31 m separation clears r_koz = 30 m deterministically but not with the 3-sigma margin
    s = SCPSolver(prob([0, 150, 0, 2, 0, 2], [25], [[0, 0, 0, 31, 0, 31]]), PAPER)
    res = s.solve()
    assert res.status == "infeasible" and res.iterations == 0   # proven before any solve
    assert "smallest covariance any impulse allows" in res.diagnosis
    assert "node 24" in res.diagnosis


@pytest.mark.parametrize("model,ei", [("paper", 31.0), ("separation", 30.1)])
def test_pinned_certificate_is_sound_no_impulse_lowers_the_constraint(model, ei):
    """The certificate's claim, checked by brute force: with the post-impulse state z of
    node j pinned, no impulse u_j (x_j = z - Gamma u_j) gives a smaller c_j than u_j = 0."""
    s = SCPSolver(prob([0, 150, 0, 2, 0, 2], [25], [[0, 0, 0, ei, 0, ei]]),
                  SCPSettings(safety_model=model))
    p, j = s.prob, 24
    z = np.linalg.solve(s.phi[j], p.wp_states_m[0])
    rng = np.random.default_rng(0)
    us = np.vstack([np.zeros(3), rng.normal(0, 0.05, (200, 3)), rng.normal(0, 1e-3, (50, 3))])
    cs = []
    for uj in us:
        x = np.zeros((p.N + 1, 6))
        u = np.zeros((p.N, 3))
        u[j] = uj
        x[j] = z - s.grid.gamma[j] @ uj
        cs.append(s.grid.evaluate(x, u)["c"][j].max())
    assert cs[0] > 0 and min(cs) >= cs[0] - 1e-12


def test_iteration_cap_is_a_status():
    p = prob([0, 150, 0, 2, 0, 2], [25], [[0, 0, 0, 50, 0, 50]])
    res = SCPSolver(p, SCPSettings(max_iterations=1, safety_model="paper")).solve()
    assert res.status == "max_iterations" and res.iterations == 1


def test_same_input_same_output():
    p = prob([0, -180, 0, 45, 0, 45], [20, 45], [[0, 0, 0, 40, 0, 40], [0, 2, 0, 60, 0, 60]])
    a, b = SCPSolver(p).solve(), SCPSolver(p).solve()
    assert a.status == b.status and a.iterations == b.iterations
    np.testing.assert_array_equal(a.u, b.u)
    np.testing.assert_array_equal(a.x, b.x)


@pytest.mark.parametrize("backend", ["cvxpy-dpp", "cvxpy-rebuild"])
def test_cvxpy_backends_agree_with_direct_formulation(backend):
    p = prob([0, 150, 0, 2, 0, 2], [25], [[0, 0, 0, 50, 0, 50]])
    a = SCPSolver(p).solve()
    b = SCPSolver(p, SCPSettings(backend=backend)).solve()
    assert a.status == b.status == "converged"
    assert b.fuel_mps == pytest.approx(a.fuel_mps, rel=1e-3)


def test_api_solve_writes_status_and_metrics():
    sc = default_scenario()
    wp = Waypoints.model_validate({"dt_s": 900.0, "waypoints": [
        {"behavior": "drift_minus_v", "domain": "a", "roe_m": [0, 0, 0, 50, 0, 50], "steps": 20},
        {"behavior": "station_keeping", "domain": "a", "roe_m": [0, 1, 0, 50, 0, 50],
         "steps": 20},
        {"behavior": "drift_plus_v", "domain": "b", "roe_m": [0, 180, 0, 50, 0, 50],
         "steps": 20}]})
    sol = solve(sc, wp)
    traj, res = solution_trajectory(sol).to_json(), sol.result
    assert traj["status"] == res.status
    assert len(traj["t_s"]) == 61 and len(traj["dv_rtn_mps"]) == 60
    assert traj["metrics"]["fuel_mps"] == pytest.approx(res.fuel_mps)
    assert traj["solver"]["iterations"] == res.iterations


def test_loop_steps_trust_update_and_stopping_predicate():
    """Steps 4 and 5 of the loop as the module docstring states them."""
    from intentguide.scp.solver import LoopState, Step
    p = prob([0, 150, 0, 2, 0, 2], [25], [[0, 0, 0, 50, 0, 50]])
    s = SCPSolver(p)
    cfg = s.cfg

    def step(ratio, step_m=5.0, small=False):
        return Step(None, None, 0.0, 0.0, 1.0, ratio, ratio, True, small, step_m)

    assert s._update_trust(20.0, step(0.1)) == pytest.approx(5.0 * cfg.trust_shrink)
    assert s._update_trust(20.0, step(0.5)) == 20.0
    assert s._update_trust(20.0, step(0.9, 30.0)) == pytest.approx(30.0 * cfg.trust_growth)
    assert s._update_trust(400.0, step(0.9, 300.0)) == cfg.trust_max_m
    assert s._update_trust(1e-3, step(0.0, 1e-4)) == cfg.trust_min_m
    x = np.zeros((p.N + 1, 6))
    u = np.zeros((p.N, 3))
    opt = s._optimizer_phase()
    st = LoopState(x, u, 1.0, 0.0, 20.0, 10.0)
    assert s._stopping(st, step(0.5, 5.0), opt) == "continue"
    assert s._stopping(st, step(0.5, 0.01), opt) == "done"           # step <= step_tol
    st.vmax = 1.0
    # x = 0 violates everywhere (inside the zone), not only at pinned nodes
    assert s._stopping(st, step(0.5, 5.0, small=True), opt) == "raise_weight"
    st.weight = cfg.weight_max
    assert s._stopping(st, step(0.5, 5.0, small=True), opt) == "infeasible"
    assert not hasattr(cfg, "selection")


def test_a_restarted_solver_equals_a_new_one_bit_for_bit():
    """SCPSolver.restart (a re-plan from another start of the same shape) keeps the grids
    and conic programs and gives the solve of a new solver from that start; so does a
    start from a reference (the previous plan) that is itself a solution."""
    from intentguide.scp.api import transfer_problem

    sc = default_scenario()
    wps = Waypoints.model_validate({"schema": "intentguide.waypoints/1", "dt_s": 900.0,
                                    "source": "heuristic", "waypoints": [
                                        {"behavior": "drift_minus_v", "domain": "a",
                                         "roe_m": [0, 5, 0, 50, 0, 50], "steps": 7},
                                        {"behavior": "drift_plus_v", "domain": "b",
                                         "roe_m": [0, 100, 0, 50, 0, 50], "steps": 6}]})
    prob = transfer_problem(sc, wps, "learned")
    x1 = prob.x0_m + np.array([0.1, -0.5, 0.2, 0.3, -0.2, 0.1])
    solver = SCPSolver(prob)
    first = solver.solve()
    solver.restart(x1)
    again = solver.solve()
    fresh = SCPSolver(type(prob)(**{**vars(prob), "x0_m": x1})).solve()
    assert first.status == again.status == fresh.status == "converged"
    assert np.array_equal(again.x, fresh.x) and np.array_equal(again.u, fresh.u)
    warm = SCPSolver(type(prob)(**{**vars(prob), "x0_m": x1})).solve(
        reference=(fresh.x, fresh.u))
    assert warm.status == "converged"
    assert warm.fuel_mps == pytest.approx(fresh.fuel_mps, rel=2e-2)


def test_the_conic_programs_sparse_structure_is_scipys():
    """`problem.CscMatrix.structure` (numpy) gives the canonical CSC order scipy.sparse
    gives the same entries, so Clarabel receives the same data; a repeated entry is an
    error instead of a silent sum."""
    import scipy.sparse as sp

    from intentguide.scp.problem import CscMatrix

    rng = np.random.default_rng(5)
    shape = (40, 30)
    flat = rng.choice(shape[0] * shape[1], size=300, replace=False)
    rows, cols = flat // shape[1], flat % shape[1]
    vals = rng.normal(size=rows.size)
    perm, indices, indptr = CscMatrix.structure(rows, cols, shape)
    ref = sp.csc_matrix((vals, (rows, cols)), shape=shape)
    assert np.array_equal(indices, ref.indices) and np.array_equal(indptr, ref.indptr)
    assert np.array_equal(vals[perm], ref.data)
    m = CscMatrix(vals[perm], indices, indptr, shape)
    assert m.nnz == ref.nnz and m.has_canonical_format
    assert np.array_equal(sp.csc_matrix((m.data, m.indices, m.indptr), shape=shape).toarray(),
                          ref.toarray())
    assert CscMatrix.zeros((3, 3)).nnz == 0
    with pytest.raises(ValueError, match="duplicate"):
        CscMatrix.structure(np.array([1, 1]), np.array([2, 2]), (3, 3))
