"""The part of a domain of Table 1 that lies in the keep-out zone (safety.start.
domain_overlaps), against the geometry of an E/I-vector separation: with dey = diy = v
the radial-normal section of the relative orbit is a circle of radius |v| and the
along-track offset dlambda - 2 v cos u passes through zero, so (near-circular, J2 over one
orbit aside) a domain-a state comes within exactly |v| of the chief: the part |v| < r_koz
enters the sphere, a quarter of the box at r_koz >= 40 m (Table 1 scaled by r_koz / 40 m).
`describe` names that part, and so does the refusal of a waypoint there."""

from __future__ import annotations

import json

import numpy as np
import pytest

from intentguide.safety.start import scenario_domain_overlaps
from intentguide.schemas import Plan, Waypoints, default_scenario
from intentguide.scp.api import solve
from intentguide.serve.service import describe

V_TOL_M = 0.05        # J2 over one orbit and the grid interpolation (measured < 0.02 m)
FRACTION_TOL = 0.01   # the 101-point |v| grid counts its edge row


@pytest.mark.parametrize("r_koz", [40.0, 60.0, 100.0])
def test_domain_a_below_r_koz_enters_the_sphere(r_koz):
    sc = default_scenario().model_copy(update={"r_koz_m": r_koz})
    parts = scenario_domain_overlaps(sc)
    scale = r_koz / 40.0
    a = parts["a"]
    assert a is not None
    assert a.v_m[0] == pytest.approx(30.0 * scale)
    assert a.v_m[1] == pytest.approx(r_koz, abs=V_TOL_M)
    assert a.dlambda_m == pytest.approx((-5.0 * scale, 5.0 * scale))
    assert a.fraction == pytest.approx((r_koz - 30 * scale) / (40 * scale), abs=FRACTION_TOL)
    assert all(parts[d] is None for d in "bcde")  # |dlambda| >= 100 s m keeps them clear


def test_no_part_inside_a_small_sphere():
    sc = default_scenario().model_copy(update={"r_koz_m": 20.0})
    assert all(v is None for v in scenario_domain_overlaps(sc).values())


def _scenario_100m():
    return default_scenario().model_copy(update={"r_koz_m": 100.0,
                                                 "x0_roe_m": [0, 450, 0, 125, 0, 125]})


def test_a_waypoint_there_is_refused_naming_the_part():
    sc = _scenario_100m()
    plan = Plan.model_validate({"schema": "intentguide.plan/1", "reasoning": "", "tf_s": 45900,
                                "b_seq": ["drift_minus_v", "station_keeping", "drift_plus_v"],
                                "source": "operator"})
    wps = Waypoints.model_validate({"schema": "intentguide.waypoints/1", "dt_s": 900.0,
                                    "source": "operator", "waypoints": [
        {"behavior": "drift_minus_v", "domain": "a", "roe_m": [0, 0, 0, 80, 0, 80], "steps": 15},
        {"behavior": "station_keeping", "domain": "a", "roe_m": [0, 0, 0, 120, 0, 120],
         "steps": 21},
        {"behavior": "drift_plus_v", "domain": "b", "roe_m": [0, 400, 0, 125, 0, 125],
         "steps": 15}]})
    sol = solve(sc, wps, plan)
    assert sol.result.status == "infeasible"
    diag = sol.result.diagnosis
    # waypoint 1 (|v| = 80 m) is named with the part; waypoint 2 (|v| = 120 m) is not refused
    assert "pinned by waypoint 1" in diag and "pinned by waypoint 2" not in diag
    assert ("the waypoint lies in the part of domain a whose free drift enters the keep-out "
            "zone: |v| 75 to 100 m, dlambda -12.5 to 12.5 m: 25 % of the box") in diag


def test_describe_names_the_part(tmp_path):
    from typer.testing import CliRunner

    from intentguide.cli import app

    f = tmp_path / "sc.json"
    f.write_text(json.dumps(_scenario_100m().model_dump(mode="json", by_alias=True,
                                                        exclude_none=True)))
    res = CliRunner().invoke(app, ["describe", "--scenario", str(f), "--json"],
                             catch_exceptions=False)
    assert res.exit_code == 0, res.stderr
    rec = json.loads(res.stdout)
    a = next(d for d in rec["domains"] if d["name"] == "a")
    assert a["keep_out"]["v_m"] == pytest.approx([75.0, 100.0], abs=V_TOL_M)
    assert [d["keep_out"] for d in rec["domains"] if d["name"] != "a"] == [None] * 4
    assert rec["keep_out"] == ["domain a: its part |v| 75 to 100 m, dlambda -12.5 to 12.5 m: "
                               "25 % of the box drifts into the keep-out zone within one "
                               "orbit: no passively safe waypoint there"]
    text = CliRunner().invoke(app, ["describe", "--scenario", str(f)]).stdout
    assert "partly" in text and "no passively safe waypoint there" in " ".join(text.split())
    api = describe({"scenario": json.loads(f.read_text())})
    got = {d["name"]: d["keep_out"] for d in api["domains"]}
    assert got["a"]["text"] == rec["keep_out"][0] and got["b"] is None
    np.testing.assert_allclose(got["a"]["v_m"], a["keep_out"]["v_m"])
