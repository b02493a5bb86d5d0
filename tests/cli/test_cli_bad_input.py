"""The bad-input rule of interfaces.md: one line on stderr naming the field, exit code 2,
no output file and no partial file, for every verb that reads a scenario."""

from __future__ import annotations

import copy
import json
import subprocess
import sys
from pathlib import Path

import pytest

from intentguide.scenario.heuristics import heuristic_plan, heuristic_waypoints
from intentguide.scenario.inputs import load_scenario
from intentguide.schemas import Scenario as ScenarioModel
from intentguide.schemas import dump, parse_model


def _set(d: dict, path: str, value: object) -> dict:
    d = copy.deepcopy(d)
    *head, last = path.split(".")
    node = d
    for k in head:
        node = node[k]
    node[last] = value
    return d


# (case id, edit of the default scenario (or raw text), field the error line must name)
SCENARIO_CASES = [
    ("unparsable", "{not json", "scenario"),
    ("not_an_object", "[1, 2, 3]", "scenario"),
    ("wrong_schema", ("schema", "intentguide.scenario/2"), "scenario.schema"),
    ("missing_field", ("r_koz_m", None), "scenario.r_koz_m"),
    ("nan_text", "NaN", "scenario.chief.e"),
    ("e_is_one", ("chief.e", 1.0), "scenario.chief.e"),
    ("e_above_one", ("chief.e", 1.5), "scenario.chief.e"),
    ("e_negative", ("chief.e", -0.1), "scenario.chief.e"),
    ("r_koz_zero", ("r_koz_m", 0.0), "scenario.r_koz_m"),
    ("r_koz_negative", ("r_koz_m", -5.0), "scenario.r_koz_m"),
    ("a_below_earth", ("chief.a_m", 6.0e6), "scenario.chief.a_m"),
    ("a_below_min_altitude", ("chief.a_m", 6.45e6), "scenario.chief.a_m"),  # 72 km up
    ("perigee_below_surface", ("chief.e", 0.1), "scenario.chief.e"),  # 314 km below
    ("perigee_below_min_altitude", ("chief.e", 0.05), "scenario.chief.e"),  # 23 km up
    ("x0_length_5", ("x0_roe_m", [0.0, 180.0, 0.0, 50.0, 0.0]), "scenario.x0_roe_m"),
    ("x0_length_7", ("x0_roe_m", [0.0] * 7), "scenario.x0_roe_m"),
    ("x0_not_number", ("x0_roe_m", [0.0, "far", 0.0, 50.0, 0.0, 50.0]),
     "scenario.x0_roe_m[1]"),
    ("unknown_mission", ("mission", "rendezvous"), "scenario.mission"),
    ("bad_intent", ("intent", ["fuel", "fuel", "time", "observation"]), "scenario.intent"),
    ("unknown_key", ("colour", "red"), "scenario"),
]


def _scenario_text(case: object, base: dict) -> str:
    if case == "NaN":  # a NaN literal, which JSON itself does not allow
        return json.dumps(base).replace('"e": 0.0005581', '"e": NaN')
    if isinstance(case, str):
        return case
    key, value = case
    if value is None:
        d = copy.deepcopy(base)
        del d[key]
        return json.dumps(d)
    return json.dumps(_set(base, key, value))


@pytest.fixture
def valid_waypoints(write_json, scenario_dict):
    import numpy as np

    sc = parse_model(scenario_dict, ScenarioModel, "scenario")
    rng = np.random.default_rng([0, 0, 1])
    plan = heuristic_plan(sc, rng)
    return write_json("ok.plan.json", dump(plan)), write_json(
        "ok.waypoints.json", dump(heuristic_waypoints(sc, plan, rng)))


@pytest.mark.parametrize("verb", ["propagate", "solve"])
@pytest.mark.parametrize(("name", "case", "field"), SCENARIO_CASES,
                         ids=[c[0] for c in SCENARIO_CASES])
def test_bad_scenario(cli, write_json, scenario_dict, out_dir, assert_bad_input,
                      valid_waypoints, verb, name, case, field):
    text = _scenario_text(case, scenario_dict)
    if name == "nan_text":
        assert "NaN" in text
    path = write_json(f"{name}.scenario.json", text)
    args = [verb, "--scenario", path, "--out", out_dir / "t.json", "--plot", out_dir / "t.png"]
    if verb == "solve":
        args += ["--waypoints", valid_waypoints[1], "--plan", valid_waypoints[0]]
    line = assert_bad_input(cli(*args), field, out_dir)
    if name == "nan_text":
        assert "finite" in line


def test_nan_names_the_field(cli, write_json, scenario_dict, out_dir, assert_bad_input):
    path = write_json("nan.scenario.json", _scenario_text("NaN", scenario_dict))
    assert_bad_input(cli("propagate", "--scenario", path, "--out", out_dir / "t.json"),
                     "scenario.chief.e", out_dir)


def test_impossible_orbit_is_not_planned(cli, write_json, scenario_dict, out_dir,
                                        assert_bad_input):
    """The default chief with e = 0.1 (perigee 314 km below the surface): `plan` refuses
    it in one line naming the field, before any stage runs."""
    path = write_json("e01.scenario.json", _set(scenario_dict, "chief.e", 0.1))
    line = assert_bad_input(cli("plan", "--scenario", path, "--out", out_dir / "p",
                                "--reasoning", "heuristic", "--waypointer", "heuristic"),
                            "scenario.chief.e", out_dir)
    assert "perigee" in line and "100 km" in line


def test_missing_scenario_file(cli, tmp_path, out_dir, assert_bad_input):
    res = cli("propagate", "--scenario", tmp_path / "nope.json", "--out", out_dir / "t.json")
    assert "cannot read" in assert_bad_input(res, "scenario", out_dir)


def test_console_script_bad_input(tmp_path, out_dir):
    """The installed `intentguide` script, as a user runs it."""
    bad = tmp_path / "bad.json"
    bad.write_text('{"schema": "intentguide.scenario/1"}')
    exe = Path(sys.executable).with_name("intentguide")
    res = subprocess.run([str(exe), "propagate", "--scenario", str(bad), "--out",
                          str(out_dir / "t.json")], capture_output=True, text=True, timeout=60)
    assert res.returncode == 2
    assert res.stderr.count("\n") == 1 and res.stderr.startswith("error: scenario.")
    assert list(out_dir.iterdir()) == []


# --- plan / waypoints files ----------------------------------------------------------
def _edit_wps(path: Path, k: int, key: str, value: object) -> dict:
    d = json.loads(path.read_text())
    d["waypoints"][k][key] = value
    return d


@pytest.mark.parametrize("with_plan", [True, False])
@pytest.mark.parametrize(("key", "value", "field"), [
    ("behavior", "teleport", "waypoints.waypoints[0].behavior"),
    ("domain", "z", "waypoints.waypoints[0].domain"),
    ("roe_m", [0.0, 1.0, 2.0], "waypoints.waypoints[0].roe_m"),
    ("steps", 0, "waypoints.waypoints[0].steps"),
])
def test_bad_waypoints(cli, write_json, out_dir, assert_bad_input, valid_waypoints,
                       with_plan, key, value, field):
    plan, wps = valid_waypoints
    bad = write_json("bad.waypoints.json", _edit_wps(wps, 0, key, value))
    args = ["solve", "--scenario", "default", "--waypoints", bad, "--out", out_dir / "t.json"]
    if with_plan:
        args += ["--plan", plan]
    assert_bad_input(cli(*args), field, out_dir)


def test_waypoints_outside_their_domain_are_solved_with_a_warning(cli, write_json, out_dir,
                                                                   valid_waypoints):
    """An operator's waypoint outside its domain's box is not refused: solved where it is
    (pinned), with one warning line naming the field."""
    d = json.loads(valid_waypoints[1].read_text())
    d["waypoints"][0]["roe_m"] = [0.0, 0.0, 0.0, 500.0, 0.0, 500.0]
    far = write_json("far.waypoints.json", d)
    res = cli("solve", "--scenario", "default", "--waypoints", far, "--out", out_dir / "t.json")
    assert res.exit_code in (0, 3), res.stderr
    assert "warning: waypoints.waypoints[0].roe_m lies" in res.stderr
    traj = json.loads((out_dir / "t.json").read_text())
    assert traj["waypoints"]["waypoints"][0]["roe_m"][3] == 500.0


def test_waypoints_dt_mismatch(cli, write_json, out_dir, assert_bad_input, valid_waypoints):
    d = json.loads(valid_waypoints[1].read_text())
    d["dt_s"] = 600.0
    bad = write_json("dt.waypoints.json", d)
    res = cli("solve", "--scenario", "default", "--waypoints", bad, "--out", out_dir / "t.json")
    assert_bad_input(res, "waypoints.dt_s", out_dir)


@pytest.mark.parametrize(("edit", "field"), [
    ({"b_seq": ["teleport"]}, "plan.b_seq[0]"),
    ({"b_seq": []}, "plan.b_seq"),
    ({"schema": "intentguide.plan/0"}, "plan.schema"),
    ({"tf_s": -900.0}, "plan.tf_s"),
    ({"tf_s": 900.0}, "plan.tf_s"),                 # N = 1: outside the phase windows
    ({"b_seq": ["ducking_plus_v"]}, "plan.b_seq[0]"),  # not an edge from x0's domain
])
def test_bad_plan(cli, write_json, out_dir, assert_bad_input, valid_waypoints, edit, field):
    plan, wps = valid_waypoints
    d = json.loads(plan.read_text())
    d.update(edit)
    bad = write_json("bad.plan.json", d)
    res = cli("solve", "--scenario", "default", "--waypoints", wps, "--plan", bad,
              "--out", out_dir / "t.json")
    assert_bad_input(res, field, out_dir)


def test_waypoints_disagree_with_plan(cli, write_json, out_dir, assert_bad_input,
                                      valid_waypoints):
    plan, wps = valid_waypoints
    d = json.loads(wps.read_text())
    d["waypoints"][0]["steps"] += 1
    bad = write_json("steps.waypoints.json", d)
    res = cli("solve", "--scenario", "default", "--waypoints", bad, "--plan", plan,
              "--out", out_dir / "t.json")
    assert_bad_input(res, "waypoints.waypoints", out_dir)


def test_default_scenario_is_default(scenario_dict):
    assert dump(load_scenario("default")) == scenario_dict


# --- every verb that writes: bad output paths and sizes, checked before any work -------
@pytest.fixture
def a_trajectory(tmp_path):
    """A small propagated trajectory file (outside out_dir)."""
    from typer.testing import CliRunner

    from intentguide.cli import app

    p = tmp_path / "in" / "traj.json"
    res = CliRunner().invoke(app, ["propagate", "--scenario", "default", "--steps", "4",
                                   "--out", str(p)])
    assert res.exit_code == 0, res.stderr
    return p


def _writing_verbs(traj: Path, wps: Path, out: str) -> dict[str, list[str]]:
    """Each verb that writes, with its output flag set to `out` (a file or a folder)."""
    return {
        "propagate": ["propagate", "--scenario", "default", "--out", out],
        "solve": ["solve", "--scenario", "default", "--waypoints", str(wps), "--out", out],
        "plan": ["plan", "--scenario", "default", "--out", out, "--reasoning", "heuristic",
                 "--waypointer", "heuristic", "--search", "1"],
        "sample": ["sample", "--seed", "0", "--count", "2", "--out", out],
        "plot": ["plot", str(traj), "--out", out],
        "verify": ["verify", str(traj), "--mc", "0", "--out", out],
        "export": ["export", str(traj), "--format", "csv", "--out", out],
        "datagen": ["datagen", "--count", "2", "--workers", "1", "--out", out],
        "train-waypointer": ["train-waypointer", "--data", str(traj.parent), "--out", out],
        "evaluate-waypoints": ["evaluate", "waypoints", "--cases", "2", "--out", out],
    }


@pytest.mark.parametrize("where", ["proc", "under_a_file"])
@pytest.mark.parametrize("verb", ["propagate", "solve", "plan", "sample", "plot", "verify",
                                  "export", "datagen", "train-waypointer",
                                  "evaluate-waypoints"])
def test_bad_output_path(cli, tmp_path, out_dir, assert_bad_input, a_trajectory,
                         valid_waypoints, verb, where):
    """`--out /proc/...` and `--out afile/x` where afile is a file: one line naming --out,
    exit 2, nothing written, before any work."""
    afile = out_dir / "afile"
    if where == "proc":
        target = "/proc/intentguide-test/x"
    else:
        afile.write_text("not a folder")
        target = str(afile / "x")
    args = _writing_verbs(a_trajectory, valid_waypoints[1], target)[verb]
    res = cli(*args)
    assert res.exit_code == 2, (res.stdout, res.stderr)
    lines = res.stderr.splitlines()
    assert len(lines) == 1 and lines[0].startswith("error: --out: cannot write"), lines
    assert res.stdout == ""
    assert sorted(p.name for p in out_dir.iterdir()) == (["afile"] if where != "proc" else [])


def test_unwritable_folder(cli, out_dir, assert_bad_input, monkeypatch):
    """A folder where no file can be created (permissions do not stop root, so the probe
    is made to fail as it does for an ordinary user)."""
    import intentguide.cli.common as common

    def denied(*a, **k):
        raise PermissionError(13, "Permission denied")

    monkeypatch.setattr(common.tempfile, "mkstemp", denied)
    res = cli("propagate", "--scenario", "default", "--out", out_dir / "t.json")
    assert "Permission denied" in assert_bad_input(res, "--out", out_dir)


@pytest.mark.parametrize(("args", "field"), [
    (["propagate", "--scenario", "default", "--steps", "100000000"], "--steps"),
    (["propagate", "--scenario", "default", "--steps", "0"], "--steps"),
    (["sample", "--seed", "0", "--count", "10000000000"], "--count"),
    (["sample", "--seed", "0", "--count", "0"], "--count"),
    (["plan", "--scenario", "default", "--drift-orbits", "0"], "--drift-orbits"),
    (["plan", "--scenario", "default", "--drift-orbits", "40"], "--drift-orbits"),
    (["plan", "--scenario", "default", "--mc", "-1"], "--mc"),
    (["plan", "--scenario", "default", "--drift-orbits", "two"], "Invalid value"),
    (["verify", "TRAJ", "--mc", "-5"], "--mc"),
    (["verify", "TRAJ", "--mc-method", "exact"], "--mc-method"),
    # resource limits (intentguide.limits, the API's too): exit 2 before any work
    (["plan", "--scenario", "default", "--mc", "100000000"], "--mc"),
    (["verify", "TRAJ", "--mc", "100000000"], "--mc"),
    (["plan", "--scenario", "default", "--search", "1000"], "--search"),
    (["plan", "--scenario", "default", "--workers", "500"], "--workers"),
    (["export", "TRAJ", "--format", "oem", "--samples-per-step", "1000000"],
     "--samples-per-step"),
    (["datagen", "--count", "2", "--workers", "500"], "--workers"),
    (["evaluate", "e2e", "--cases", "2", "--workers", "500"], "--workers"),
    (["evaluate", "generalisation", "--cases", "2", "--search", "1000"], "--search"),
])
def test_bad_sizes_and_flags(cli, out_dir, assert_bad_input, a_trajectory, args, field):
    args = [str(a_trajectory) if a == "TRAJ" else a for a in args]
    res = cli(*args, "--out", out_dir / "o")
    if field == "Invalid value":  # a usage error of the parser: one line, exit 2 (main())
        assert res.exit_code == 2
        return
    line = assert_bad_input(res, field, out_dir)
    assert "got" in line


def test_resource_limits_are_one_constant_each(cli):
    """The CLI and the API bound the same resources by the same constants, stated in the
    CLI's help."""
    from intentguide import limits
    from intentguide.serve import service

    assert (service.MAX_SEARCH, service.MAX_MC, service.MAX_SAMPLES_PER_STEP) == (
        limits.MAX_SEARCH, limits.MAX_MC, limits.MAX_SAMPLES_PER_STEP)
    plan_help = " ".join(cli("plan", "--help").stdout.split())
    assert f"at most {limits.MAX_SEARCH}" in plan_help
    assert f"at most {limits.MAX_MC}" in plan_help
    assert f"at most {limits.MAX_WORKERS}" in plan_help
    assert f"at most {limits.MAX_MC}" in " ".join(cli("verify", "--help").stdout.split())
    assert f"at most {limits.MAX_SAMPLES_PER_STEP}" in " ".join(
        cli("export", "--help").stdout.split())
    for verb, flag, limit in (("plan", "--search", limits.MAX_SEARCH),
                              ("plan", "--mc", limits.MAX_MC),
                              ("plan", "--workers", limits.MAX_WORKERS)):
        res = cli(verb, "--scenario", "default", "--out", "/nonexistent-dir/o", flag,
                  str(limit + 1))
        assert res.exit_code == 2 and f"at most {limit:,}" in res.stderr


def test_steps_limit_is_in_the_help(cli):
    from intentguide.cli.dynamics import STEPS_MAX
    from intentguide.cli.sample import SAMPLE_COUNT_MAX

    assert f"{STEPS_MAX:,}" in cli("propagate", "--help").stdout
    assert f"{SAMPLE_COUNT_MAX:,}" in cli("sample", "--help").stdout
