"""One truth drift for the verification and the safety report (safety/plan_truth.py): the
shared starts and arcs give the numbers of the unshared computation.

Reference: each check computing its own truth (`shared=None`: its own mean -> osculating
map and integration). Differences come only from the batch (the step grid follows the
shortest chief period of the batch, the averaging window the longest window): measured
up to 2.5e-6 m (the report arcs of this 8-step plan), 4e-7 m on the default plan;
asserted 1e-5 m.
"""

from __future__ import annotations

import numpy as np

from intentguide.astro.stm import propagate_linear
from intentguide.safety.koz import KeepOutZone
from intentguide.safety.plan_truth import PlanTruth, post_impulse
from intentguide.safety.report import safety_report, truth_tau
from intentguide.scenario.context import chief_elements
from intentguide.schemas import default_scenario
from intentguide.scp.trajectory import Trajectory
from intentguide.scp.verify import _verify, plan_truth, truth_drift_arcs

TOL_M = 1e-5
STEPS = 8
BURNS = {0: [0.0, 0.01, 0.0], 3: [0.004, -0.002, 0.003], 6: [0.0, -0.008, 0.001]}


def _plan():
    sc = default_scenario()
    chief = chief_elements(sc)
    t = np.arange(STEPS + 1) * sc.dt_s
    u = np.zeros((STEPS, 3))
    for j, dv in BURNS.items():
        u[j] = dv
    x = propagate_linear(chief, np.asarray(sc.x0_roe_m), t, u)
    return sc, chief, t, x, u


def test_shared_drifts_are_the_unshared_ones():
    sc, chief, t, x, u = _plan()
    shared = plan_truth(Trajectory.of_arrays(sc, t, x, u, "converged"))
    a = truth_drift_arcs(chief, t, x, u, drift_orbits=sc.drift_orbits)
    b = truth_drift_arcs(chief, t, x, u, drift_orbits=sc.drift_orbits, shared=shared)
    assert np.max(np.abs(a["rtn_m"] - b["rtn_m"])) < TOL_M
    assert np.max(np.abs(a["step_rtn_m"] - b["step_rtn_m"])) < TOL_M
    koz = KeepOutZone.sphere(sc.r_koz_m)
    r0 = safety_report(chief, t, x, u, koz, sc.beta, sc.drift_orbits, mc=40, seed=1)
    r1 = safety_report(chief, t, x, u, koz, sc.beta, sc.drift_orbits, mc=40, seed=1,
                       shared=shared)
    assert np.max(np.abs(r0.arcs.truth_rtn_m - r1.arcs.truth_rtn_m)) < TOL_M
    for e0, e1 in zip(r0.entries, r1.entries, strict=True):
        assert abs(e0["truth"]["min_range_m"] - e1["truth"]["min_range_m"]) < TOL_M
        assert e0["monte_carlo"]["violations"] == e1["monte_carlo"]["violations"]
    v0 = _verify(sc, t, x, u, [], None, "converged", 0, 0, True, "separation")
    v1 = _verify(sc, t, x, u, [], None, "converged", 0, 0, True, "separation", shared=shared)
    for c0, c1 in zip(v0.checks, v1.checks, strict=True):
        assert c0.name == c1.name and abs(c0.value - c1.value) < TOL_M, (c0, c1)


def test_starts_not_held_are_computed_on_the_spot():
    sc, chief, t, x, u = _plan()
    shared = PlanTruth(chief, t, x, u, [truth_tau(chief, 1.0)])
    other = x[2:4] + 5.0                          # states the trajectory does not have
    c, d = shared.osculating(chief, t[2:4], other)
    c_ref, d_ref = PlanTruth(chief, t[2:4], other, np.zeros((1, 3))).osculating(
        chief, t[2:4], other)
    assert np.allclose(d, d_ref, atol=1e-6) and np.allclose(c, c_ref, atol=1e-6)
    tau = np.linspace(0.0, 100.0, 5)              # a grid it does not hold
    arcs = shared.drift_rtn(chief, t[:2], post_impulse(chief, t, x, u)[:2], tau)
    assert arcs.shape == (2, 5, 3)
    held = shared.drift_rtn(chief, t[:2], post_impulse(chief, t, x, u)[:2],
                            truth_tau(chief, 1.0))
    assert np.allclose(arcs[:, 0], held[:, 0], atol=1e-9)   # tau = 0: the start itself
