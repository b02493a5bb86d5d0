"""The one trajectory type (`scp.trajectory.Trajectory`): its file form reads back to the
same object and the same bytes, a solve's verification and safety report are those of its
file (through real JSON text), bad files are refused naming the field, and verification
catches a tampered solve."""

from __future__ import annotations

import dataclasses
import json
from dataclasses import replace

import numpy as np
import pytest

from intentguide.errors import InputError
from intentguide.metrics.trajectory import measure
from intentguide.schemas import Waypoints, default_scenario
from intentguide.scp.api import solve
from intentguide.scp.certify import trajectory_safety
from intentguide.scp.trajectory import Trajectory
from intentguide.scp.verify import verify

MC, SEED = 100, 3


@pytest.fixture(scope="module")
def measured():
    wp = Waypoints.model_validate({"dt_s": 900.0, "waypoints": [
        {"behavior": "drift_minus_v", "domain": "a", "roe_m": [0, 0, 0, 50, 0, 50], "steps": 20},
        {"behavior": "station_keeping", "domain": "a", "roe_m": [0, 1, 0, 50, 0, 50],
         "steps": 20},
        {"behavior": "drift_plus_v", "domain": "b", "roe_m": [0, 180, 0, 50, 0, 50],
         "steps": 20}]})
    ms = measure(solve(default_scenario(), wp))
    assert ms.status == "converged"
    return ms


def _text(traj: Trajectory) -> str:
    return json.dumps(traj.to_json(), indent=1, allow_nan=False)


def _file(traj: Trajectory) -> Trajectory:
    return Trajectory.from_json(json.loads(_text(traj)))


def test_the_file_reads_back_to_the_same_trajectory_and_bytes(measured):
    traj = measured.trajectory().with_record("verification", {"passed": True, "checks": []})
    back = _file(traj)
    assert _text(back) == _text(traj)
    assert back.scenario == traj.scenario and back.waypoints == traj.waypoints
    assert back.plan is None and back.status == "converged"
    assert np.array_equal(back.roe_m, measured.roe_m)
    assert np.array_equal(back.dv_rtn_mps, measured.dv_rtn_mps)
    assert back.verification == {"passed": True, "checks": []}
    assert list(traj.to_json())[-2:] == ["version", "verification"]  # records after the format
    assert back.waypoint_nodes == [20, 40, 60] and back.steps == 60
    assert back.safety_model == "separation" and back.missed_burn_safe is False


def test_the_trajectory_is_immutable(measured):
    traj = measured.trajectory()
    with pytest.raises(ValueError):
        traj.roe_m[0, 0] = 1.0
    with pytest.raises(dataclasses.FrozenInstanceError):
        traj.status = "infeasible"  # type: ignore[misc]
    assert traj.without_metrics().metrics is None and traj.metrics is not None


def test_a_solve_verifies_and_certifies_as_its_file(measured):
    typed = verify(measured.trajectory(), mc=MC, seed=SEED)
    filed = verify(_file(measured.trajectory()), mc=MC, seed=SEED)
    assert typed.passed and typed.to_dict() == filed.to_dict()
    names = [c.name for c in typed.checks]
    assert "waypoint residual [m]" in names and "fuel recomputed (relative)" in names
    assert any(n.startswith("Monte Carlo") for n in names)
    # without a stored metric there is no fuel check
    bare = verify(measured.trajectory().without_metrics(), truth=False)
    assert "fuel recomputed (relative)" not in [c.name for c in bare.checks]

    def strip(rep):
        return {k: v for k, v in rep.to_json().items() if k != "timing_s"}

    s_typed = trajectory_safety(measured.trajectory(), mc=MC, seed=SEED)
    s_filed = trajectory_safety(_file(measured.trajectory()), mc=MC, seed=SEED)
    assert strip(s_typed) == strip(s_filed)
    assert trajectory_safety(measured.trajectory(), mc=0, drift_orbits=2.0).drift_orbits == 2.0


@pytest.mark.parametrize(("edit", "field"), [
    (lambda d: d.pop("schema"), "trajectory.schema"),
    (lambda d: d.update(schema="intentguide.plan/1"), "trajectory.schema"),
    (lambda d: d.update(t_s=[0.0]), "trajectory.t_s"),
    (lambda d: d.update(roe_m=d["roe_m"][:-1]), "trajectory.roe_m"),
    (lambda d: d["dv_rtn_mps"].__setitem__(3, [0.0, 0.0]), "trajectory.dv_rtn_mps[3]"),
    (lambda d: d.update(rtn_mps="x"), "trajectory.rtn_mps"),
    (lambda d: d.update(truth_rtn_m=[[0.0, 0.0, 0.0]]), "trajectory.truth_rtn_m"),
    (lambda d: d["scenario"]["chief"].update(e=1.5), "trajectory.scenario.chief.e"),
    (lambda d: d["scenario"].update(r_koz_m="30"), "trajectory.scenario.r_koz_m"),
    (lambda d: d["waypoints"]["waypoints"][0].pop("steps"),
     "trajectory.waypoints.waypoints[0].steps"),
    (lambda d: d.update(status="done"), "trajectory.status"),
])
def test_a_bad_file_is_refused_naming_the_field(measured, edit, field):
    data = json.loads(_text(measured.trajectory()))
    edit(data)
    with pytest.raises(InputError) as exc:
        Trajectory.from_json(data)
    assert exc.value.field == field


def test_records_are_checked_where_they_are_read(measured):
    data = json.loads(_text(measured.trajectory()))
    data["solver"]["safety_model"] = "magic"
    data["burn_plan"] = {"min_impulse_mps": -1.0}
    traj = Trajectory.from_json(data)  # read; refused by what needs the setting
    with pytest.raises(InputError, match="safety_model"):
        verify(traj, truth=False)
    with pytest.raises(InputError) as exc:
        assert traj.min_impulse_mps is None  # raises before
    assert exc.value.field == "trajectory.burn_plan.min_impulse_mps"
    off_grid = replace(traj, t_s=traj.t_s * 1.5)
    with pytest.raises(InputError) as exc:
        verify(off_grid, truth=False)
    assert exc.value.field == "trajectory.t_s"


def test_verify_catches_a_tampered_solve(measured):
    sol = measured.solution
    x = sol.result.x.copy()
    x[7, 1] += 0.5                                   # 0.5 m off the dynamics at node 7
    bad = replace(sol, result=replace(sol.result, x=x))
    rep = verify(Trajectory.of_solution(bad, measured.metrics), truth=False)
    failed = {c.name for c in rep.checks if not c.passed}
    assert not rep.passed and "dynamics residual [m]" in failed
    metrics = {**measured.metrics, "fuel_mps": measured.metrics["fuel_mps"] * (1 + 1e-6)}
    wrong_fuel = verify(Trajectory.of_solution(sol, metrics), truth=False)
    assert [c.name for c in wrong_fuel.checks if not c.passed] == ["fuel recomputed (relative)"]
    assert np.array_equal(sol.result.x, measured.roe_m)   # the original is untouched
