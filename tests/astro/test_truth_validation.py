"""Linear model Psi(t) Phi(t, t0) x0 (with impulses: stm.propagate_linear) against the
independent nonlinear truth (truth.propagate_relative: ECI two-body + J2, DOP853).

Mean vs osculating (truth.py): truth.initial_eci converts both spacecraft with
truth.mean_to_osculating (all six elements matched by one-orbit numerical averaging;
tests/astro/test_mean_osculating.py). What remains is mostly the first-order,
near-circular reading of Psi and the STM (O(e x range), O(J2 x range)): a nearly constant
RTN offset that scales with the range, so the free-drift and node-by-node tolerances are
relative to the largest truth range of the run. Matching only a (mean_to_osculating_a,
the method before) left about 5x larger offsets (docs/VALIDATION.md, 'a only' columns). All
numbers below were measured with benchmarks/validate_dynamics.py (docs/VALIDATION.md);
keep its TOL_* constants in sync.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from intentguide.astro import stm, truth
from intentguide.astro.elements import KeplerElements

CHIEF = dict(a_m=6738140.0, e=5.581e-4, i_rad=math.radians(51.64),
             raan_rad=math.radians(301.04), argp_rad=math.radians(26.18))
ANOMALIES = np.linspace(0.0, 2.0 * np.pi, 20)  # paper Table 4
DT_S = 900.0

# Free drift, all 20 anomalies x 7 E/I configurations (ranges 150-450 m), 10 orbits:
# max error / max range = 1.10e-3 (0.48 m at 453 m, the drifting general state; for
# da = 0: 1.06e-3, 0.17 m at 157 m, worst absolute 0.30 m at 304 m). Tolerance 2e-3 x
# range (0.6 m at 300 m). Before, with the a-only map: 5.75e-3, 1.78 m; tolerance 8e-3.
TOL_REL_RANGE = 2e-3
# err(10 orbits) - err(1 orbit) for da = 0: measured <= 0.004 m (0.006 m on 40 random
# states of the slow sweep). Tolerance 0.015 m (before: 0.10 m measured, 0.3 m).
TOL_FREE_GROWTH_M = 0.015
# Node by node, one free-drift orbit after each node's impulse: error / range measured
# <= 1.95e-3 (18 plans of the validation table) and 2.9e-3 (12 random plans of the slow
# sweep); the one-step part stays within TOL_REL_RANGE (measured <= 1.3e-3). The orbit
# part is looser because each impulse's O(J2) mean-da error drifts for a whole orbit.
# Tolerance 5e-3 x range (before: 6.2e-3 measured, 8e-3).
TOL_NODE_REL_RANGE = 5e-3
# Open loop with impulses (3 plans of 1-3 cm/s, total up to 6.4 cm/s, 3 starts, 2
# anomalies): measured 0.41 / 2.84 / 5.89 m after 1 / 5 / 10 orbits; the growth is the
# O(J2) mean-da error of each impulse (dynamics.md: 0.3-0.4 m after one orbit, 2.6-3.9 m
# after ten for 2-3 cm/s), which the all-elements start does not remove (a-only start:
# 1.23 / 2.92 / 5.10 m; the impulses meet other osculating phases). Tolerances
# 0.8 / 4.0 / 8.0 m (before: 1.5 / 3.5 / 6.0 m).
TOL_OPEN_LOOP_M = (0.8, 4.0, 8.0)
ORBITS = (1, 5, 10)

PARALLEL = np.array([0.0, 150.0, 0.0, 50.0, 0.0, 50.0])
ANTI_PARALLEL = np.array([0.0, 100.0, 0.0, 50.0, 0.0, -50.0])
VBAR = np.array([0.0, 250.0, 0.0, 0.0, 0.0, 0.0])
FREE_CASES = {
    "parallel": PARALLEL,
    "parallel_centred_70": np.array([0.0, 0.0, 0.0, 70.0, 0.0, 70.0]),
    "parallel_minus_vbar_200": np.array([0.0, -200.0, 0.0, 50.0, 0.0, 50.0]),
    "anti_parallel": ANTI_PARALLEL,
    "vbar_plus": VBAR,
    "vbar_minus": -VBAR,
}
PLANS = {  # node index -> RTN dv [m/s]; tangential dv cancel so da returns to zero
    "radial_normal": {0: [0.02, 0.0, 0.0], 3: [0.0, 0.0, 0.02]},
    "drift_pair": {0: [0.0, 0.01, 0.0], 6: [0.0, -0.01, 0.0]},
    "mixed": {0: [0.01, 0.01, -0.01], 2: [-0.02, -0.01, 0.015], 5: [0.0, 0.0, -0.02]},
}


def chief_at(mean_anomaly_rad: float) -> KeplerElements:
    return KeplerElements(mean_anomaly_rad=float(mean_anomaly_rad), **CHIEF)


def windowed_max(t: np.ndarray, err: np.ndarray, period_s: float) -> np.ndarray:
    return np.array([err[t <= k * period_s + 1e-6].max() for k in ORBITS])


def free_drift_errors(chief: KeplerElements, x0: np.ndarray, orbits: int = 10,
                      per_orbit: int = 60) -> tuple[np.ndarray, float]:
    t = np.linspace(0.0, orbits * chief.period_s, orbits * per_orbit + 1)
    lin = np.einsum("tij,tjk,k->ti", stm.rtn_map(chief, t), stm.stm_j2(chief, 0.0, t), x0)
    tr = truth.propagate_relative(chief, x0, t)
    err = np.linalg.norm(lin[:, :3] - tr.rtn_m, axis=1)
    return windowed_max(t, err, chief.period_s), float(np.linalg.norm(tr.rtn_m, axis=1).max())


def plan_arrays(chief: KeplerElements, plan: dict[int, list[float]], orbits: int = 10
                ) -> tuple[np.ndarray, np.ndarray]:
    n = int(math.ceil(orbits * chief.period_s / DT_S))
    dv = np.zeros((n, 3))
    for j, u in plan.items():
        dv[j] = u
    return DT_S * np.arange(n + 1), dv


def dense_linear(chief: KeplerElements, x_nodes: np.ndarray, t_nodes: np.ndarray,
                 dv: np.ndarray, per_step: int = 10) -> tuple[np.ndarray, np.ndarray]:
    """Linear RTN position between nodes: Psi(t) Phi(t, t_j) (x_j + Gamma_j u_j)."""
    tau = np.linspace(0.0, DT_S, per_step, endpoint=False)
    t = t_nodes[:-1, None] + tau[None, :]
    post = x_nodes[:-1] + np.einsum("nij,nj->ni", stm.control_matrix(chief, t_nodes[:-1]), dv)
    x = np.einsum("nsij,nj->nsi", stm.stm_j2(chief, t_nodes[:-1, None], t), post)
    t_all = np.concatenate([t.ravel(), t_nodes[-1:]])
    x_all = np.concatenate([x.reshape(-1, 6), x_nodes[-1:]])
    return t_all, np.einsum("tij,tj->ti", stm.rtn_map(chief, t_all), x_all)[:, :3]


def open_loop_errors(chief: KeplerElements, x0: np.ndarray, plan: dict[int, list[float]]
                     ) -> tuple[np.ndarray, float]:
    t_nodes, dv = plan_arrays(chief, plan)
    x_nodes = stm.propagate_linear(chief, x0, t_nodes, dv)
    t, r_lin = dense_linear(chief, x_nodes, t_nodes, dv)
    imp = [(float(t_nodes[j]), dv[j]) for j in range(dv.shape[0]) if np.any(dv[j])]
    tr = truth.propagate_relative(chief, x0, t, impulses=imp)
    err = np.linalg.norm(r_lin - tr.rtn_m, axis=1)
    return windowed_max(t, err, chief.period_s), float(np.linalg.norm(tr.rtn_m, axis=1).max())


def node_by_node_ratios(chief: KeplerElements, x0: np.ndarray, plan: dict[int, list[float]],
                        orbits: int, drift_s: float) -> tuple[float, float]:
    """Restart the truth at every node from the planned state: chief mean elements at
    t_j (KeplerElements built from chief.at(t_j)) and the planned qnsROE x_j, through
    truth.initial_eci (mean -> osculating); apply u_j and drift drift_s. Returns the
    largest error / range over the first 900 s step and over the whole drift."""
    t_nodes, dv = plan_arrays(chief, plan, orbits)
    x_nodes = stm.propagate_linear(chief, x0, t_nodes, dv)
    tl = np.unique(np.concatenate([np.linspace(0.0, drift_s, int(drift_s / 90) + 1),
                                   np.linspace(0.0, DT_S, 11)]))
    step = tl <= DT_S + 1e-6
    worst_step = worst_drift = 0.0
    for j in range(t_nodes.size):
        u = dv[j] if j < dv.shape[0] else np.zeros(3)
        cj = KeplerElements(*chief.at(t_nodes[j]))
        tr = truth.propagate_relative(cj, x_nodes[j], tl,
                                      impulses=[(0.0, u)] if np.any(u) else None)
        post = x_nodes[j] + stm.control_matrix(cj, 0.0) @ u
        lin = np.einsum("tij,tjk,k->ti", stm.rtn_map(cj, tl), stm.stm_j2(cj, 0.0, tl), post)
        err = np.linalg.norm(lin[:, :3] - tr.rtn_m, axis=1)
        rng = np.linalg.norm(tr.rtn_m, axis=1).max()
        worst_step = max(worst_step, err[step].max() / rng)
        worst_drift = max(worst_drift, err.max() / rng)
    return worst_step, worst_drift


# --- free drift -------------------------------------------------------------------------
@pytest.mark.parametrize("k_anomaly", [0, 10, pytest.param(5, marks=pytest.mark.slow),
                                       pytest.param(15, marks=pytest.mark.slow)])
@pytest.mark.parametrize("name", list(FREE_CASES))
def test_free_drift_against_truth(name: str, k_anomaly: int) -> None:
    """Max RTN error over 1 / 5 / 10 orbits <= 2e-3 x range (measured <= 1.06e-3), and the
    growth from 1 to 10 orbits <= 0.015 m (measured <= 0.004 m)."""
    err, rng = free_drift_errors(chief_at(ANOMALIES[k_anomaly]), FREE_CASES[name])
    assert rng <= 310.0  # the 'separations up to 300 m' of dynamics.md
    assert np.all(err <= TOL_REL_RANGE * rng), (err, rng)
    assert err[2] - err[0] <= TOL_FREE_GROWTH_M, err


@pytest.mark.parametrize("k_anomaly", [0, 12])
def test_free_drift_general_state(k_anomaly: int) -> None:
    """dynamics.md's general row [5,100,30,20,25,40]: da = 5 m drifts ~47 m per orbit (range
    up to 453 m). Measured max error / range 1.10e-3 (0.48 m after 10 orbits; dynamics.md
    0.37 m); same tolerance 2e-3 x range."""
    x0 = np.array([5.0, 100.0, 30.0, 20.0, 25.0, 40.0])
    err, rng = free_drift_errors(chief_at(ANOMALIES[k_anomaly]), x0)
    assert np.all(err <= TOL_REL_RANGE * rng), (err, rng)


def test_two_body_limit_is_exact_to_second_order(monkeypatch: pytest.MonkeyPatch) -> None:
    """J2 = 0 in the truth, kappa = 0 in the model, e = 1e-7: only the second-order terms of
    Psi remain, so the whole chain (roe_to_oe, oe_to_eci, integration, RTN, Phi, Psi) must
    agree to O(range^2 / a). Measured max error / range 2.8e-5 (0.012 m at 421 m; 0.010 m
    at 445 m). Tolerance 1e-4 x range."""

    class NoJ2(KeplerElements):
        @property
        def kappa(self) -> float:
            return 0.0

    monkeypatch.setattr(truth, "J2", 0.0)
    base = dict(CHIEF, e=1e-7)
    for M, x0 in [(0.0, [0.0, -300.0, 0.0, 70.0, 0.0, 70.0]), (2.3, [0, 250.0, 0, 0, 0, 0]),
                  (4.0, [5.0, 100.0, 30.0, 20.0, 25.0, 40.0])]:
        ch = NoJ2(mean_anomaly_rad=M, **base)
        t = np.linspace(0.0, 10 * ch.period_s, 601)
        lin = np.einsum("tij,tjk,k->ti", stm.rtn_map(ch, t), stm.stm_j2(ch, 0.0, t),
                        np.asarray(x0, float))
        tr = truth.propagate_relative(ch, np.asarray(x0, float), t, match="none")
        err = np.linalg.norm(lin[:, :3] - tr.rtn_m, axis=1).max()
        assert err <= 1e-4 * np.linalg.norm(tr.rtn_m, axis=1).max(), (M, x0, err)


# --- impulses ---------------------------------------------------------------------------
@pytest.mark.parametrize(("start", "plan", "k_anomaly"), [
    ("parallel", "radial_normal", 0), ("anti_parallel", "drift_pair", 10),
    ("vbar_plus", "mixed", 10), ("parallel", "mixed", 0)])
def test_impulses_open_loop(start: str, plan: str, k_anomaly: int) -> None:
    """Whole plan, one truth run: error <= 0.8 / 4.0 / 8.0 m after 1 / 5 / 10 orbits
    (measured worst over the validation table 0.41 / 2.84 / 5.89 m)."""
    err, rng = open_loop_errors(chief_at(ANOMALIES[k_anomaly]), FREE_CASES[start],
                                PLANS[plan])
    assert rng <= 310.0
    assert np.all(err <= np.array(TOL_OPEN_LOOP_M)), err


@pytest.mark.parametrize(("start", "plan", "k_anomaly", "orbits"), [
    ("parallel", "mixed", 0, 3), ("vbar_plus", "radial_normal", 10, 2),
    pytest.param("parallel", "mixed", 0, 10, marks=pytest.mark.slow)])
def test_impulses_node_by_node(start: str, plan: str, k_anomaly: int, orbits: int) -> None:
    """From every node's planned state, one 900 s step (error <= 2e-3 x range, like free
    drift) and one free-drift orbit, the passive-safety horizon (<= 5e-3 x range). Measured
    over the 18 plans of the validation table: <= 1.95e-3 x range, 0.36 m at most (a-only
    map: 6.2e-3, 1.36 m); the open-loop mean-da error does not accumulate."""
    ch = chief_at(ANOMALIES[k_anomaly])
    step, orbit = node_by_node_ratios(ch, FREE_CASES[start], PLANS[plan], orbits,
                                      drift_s=ch.period_s)
    assert step <= TOL_REL_RANGE and orbit <= TOL_NODE_REL_RANGE, (step, orbit)


def test_truth_samples_pre_impulse_state() -> None:
    """A truth sample at an impulse epoch is the pre-impulse state (truth.py docstring and
    interfaces.md: node states are pre-impulse); the impulse acts right after it."""
    ch = chief_at(0.0)
    t = np.array([0.0, 900.0, 1800.0])
    dv = np.array([0.0, 0.02, 0.0])
    free = truth.propagate_relative(ch, PARALLEL, t)
    for t_imp in (0.0, 900.0):
        kicked = truth.propagate_relative(ch, PARALLEL, t, impulses=[(t_imp, dv)])
        k = int(np.searchsorted(t, t_imp))
        np.testing.assert_allclose(kicked.rtn_mps[k], free.rtn_mps[k], atol=1e-9)
        np.testing.assert_allclose(kicked.rtn_m[k], free.rtn_m[k], atol=1e-6)
        assert np.linalg.norm(kicked.rtn_m[-1] - free.rtn_m[-1]) > 1.0  # it did act
    # the impulse is applied in the chief's RTN frame: just after it, v jumps by dv
    after = truth.propagate_relative(ch, PARALLEL, np.array([0.0, 1e-3]), impulses=[(0.0, dv)])
    ref = truth.propagate_relative(ch, PARALLEL, np.array([0.0, 1e-3]))
    np.testing.assert_allclose(after.rtn_mps[1] - ref.rtn_mps[1], dv, atol=1e-7)


# --- broader sweep (slow) ---------------------------------------------------------------
ei_size = st.floats(30.0, 70.0)
ei_sign = st.sampled_from([1.0, -1.0, 0.0])  # parallel, anti-parallel, V-bar only


@st.composite
def initial_states(draw: st.DrawFn) -> np.ndarray:
    d = draw(ei_size)
    sy, sz = draw(ei_sign), draw(st.sampled_from([1.0, -1.0]))
    dey = sz * d if sy != 0.0 else draw(st.floats(-5.0, 5.0))
    diy = sy * dey if sy != 0.0 else draw(st.floats(-5.0, 5.0))
    room = 300.0 - 2.0 * max(abs(dey), abs(diy))
    dl = draw(st.floats(-room, room))
    return np.array([0.0, dl, 0.0, dey, 0.0, diy])


@pytest.mark.slow
@settings(max_examples=40, deadline=None)
@given(x0=initial_states(), k_anomaly=st.integers(0, 19))
def test_free_drift_sweep(x0: np.ndarray, k_anomaly: int) -> None:
    """E/I domains of interfaces.md, range <= ~300 m, any of the 20 anomalies. Measured on
    40 random draws: error / max(range, 50 m) <= 1.07e-3, growth <= 0.006 m (a-only map
    before: 5.7e-3, 0.07 m)."""
    err, rng = free_drift_errors(chief_at(ANOMALIES[k_anomaly]), x0)
    assert np.all(err <= TOL_REL_RANGE * max(rng, 50.0)), (err, rng)
    assert err[2] - err[0] <= TOL_FREE_GROWTH_M, err


dv_component = st.floats(-0.015, 0.015)


@pytest.mark.slow
@settings(max_examples=15, deadline=None)
@given(x0=initial_states(), k_anomaly=st.integers(0, 19),
       burns=st.lists(st.tuples(st.integers(0, 8), dv_component, dv_component,
                                dv_component), min_size=1, max_size=3, unique_by=lambda b: b[0]))
def test_impulses_node_by_node_sweep(x0: np.ndarray, k_anomaly: int,
                                     burns: list[tuple[int, float, float, float]]) -> None:
    """Random plans (up to 3 burns of up to 2.6 cm/s in the first 9 nodes) over 2 orbits.
    Measured on 12 random plans: 1.25e-3 x range (one step), 2.9e-3 (one orbit) (a-only
    map before: 4.4e-3, 5.6e-3)."""
    plan = {j: [r, t, n] for j, r, t, n in burns}
    ch = chief_at(ANOMALIES[k_anomaly])
    step, orbit = node_by_node_ratios(ch, x0, plan, orbits=2, drift_s=ch.period_s)
    assert step <= TOL_REL_RANGE and orbit <= TOL_NODE_REL_RANGE, (step, orbit)
