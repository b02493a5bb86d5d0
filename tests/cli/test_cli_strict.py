"""Files are read with strict JSON types: a string or a boolean for a number, a fractional
(or float-valued) integer, a tf_s off the step grid, and pathologically nested JSON are each
one line on stderr naming the field, exit code 2 and no output file."""

from __future__ import annotations

import copy
import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from intentguide.scenario.heuristics import heuristic_plan, heuristic_waypoints
from intentguide.scenario.inputs import load_scenario
from intentguide.schemas import dump

DEEP = "[" * 100_000 + "]" * 100_000
"""100,000 nested arrays: deeper than Python's JSON decoder can recurse."""


@pytest.fixture
def plan_and_waypoints() -> tuple[dict, dict]:
    sc = load_scenario("default")
    rng = np.random.default_rng([0, 0, 1])
    plan = heuristic_plan(sc, rng)
    return dump(plan), dump(heuristic_waypoints(sc, plan, rng))


def _edit(d: dict, path: tuple, value: object) -> dict:
    d = copy.deepcopy(d)
    node = d
    for k in path[:-1]:
        node = node[k]
    node[path[-1]] = value
    return d


SCENARIO_CASES = [
    ("r_koz_string", ("r_koz_m",), "30", "scenario.r_koz_m"),
    ("beta_bool", ("beta",), True, "scenario.beta"),
    ("dt_string", ("dt_s",), "900", "scenario.dt_s"),
    ("e_string", ("chief", "e"), "0.0005581", "scenario.chief.e"),
    ("x0_string", ("x0_roe_m", 1), "180", "scenario.x0_roe_m[1]"),
    ("x0_bool", ("x0_roe_m", 0), False, "scenario.x0_roe_m[0]"),
    ("mission_number", ("mission",), 3, "scenario.mission"),
]


@pytest.mark.parametrize(("name", "path", "value", "field"), SCENARIO_CASES,
                         ids=[c[0] for c in SCENARIO_CASES])
def test_scenario_types_are_strict(cli, write_json, scenario_dict, out_dir, assert_bad_input,
                                   name, path, value, field):
    sc = write_json("bad.scenario.json", _edit(scenario_dict, path, value))
    res = cli("propagate", "--scenario", sc, "--steps", 2, "--out", out_dir / "t.json")
    assert_bad_input(res, field, out_dir)


def test_json_integers_are_numbers(cli, write_json, scenario_dict, out_dir):
    """A JSON integer where a float is meant is a number (30 for r_koz_m)."""
    d = _edit(_edit(scenario_dict, ("r_koz_m",), 30), ("x0_roe_m",), [0, 180, 0, 50, 0, 50])
    res = cli("propagate", "--scenario", write_json("int.scenario.json", d), "--steps", 2,
              "--out", out_dir / "t.json")
    assert res.exit_code == 0, res.stderr
    assert json.loads((out_dir / "t.json").read_text())["scenario"]["r_koz_m"] == 30.0


@pytest.mark.parametrize(("value", "field"), [
    (2.5, "waypoints.waypoints[0].steps"),
    (2.0, "waypoints.waypoints[0].steps"),
    ("3", "waypoints.waypoints[0].steps"),
    (True, "waypoints.waypoints[0].steps"),
])
def test_waypoint_steps_are_integers(cli, write_json, out_dir, assert_bad_input,
                                     plan_and_waypoints, value, field):
    _, wps = plan_and_waypoints
    bad = write_json("bad.waypoints.json", _edit(wps, ("waypoints", 0, "steps"), value))
    res = cli("solve", "--scenario", "default", "--waypoints", bad, "--out",
              out_dir / "t.json")
    assert_bad_input(res, field, out_dir)


def test_waypoint_roe_strings(cli, write_json, out_dir, assert_bad_input, plan_and_waypoints):
    _, wps = plan_and_waypoints
    bad = write_json("bad.waypoints.json", _edit(wps, ("waypoints", 0, "roe_m", 3), "50"))
    res = cli("solve", "--scenario", "default", "--waypoints", bad, "--out",
              out_dir / "t.json")
    assert_bad_input(res, "waypoints.waypoints[0].roe_m[3]", out_dir)


@pytest.mark.parametrize("kind", ["string", "off_grid", "off_grid_small"])
def test_plan_tf_s(cli, write_json, out_dir, assert_bad_input, plan_and_waypoints, kind):
    plan, wps = plan_and_waypoints
    tf = plan["tf_s"]
    value = {"string": str(tf), "off_grid": tf + 450.0, "off_grid_small": tf + 1.0}[kind]
    bad = write_json("bad.plan.json", _edit(plan, ("tf_s",), value))
    res = cli("solve", "--scenario", "default", "--waypoints",
              write_json("ok.waypoints.json", wps), "--plan", bad, "--out", out_dir / "t.json")
    line = assert_bad_input(res, "plan.tf_s", out_dir)
    if kind != "string":
        assert "whole number of steps" in line


def test_plan_tf_s_on_grid_is_accepted(cli, write_json, out_dir, plan_and_waypoints):
    """The same files with an integer-valued JSON tf_s solve (exit 0 or a status code)."""
    plan, wps = plan_and_waypoints
    res = cli("solve", "--scenario", "default", "--waypoints",
              write_json("ok.waypoints.json", wps), "--plan",
              write_json("ok.plan.json", _edit(plan, ("tf_s",), int(plan["tf_s"]))),
              "--out", out_dir / "t.json")
    assert res.exit_code != 2, res.stderr
    assert (out_dir / "t.json").exists()


def test_dv_file_is_strict(cli, write_json, out_dir, assert_bad_input):
    bad = write_json("dv.json", {"dv_rtn_mps": [[0.0, "0.01", 0.0], [0.0, 0.0, 0.0]]})
    res = cli("propagate", "--scenario", "default", "--dv", bad, "--out", out_dir / "t.json")
    assert_bad_input(res, "dv.dv_rtn_mps[0][1]", out_dir)


def test_trajectory_file_is_strict(cli, write_json, out_dir, assert_bad_input, tmp_path):
    good = tmp_path / "good.json"
    assert cli("propagate", "--scenario", "default", "--steps", 3, "--out",
               good).exit_code == 0
    d = json.loads(good.read_text())
    d["scenario"]["r_koz_m"] = "30"
    res = cli("plot", write_json("bad.trajectory.json", d), "--out", out_dir / "t.png")
    assert_bad_input(res, "trajectory.scenario.r_koz_m", out_dir)


@pytest.mark.parametrize("which", ["scenario", "waypoints", "plan", "dv"])
def test_deeply_nested_json(cli, write_json, out_dir, assert_bad_input, plan_and_waypoints,
                            which):
    deep = write_json("deep.json", DEEP)
    args = {"scenario": ("propagate", "--scenario", deep),
            "dv": ("propagate", "--scenario", "default", "--dv", deep),
            "waypoints": ("solve", "--scenario", "default", "--waypoints", deep),
            "plan": ("solve", "--scenario", "default", "--waypoints",
                     write_json("ok.waypoints.json", plan_and_waypoints[1]), "--plan", deep)}
    res = cli(*args[which], "--out", out_dir / "t.json")
    field = "--plan" if which == "plan" else which  # the CLI names the flag of that file
    assert "nested too deeply" in assert_bad_input(res, field, out_dir)


def test_deeply_nested_json_console_script(tmp_path, out_dir):
    """As a user runs it: the installed script, one line, exit 2, no traceback."""
    deep = tmp_path / "deep.json"
    deep.write_text(DEEP)
    exe = Path(sys.executable).with_name("intentguide")
    res = subprocess.run([str(exe), "propagate", "--scenario", str(deep), "--out",
                          str(out_dir / "t.json")], capture_output=True, text=True, timeout=60)
    assert res.returncode == 2, res.stderr[-500:]
    assert res.stderr.count("\n") == 1 and res.stderr.startswith("error: scenario:")
    assert list(out_dir.iterdir()) == []


@pytest.mark.parametrize("which", ["scenario", "scenario_new_form", "plan", "waypoints",
                                   "trajectory"])
def test_a_file_without_its_schema_key_is_bad_input(cli, write_json, scenario_dict, out_dir,
                                                    assert_bad_input, plan_and_waypoints,
                                                    which):
    """Every file names its format in `schema` (docs/FORMATS.md): a file without it is
    refused naming FILE.schema and the expected value, whichever verb reads it."""
    plan, wps = plan_and_waypoints
    strip = lambda d: {k: v for k, v in d.items() if k != "schema"}  # noqa: E731
    if which == "trajectory":
        good = out_dir.parent / "good.json"
        assert cli("propagate", "--scenario", "default", "--steps", 2, "--out",
                   good).exit_code == 0
        traj = write_json("t.json", strip(json.loads(good.read_text())))
        res = cli("verify", traj, "--mc", 0, "--out", out_dir / "rep")
    elif which.startswith("scenario"):
        sc = strip(scenario_dict)
        if which == "scenario_new_form":
            sc["chief"] = {"form": "mean", **sc["chief"]}
        res = cli("propagate", "--scenario", write_json("s.json", sc), "--steps", 2, "--out",
                  out_dir / "t.json")
    else:
        files = {"plan": plan, "waypoints": wps}
        files[which] = strip(files[which])
        res = cli("solve", "--scenario", "default", "--plan", write_json("p.json",
                  files["plan"]), "--waypoints", write_json("w.json", files["waypoints"]),
                  "--out", out_dir / "t.json")
    fmt = "scenario" if which.startswith("scenario") else which
    line = assert_bad_input(res, f"{fmt}.schema", out_dir)
    assert f"intentguide.{fmt}/1" in line


@pytest.mark.parametrize(("edit", "field"), [
    (('"r_koz_m": 30.0', '"r_koz_m": 30.0, "r_koz_m": 40.0'), "scenario.r_koz_m"),
    (('"e": 0.0005581', '"e": 0.0005581, "e": 0.1'), "scenario.chief.e"),
    (('"schema": "intentguide.scenario/1"', '"schema": "intentguide.scenario/1", '
      '"schema": "intentguide.scenario/1"'), "scenario.schema"),
])
def test_a_repeated_key_is_bad_input(cli, write_json, scenario_dict, out_dir,
                                     assert_bad_input, edit, field):
    """JSON readers keep the last of two equal keys silently; a file with one is refused,
    naming the key's path."""
    text = json.dumps(scenario_dict)
    assert edit[0] in text
    path = write_json("dup.json", text.replace(edit[0], edit[1], 1))
    res = cli("propagate", "--scenario", path, "--steps", 2, "--out", out_dir / "t.json")
    assert "appears twice" in assert_bad_input(res, field, out_dir)


def test_nesting_beyond_the_limit_is_bad_input(cli, write_json, scenario_dict, out_dir,
                                               assert_bad_input):
    """Deep but decodable (200 levels, within the decoder's stack): refused by the depth
    limit before any model sees it."""
    from intentguide.schemas import MAX_JSON_DEPTH

    text = json.dumps({**scenario_dict, "input": {"pad": "@"}})
    text = text.replace('"@"', "[" * 200 + "]" * 200)
    res = cli("propagate", "--scenario", write_json("deep200.json", text), "--out",
              out_dir / "t.json")
    line = assert_bad_input(res, "scenario", out_dir)
    assert "nested too deeply" in line and str(MAX_JSON_DEPTH) in line
