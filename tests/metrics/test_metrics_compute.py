"""Metrics against hand-computed trajectories (paper supplement, "Reward model")."""

import json
import math
from dataclasses import replace

import numpy as np
import pytest

from intentguide.astro.elements import KeplerElements
from intentguide.astro.stm import propagate_linear
from intentguide.errors import InputError
from intentguide.metrics import (
    DELTA_R_OBS_M,
    REWARD_LAMBDA,
    compute_metrics,
    dense_ranges,
    metrics_from_trajectory,
    node_ranges,
    reward,
)
from intentguide.schemas import DEFAULT_CHIEF, Metrics, default_scenario
from intentguide.scp.trajectory import Trajectory

CHIEF = KeplerElements.from_degrees(**DEFAULT_CHIEF)
DT = 900.0


def _along_track(dls):
    """Nodes x_j = [0, dl_j, 0, 0, 0, 0]: range |dl_j| at every epoch (da = 0)."""
    x = np.zeros((len(dls), 6))
    x[:, 1] = dls
    return np.arange(len(dls)) * DT, x


def test_window_entry_and_exit():
    t, x = _along_track([200, 100, 60, 40, 100, 70, 200])
    u = np.zeros((6, 3))
    u[0] = [0.03, 0.04, 0.0]
    u[3] = [0.0, 0.0, -0.01]
    m = compute_metrics(CHIEF, t, x, u, r_koz_m=20.0)
    assert set(m) == set(Metrics.model_fields)
    assert np.allclose(node_ranges(CHIEF, t, x), [200, 100, 60, 40, 100, 70, 200])
    # window: first node <= 20 + 50 is j=2, last is j=5 (70 m, on the boundary); the node
    # at j=4 (100 m, outside) is inside the interval and counts.
    assert m["observation_steps"] == 4
    assert m["observation"] == pytest.approx(-(60 + 40 + 100 + 70) / 6)
    assert m["fuel_mps"] == pytest.approx(0.06)
    assert m["time_s"] == 6 * DT
    assert m["reward"] == pytest.approx(-REWARD_LAMBDA * 0.06 - 45.0)
    assert m["reward_lambda"] == REWARD_LAMBDA


def test_single_node_window_and_empty_window():
    t, x = _along_track([200, 100, 45, 100])
    m = compute_metrics(CHIEF, t, x, np.zeros((3, 3)), r_koz_m=1.0)
    assert DELTA_R_OBS_M == 50.0
    assert m["observation_steps"] == 1 and m["observation"] == pytest.approx(-45 / 3)
    t, x = _along_track([200, 150, 120, 130])
    m = compute_metrics(CHIEF, t, x, np.zeros((3, 3)), r_koz_m=40.0)
    assert m["observation"] == 0.0 and m["observation_steps"] == 0
    assert m["safety_margin_m"] == pytest.approx(120 - 40)
    assert m["reward"] == 0.0


def test_safety_margin_includes_final_node():
    t, x = _along_track([200, 150, 35])
    m = compute_metrics(CHIEF, t, x, np.zeros((2, 3)), r_koz_m=30.0)
    assert m["safety_margin_m"] == pytest.approx(5.0)


def test_dense_minimum_below_node_minimum_ei_orbit():
    """E/I orbit dey = diy = v: range^2 = v^2 (1 + 4 cos^2 u). Nodes every half orbit at
    u = 0, pi, ... see v sqrt(5); the closest approach v (u = pi/2) lies mid-step."""
    chief = KeplerElements.from_degrees(**{**DEFAULT_CHIEF, "argp_deg": 0.0,
                                           "mean_anomaly_deg": 0.0})
    _, dargp, dM = chief.secular_rates()
    half = math.pi / (dM + dargp)
    t = np.arange(5) * half
    v = 50.0
    x = propagate_linear(chief, np.array([0, 0, 0, v, 0, v]), t)
    rho = node_ranges(chief, t, x)
    assert np.allclose(rho, v * math.sqrt(5), atol=0.5)
    m = compute_metrics(chief, t, x, np.zeros((4, 3)), r_koz_m=20.0)
    assert m["safety_margin_m"] == pytest.approx(v - 20.0, abs=0.5)
    assert m["safety_margin_m"] < rho.min() - 20.0 - 50.0
    # fewer samples miss it; more samples keep it
    assert compute_metrics(chief, t, x, np.zeros((4, 3)), 20.0, samples_per_step=1
                           )["safety_margin_m"] == pytest.approx(rho.min() - 20.0)
    assert compute_metrics(chief, t, x, np.zeros((4, 3)), 20.0, samples_per_step=40
                           )["safety_margin_m"] == pytest.approx(v - 20.0, abs=0.5)


def test_dense_ranges_match_fine_propagation_with_impulses():
    """The vectorised dense ranges equal a node-by-node propagation on a 10x finer grid."""
    S = 10
    t = np.arange(4) * DT
    u = np.zeros((3, 3))
    u[0] = [0.0, 0.02, 0.0]
    u[1] = [0.01, -0.02, 0.0]
    x = propagate_linear(CHIEF, np.array([0, 60.0, 0, 0, 0, 0]), t, u)
    ts, dense = dense_ranges(CHIEF, t, x, u, S)
    t_fine = np.arange(3 * S + 1) * DT / S
    u_fine = np.zeros((3 * S, 3))
    u_fine[::S] = u
    x_fine = propagate_linear(CHIEF, x[0], t_fine, u_fine)
    assert np.allclose(ts, t_fine)
    assert np.allclose(dense, node_ranges(CHIEF, t_fine, x_fine), atol=1e-6)
    m = compute_metrics(CHIEF, t, x, u, r_koz_m=10.0, samples_per_step=S)
    node_min = node_ranges(CHIEF, t, x).min()
    assert m["safety_margin_m"] == pytest.approx(dense.min() - 10.0)
    assert dense.min() < node_min


def test_dense_minimum_below_node_minimum_radial_impulse():
    """A radial impulse dv_R from x = [0, 60, 0, 0, 0, 0] gives the closed 2:1 ellipse
    r_R = (dv/n) sin(du), r_T = 60 + (2 dv/n)(cos(du) - 1): with one node per orbit the
    nodes stay at 60 m while mid-step (du = pi) the deputy passes 60 - 4 dv/n = 10 m away."""
    _, dargp, dM = CHIEF.secular_rates()
    period_u = 2 * math.pi / (dM + dargp)
    t = np.arange(3) * period_u
    dv = 50.0 * CHIEF.n_radps / 4.0
    u = np.array([[dv, 0.0, 0.0], [0.0, 0.0, 0.0]])
    x = propagate_linear(CHIEF, np.array([0, 60.0, 0, 0, 0, 0]), t, u)
    rho = node_ranges(CHIEF, t, x)
    assert np.allclose(rho, 60.0, atol=0.5)
    m = compute_metrics(CHIEF, t, x, u, r_koz_m=5.0)
    assert m["safety_margin_m"] == pytest.approx(10.0 - 5.0, abs=0.5)
    assert m["fuel_mps"] == pytest.approx(dv)
    assert m["observation_steps"] == 0  # R_o uses nodes only: 60 m > r_koz + 50 m


def test_reward_function():
    assert reward(0.5, -3.0, 2.0) == -4.0
    assert reward(0.5, -3.0) == -0.5 * REWARD_LAMBDA - 3.0


def _trajectory():
    sc = default_scenario()
    t = np.arange(9) * DT
    u = np.zeros((8, 3))
    u[2] = [0.01, -0.02, 0.005]
    x = propagate_linear(CHIEF, np.array(sc.x0_roe_m), t, u)
    doc = Trajectory.of_arrays(sc, t, x, u, "converged", metrics={
        "fuel_mps": -1.0, "time_s": -1.0, "observation": 9.0, "observation_steps": 99,
        "safety_margin_m": 1e9, "reward": 9.0, "reward_lambda": 7.0}).to_json()
    return sc, Trajectory.from_json(json.loads(json.dumps(doc)))


def test_metrics_from_trajectory_json_alone():
    sc, traj = _trajectory()
    again = metrics_from_trajectory(traj)  # the stored (wrong) metrics are ignored
    direct = compute_metrics(CHIEF, traj.t_s, traj.roe_m, traj.dv_rtn_mps, sc.r_koz_m)
    assert again == direct
    assert again["fuel_mps"] == pytest.approx(math.sqrt(0.01**2 + 0.02**2 + 0.005**2))
    assert again["time_s"] == 8 * DT
    Metrics.model_validate(again)


def test_metrics_from_trajectory_bad_input():
    _, traj = _trajectory()
    for key, value, field in [
        ("dv_rtn_mps", [[0, 0, 0]] * 7, "trajectory.dv_rtn_mps"),
        ("roe_m", [[0] * 5] * 9, "trajectory.roe_m"),
        ("t_s", [0.0], "trajectory.t_s"),
        ("t_s", [0.0, 900.0, 900.0] + [1000.0 * k for k in range(3, 9)], "trajectory.t_s"),
        ("roe_m", [[float("nan")] * 6] * 9, "trajectory.roe_m"),
    ]:
        bad = replace(traj, **{key: np.asarray(value, float)})
        with pytest.raises(InputError) as err:
            metrics_from_trajectory(bad)
        assert err.value.field == field
