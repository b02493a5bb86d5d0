"""`describe`, and `plan` / `solve` on start states from navigation: a perturbed
x0 plans; a far, unsafe or uncappable start is one line, exit 2, no output."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from intentguide.scenario.admissibility import start_sequences
from intentguide.scenario.domains import DOMAIN_BOXES, X0_TOL_M
from intentguide.schemas import default_scenario
from intentguide.vocab import METRICS

PERTURBED_X0 = [0.8, 180.5, -1.1, 49.2, 0.6, 51.3]


def _scenario(scenario_dict, **upd):
    d = dict(scenario_dict)
    d.update(upd)
    return d


def test_describe_default_text(cli):
    res = cli("describe")
    assert res.exit_code == 0, res.stderr
    out = res.stdout
    for name, box in DOMAIN_BOXES.items():
        assert f"[{box.dlambda_m[0]:g}, {box.dlambda_m[1]:g}]" in out
        assert f"│ {name} " in out
    assert "domain 'b' at 0 m" in out and f"x0 tolerance {X0_TOL_M:g} m" in out
    assert "N_max = 100" in out
    assert "drift_minus_v, station_keeping, drift_plus_v" in out
    assert "t_f 40500 to 81000 s" in out


def test_describe_json_matches_the_library(cli, write_json, scenario_dict):
    f = write_json("sc.json", _scenario(scenario_dict, x0_roe_m=PERTURBED_X0))
    res = cli("describe", "--scenario", f, "--json")
    assert res.exit_code == 0, res.stderr
    rec = json.loads(res.stdout)
    assert rec["x0"]["domain"] == "b"
    assert 0 < rec["x0"]["distance_m"] < X0_TOL_M
    assert rec["x0"]["clearance"]["clear"] is True
    sc = default_scenario().model_copy(update={"x0_roe_m": PERTURBED_X0})
    _, specs = start_sequences(sc)
    assert [s["b_seq"] for s in rec["sequences"]] == [list(s.b_seq) for s in specs]
    assert [d["name"] for d in rec["domains"]] == list(DOMAIN_BOXES)


def test_describe_explains_a_start_without_sequences(cli, write_json, scenario_dict):
    f = write_json("sc.json", _scenario(scenario_dict, dt_s=60.0))
    res = cli("describe", "--scenario", f)
    assert res.exit_code == 0
    assert "no admissible sequence: scenario.dt_s: 60 s is too short" in res.stdout


def test_describe_bad_tolerance(cli, out_dir, assert_bad_input):
    assert_bad_input(cli("describe", "--x0-tol-m", "40"), "--x0-tol-m", out_dir)


def test_plan_perturbed_x0(cli, write_json, scenario_dict, tmp_path):
    f = write_json("sc.json", _scenario(scenario_dict, x0_roe_m=PERTURBED_X0))
    out = tmp_path / "run"
    res = cli("plan", "--scenario", f, "--out", out, "--reasoning", "heuristic",
              "--waypointer", "heuristic", "--search", "1", "--mc", "0", "--no-verify",
              "--no-figures")
    assert res.exit_code in (0, 3), res.stderr
    traj = json.loads((out / "trajectory.json").read_text())
    assert traj["roe_m"][0] == PERTURBED_X0


@pytest.mark.parametrize("upd, field, words", [
    ({"x0_roe_m": [8.0, 180, 0, 50, 6.1, 50]}, "scenario.x0_roe_m",
     ["nearest: 'b' at 10.1 m", "tolerance 10 m"]),
    ({"x0_roe_m": [0.0, 100, 0, 40, 0, 40], "koz_semi_axes_rtn_m": [50.0, 50.0, 50.0]},
     "scenario.x0_roe_m", ["unsafe", "44.7 m"]),
    ({"x0_roe_m": [0.0, 100, 0, 40, 0, 40], "r_koz_m": 50.0}, "scenario.x0_roe_m",
     ["scaled x1.25 for the keep-out radius", "nearest: 'b' at 25 m"]),
    ({"dt_s": 60.0}, "scenario.dt_s", ["60 s is too short", "N_max = 100"]),
    ({"chief": {**default_scenario().chief.model_dump(), "a_m": 42164000.0}},
     "scenario.dt_s", ["chief period T = 86164 s", "N_max = 100"]),
])
@pytest.mark.parametrize("reasoning", ["heuristic", "neural"])
def test_plan_refuses_bad_starts(cli, write_json, scenario_dict, out_dir, assert_bad_input,
                                 upd, field, words, reasoning):
    f = write_json("sc.json", _scenario(scenario_dict, **upd))
    line = assert_bad_input(cli("plan", "--scenario", f, "--out", out_dir / "run",
                                "--reasoning", reasoning, "--waypointer", reasoning),
                            field, out_dir)
    for w in words:
        assert w in line, line


def test_solve_refuses_unsafe_start(cli, write_json, scenario_dict, out_dir,
                                    assert_bad_input):
    from intentguide.pipeline import make_reasoner, make_waypointer

    sc = default_scenario().model_copy(update={"x0_roe_m": [0.0, 100, 0, 40, 0, 40]})
    plan = make_reasoner("heuristic").plan(sc, list(METRICS))
    wps = make_waypointer("heuristic").waypoints(sc, plan)
    f = write_json("sc.json", _scenario(scenario_dict, x0_roe_m=[0.0, 100, 0, 40, 0, 40],
                                        r_koz_m=50.0))
    w = write_json("wps.json", wps.model_dump(mode="json", by_alias=True))
    line = assert_bad_input(cli("solve", "--scenario", f, "--waypoints", w, "--out",
                                out_dir / "t.json"), "scenario.x0_roe_m", out_dir)
    assert "r_koz_m = 50 m" in line
    assert np.isfinite(float(line.split("within ")[1].split(" m")[0]))



def _one_line_cases():
    base = json.loads((Path(__file__).resolve().parents[2] / "examples"
                       / "tle_case.json").read_text())
    return [({**base, "epoch_utc": "2300-01-01T00:00:00Z"}, "scenario.epoch_utc"),
            ({**base, "epoch_utc": "1900-01-01T00:00:00Z"}, "scenario.epoch_utc"),
            ({**base, "chief": {"form": "eci", "r_m": [6778137.0, 0, 0],
                                "v_mps": [0, 12000.0, 0]}}, "scenario.chief.v_mps"),
            ({**base, "deputy": {"form": "rtn", "r_m": [0, 100, 0],
                                 "v_mps": [0, 8000.0, 0]}}, "scenario.deputy.v_mps")]


def test_far_epochs_and_hyperbolic_states_warn_nothing(cli, write_json):
    """A TLE far from ERFA's leap-second table and hyperbolic chief/deputy states: one
    error line naming the field, exit 2, and no Python warning on the way (ERFA's
    "dubious year", numpy's overflow), which would print lines of its own."""
    import warnings

    for k, (doc, field) in enumerate(_one_line_cases()):
        with warnings.catch_warnings(record=True) as seen:
            warnings.simplefilter("always")
            res = cli("describe", "--scenario", write_json(f"s{k}.json", doc))
        assert res.exit_code == 2 and [str(w.message) for w in seen] == [], field
        assert res.stderr.count("\n") == 1 and res.stderr.startswith(f"error: {field}: ")
        if field == "scenario.epoch_utc":
            assert "UTC - TAI is known only from 1960" in res.stderr


@pytest.mark.slow
def test_far_epochs_and_hyperbolic_states_are_one_line(tmp_path):
    """The same through the console script in fresh interpreters, Python's default warning
    filters in force (the CLI runner inside pytest records warnings instead)."""
    import os
    import subprocess
    import sys

    for k, (doc, field) in enumerate(_one_line_cases()):
        f = tmp_path / f"s{k}.json"
        f.write_text(json.dumps(doc))
        res = subprocess.run([sys.executable, "-c", "from intentguide.cli import main; main()",
                              "describe", "--scenario", str(f)], capture_output=True,
                             text=True, timeout=120, env={**os.environ, "PYTHONWARNINGS": ""})
        assert res.returncode == 2, res.stderr
        assert res.stderr.count("\n") == 1 and res.stderr.startswith(f"error: {field}: ")
