"""`/api/simulate`: the closed loop of `intentguide simulate` on a posted trajectory (the
same summary as the library's for the same seed), its envelope, and bad input as 422
naming the key."""

from __future__ import annotations

import pytest

from intentguide.scp.trajectory import Trajectory
from intentguide.sim import SimSettings, flown_plan, simulate, summary
from intentguide.sim.summary import TIMING_KEYS, describe, runs_table


def _untimed(doc: dict) -> dict:
    return {k: v for k, v in doc.items() if k not in TIMING_KEYS + ("figure",)}


@pytest.mark.slow
def test_simulate_answers_the_librarys_summary(client, planned):
    traj = planned["trajectory"]
    r = client.post("/api/simulate", json={"trajectory": traj, "runs": 2, "seed": 3,
                                           "replan": "none"})
    assert r.status_code == 200, r.text
    data = r.json()
    sim = simulate(flown_plan(Trajectory.from_json(traj)), SimSettings(replan="none"), 2, 3)
    assert _untimed(data["simulation"]) == _untimed(summary(runs_table(sim), describe(sim)))
    env = data["envelope"]
    assert len(env["t_h"]) == len(env["p50"]) == len(env["p0"]) > 10
    assert all(lo <= mid <= hi for lo, mid, hi in zip(env["p0"], env["p50"], env["p100"],
                                                      strict=True))
    assert data["r_koz_m"] == traj["scenario"]["r_koz_m"]
    assert data["koz_semi_axes_rtn_m"] == [traj["scenario"]["r_koz_m"]] * 3
    assert data["worst_run_seed"] == str(data["simulation"]["worst_run"]["seed"])


@pytest.mark.parametrize("extra,field", [
    ({"runs": 0}, "runs"), ({"runs": 201}, "runs"), ({"runs": "2"}, "runs"),
    ({"runs": True}, "runs"), ({"seed": -1}, "seed"), ({"replan": "often"}, "replan"),
    ({"missed_burn": 99}, "missed_burn"), ({"missed_burn": "x"}, "missed_burn"),
    ({"thrust_scale_sigma": "0.1"}, "thrust_scale_sigma"), ({"safe_mode": "later"}, "safe_mode"),
])
def test_simulate_bad_input(bad, planned, extra, field):
    bad("/api/simulate", {"trajectory": planned["trajectory"], "runs": 1, **extra}, field)


def test_simulate_needs_a_trajectory(bad):
    bad("/api/simulate", {"runs": 1}, "trajectory")
