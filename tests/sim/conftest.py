"""The plans the closed-loop tests fly: a short plan of the default scenario (18 steps, the
default plan's behaviours and domains, moving waypoints, missed burns certified) solved
once per session by the `solve` verb, and the default plan of `plan` for the slow tests."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import pytest
from typer.testing import CliRunner

from intentguide.cli import app
from intentguide.scp.trajectory import Trajectory
from intentguide.sim import flown_plan

SHORT_WAYPOINTS = {"schema": "intentguide.waypoints/1", "dt_s": 900.0, "source": "heuristic",
                   "waypoints": [
                       {"behavior": "drift_minus_v", "domain": "a",
                        "roe_m": [0.0, 5.0, 0.0, 50.0, 0.0, 50.0], "steps": 7},
                       {"behavior": "station_keeping", "domain": "a",
                        "roe_m": [0.0, 5.0, 0.0, 50.0, 0.0, 50.0], "steps": 4},
                       {"behavior": "drift_plus_v", "domain": "b",
                        "roe_m": [0.0, 100.0, 0.0, 50.0, 0.0, 50.0], "steps": 7}]}


def _invoke(*args: str) -> None:
    res = CliRunner().invoke(app, list(args), catch_exceptions=False)
    assert res.exit_code == 0, res.stdout + res.stderr


@pytest.fixture(scope="session")
def plan_dir(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A folder holding the short plan's trajectory.json (all `simulate` reads)."""
    out = tmp_path_factory.mktemp("sim") / "short"
    out.mkdir()
    wps = out / "waypoints.json"
    wps.write_text(json.dumps(SHORT_WAYPOINTS))
    _invoke("solve", "--scenario", "default", "--waypoints", str(wps), "--out",
            str(out / "trajectory.json"), "--waypoint-regions", "learned",
            "--missed-burn-safe")
    return out


@pytest.fixture(scope="session")
def default_plan_dir(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """`plan --scenario default --missed-burn-safe` (one proposal), for the slow tests."""
    out = tmp_path_factory.mktemp("sim") / "default"
    _invoke("plan", "--scenario", "default", "--out", str(out), "--search", "1", "--mc", "0",
            "--no-verify", "--missed-burn-safe")
    return out


@pytest.fixture(scope="session")
def trajectory(plan_dir: Path) -> dict[str, Any]:
    return json.loads((plan_dir / "trajectory.json").read_text())


@pytest.fixture(scope="session")
def flown(trajectory: dict[str, Any]):
    """The short plan, its mean -> osculating offsets prepared once for every node a run
    can reach (safe modes included)."""
    f = flown_plan(Trajectory.from_json(trajectory))
    return f.prepare()
