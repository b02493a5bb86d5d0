"""Waypoint regions: the optimizer may move a stage's waypoint inside its domain box (the
behaviour and domain sequence kept), never an operator's unless asked; a moved plan is no
more expensive than the pinned one and still verifies."""

import numpy as np
import pytest

from intentguide.metrics.trajectory import solution_trajectory
from intentguide.scenario.domains import distance_to_domain, domain_scale
from intentguide.schemas import Waypoints, default_scenario
from intentguide.scp.api import solve
from intentguide.scp.solver import SCPSettings
from intentguide.scp.trajectory import Trajectory
from intentguide.scp.verify import verify


def _wps(source="heuristic", v=45.0):
    return Waypoints.model_validate({"dt_s": 900.0, "source": source, "waypoints": [
        {"behavior": "drift_minus_v", "domain": "a", "roe_m": [0, 0, 0, v, 0, v], "steps": 16},
        {"behavior": "station_keeping", "domain": "a", "roe_m": [0, 1, 0, v, 0, v],
         "steps": 16},
        {"behavior": "drift_plus_v", "domain": "b", "roe_m": [0, 180, 0, 50, 0, 50],
         "steps": 16}]})


@pytest.fixture(scope="module")
def both():
    sc = default_scenario()
    wp = _wps()
    return (sc, wp, solve(sc, wp, None, SCPSettings(waypoint_regions="none")),
            solve(sc, wp, None, SCPSettings(waypoint_regions="learned")))


def test_moved_waypoints_stay_in_their_domains_and_cost_no_more(both):
    sc, wp, pinned, moved = both
    assert pinned.status == moved.status == "converged"
    assert moved.result.fuel_mps <= pinned.result.fuel_mps + 1e-9
    assert max(moved.result.waypoints_moved_m) > 1.0                # they did move
    scale = domain_scale(sc.r_koz_m)
    for w0, w in zip(wp.waypoints, moved.waypoints.waypoints, strict=True):
        assert (w.behavior, w.domain, w.steps) == (w0.behavior, w0.domain, w0.steps)
        assert float(distance_to_domain(np.asarray(w.roe_m), w.domain, scale)) <= 1e-6
        assert np.sign(w.roe_m[3]) == np.sign(w0.roe_m[3])           # E/I sign kept
    nodes = np.cumsum([w.steps for w in wp.waypoints])
    np.testing.assert_allclose(moved.roe_m[nodes],
                               [w.roe_m for w in moved.waypoints.waypoints], atol=1e-4)
    assert verify(solution_trajectory(moved), truth=False).passed
    # the file form: the trajectory carries the moved waypoints and verifies from JSON
    rep = verify(Trajectory.from_json(solution_trajectory(moved).to_json()), truth=False)
    assert rep.passed, rep.lines()


def test_operator_waypoints_stay_pinned_unless_asked():
    sc = default_scenario()
    op = _wps("operator")
    sol = solve(sc, op, None, SCPSettings(waypoint_regions="learned"))
    assert sol.waypoints == op and max(sol.result.waypoints_moved_m) < 1e-9
    sol = solve(sc, op, None, SCPSettings(waypoint_regions="all"))
    assert sol.status == "converged" and max(sol.result.waypoints_moved_m) > 0.0


def test_a_region_rescues_a_structurally_infeasible_pinned_waypoint():
    """E/I separation 31 m: clear of r_koz = 30 m but not by 3 sigma of the paper's row,
    so the pinned problem is infeasible before any solve; its region (v in 30-70 m) holds
    safe points, and the optimizer moves the waypoint there."""
    sc = default_scenario().model_copy(update={"x0_roe_m": [0.0, 150.0, 0.0, 45.0, 0.0, 45.0],
                                               "mission": None, "intent": None})
    wp = Waypoints.model_validate({"dt_s": 900.0, "source": "heuristic", "waypoints": [
        {"behavior": "drift_minus_v", "domain": "a", "roe_m": [0, 0, 0, 31, 0, 31],
         "steps": 25}]})
    paper = SCPSettings(safety_model="paper", waypoint_regions="none")
    pinned = solve(sc, wp, None, paper)
    assert pinned.status == "infeasible" and "structurally infeasible" in pinned.result.diagnosis
    moved = solve(sc, wp, None, SCPSettings(safety_model="paper", waypoint_regions="learned"))
    assert moved.status == "converged"
    v = moved.waypoints.waypoints[0].roe_m[3]
    assert 31.0 < v <= 70.0
    assert verify(solution_trajectory(moved), truth=False).passed


def test_the_intent_chooses_between_the_moved_and_the_pinned_plan():
    """Moving waypoints lowers the fuel the optimizer minimises; the stage solver keeps
    the pinned plan when the intent ranks a metric it costs first (here the margin)."""
    from intentguide.decision.select import scored, strict_best
    from intentguide.metrics.trajectory import measure
    from intentguide.pipeline import SCPStageSolver

    sc = default_scenario()
    wp = _wps()
    sol = solve(sc, wp, None, SCPSettings())
    alt = sol.pinned()
    assert alt is not None and alt.waypoints == wp and sol.waypoints != wp
    moved, pinned = measure(sol), measure(alt)
    assert moved.metrics["fuel_mps"] < pinned.metrics["fuel_mps"]
    for intent in (["fuel", "time", "observation", "safety_margin"],
                   ["safety_margin", "fuel", "time", "observation"],
                   ["observation", "safety_margin", "fuel", "time"]):
        got = SCPStageSolver().solve(sc.model_copy(update={"intent": intent}), wp, None)
        want = [moved, pinned][strict_best(scored([moved, pinned]), intent)]
        assert got.metrics == want.metrics


def test_operator_waypoints_off_the_box_are_solved_with_a_warning(tmp_path):
    """dey != diy (the paper's own code samples them independently): an operator's
    waypoint outside Table 1's box is solved where it is, pinned, and the CLI and the API
    say so on one warning line each; a stage never produces one."""
    import json

    from typer.testing import CliRunner

    from intentguide.cli import app
    from intentguide.schemas import dump
    from intentguide.serve.service import solve as api_solve

    wp = dump(_wps("operator"))
    wp["waypoints"][0]["roe_m"] = [0.0, 0.0, 0.0, 45.0, 0.0, 52.0]
    f = tmp_path / "wp.json"
    f.write_text(json.dumps(wp))
    out = tmp_path / "t.json"
    res = CliRunner().invoke(app, ["solve", "--scenario", "default", "--waypoints", str(f),
                                   "--out", str(out)])
    assert res.exit_code in (0, 3), res.stderr
    lines = [ln for ln in res.stderr.splitlines() if ln.startswith("warning:")]
    assert len(lines) == 1 and "waypoints.waypoints[0].roe_m lies 4.95 m from domain 'a'" \
        in lines[0]
    traj = json.loads(out.read_text())
    assert traj["waypoints"]["waypoints"][0]["roe_m"][5] == 52.0     # pinned where given
    ans = api_solve({"scenario": "default", "waypoints": wp})
    assert ans["warnings"] == lines
