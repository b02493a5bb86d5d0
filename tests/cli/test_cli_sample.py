"""`intentguide sample` (seeded scenarios, heuristic plans and waypoints) and `metrics`."""

from __future__ import annotations

import json

import pytest

from intentguide.scenario.admissibility import check_waypoints
from intentguide.scenario.sampling import sample_scenario
from intentguide.schemas import Plan, Scenario, Waypoints, dump, read_model


def _files(d):
    return {p.name: p.read_bytes() for p in sorted(d.iterdir())}


def test_sample_deterministic(cli, tmp_path):
    a, b = tmp_path / "a", tmp_path / "b"
    for d in (a, b):
        res = cli("sample", "--seed", 11, "--count", 4, "--out", d, "--with-heuristics")
        assert res.exit_code == 0, res.stderr
    fa = _files(a)
    assert fa == _files(b)
    names = [f"{i:05d}.{kind}.json" for i in range(4) for kind in ("scenario", "plan",
                                                                   "waypoints")]
    assert sorted(fa) == sorted(names + ["index.jsonl"])
    rows = [json.loads(line) for line in (a / "index.jsonl").read_text().splitlines()]
    assert [r["index"] for r in rows] == [0, 1, 2, 3]
    for i, r in enumerate(rows):
        assert r["seed"] == 11 and len(r["files"]) == 3
        assert {"mission", "x0_domain", "intent"} <= set(r)
        sc = read_model(a / r["files"][0], Scenario, "scenario")
        assert dump(sc) == dump(sample_scenario(11, i))  # case i depends on (seed, i) only
        assert sc.mission == r["mission"] and sc.intent == r["intent"]
        plan = read_model(a / r["files"][1], Plan, "plan")
        wps = read_model(a / r["files"][2], Waypoints, "waypoints")
        check_waypoints(sc, plan, wps)  # the heuristic output is admissible


def test_sample_other_seed_and_mission(cli, tmp_path):
    res = cli("sample", "--seed", 12, "--count", 3, "--out", tmp_path / "c", "--mission",
              "flyby")
    assert res.exit_code == 0, res.stderr
    c = _files(tmp_path / "c")
    assert sorted(c) == ["00000.scenario.json", "00001.scenario.json",
                         "00002.scenario.json", "index.jsonl"]
    rows = [json.loads(line) for line in c["index.jsonl"].decode().splitlines()]
    assert {r["mission"] for r in rows} == {"flyby"}


def test_sample_refuses_non_empty_dir(cli, tmp_path, assert_bad_input):
    d = tmp_path / "cases"
    assert cli("sample", "--seed", 1, "--count", 2, "--out", d).exit_code == 0
    before = _files(d)
    res = cli("sample", "--seed", 2, "--count", 1, "--out", d)
    assert res.exit_code == 2 and len(res.stderr.splitlines()) == 1
    assert res.stderr.startswith("error: --out") and "--force" in res.stderr
    assert _files(d) == before
    # --force replaces the earlier cases (and keeps files that are not the verb's own)
    (d / "notes.txt").write_text("mine")
    res = cli("sample", "--seed", 2, "--count", 1, "--out", d, "--force")
    assert res.exit_code == 0, res.stderr
    assert sorted(_files(d)) == ["00000.scenario.json", "index.jsonl", "notes.txt"]


@pytest.mark.parametrize(("args", "field"), [
    (["--seed", -1, "--count", 2], "--seed"),
    (["--seed", 1, "--count", 0], "--count"),
    (["--seed", 1, "--count", 2, "--mission", "rendezvous"], "--mission"),
])
def test_sample_bad_input(cli, tmp_path, assert_bad_input, args, field):
    empty = tmp_path / "empty"
    empty.mkdir()
    res = cli("sample", *args, "--out", empty / "cases")
    assert_bad_input(res, field, empty)


def test_metrics_recomputed_equal_stored(cli, out_dir):
    out = out_dir / "t.json"
    assert cli("propagate", "--scenario", "default", "--steps", 30, "--out", out).exit_code == 0
    stored = json.loads(out.read_text())["metrics"]
    res = cli("metrics", out, "--json")
    assert res.exit_code == 0, res.stderr
    got = json.loads(res.stdout)
    assert (got.pop("burns"), got.pop("min_impulse_mps")) == (0, 1e-6)  # free drift
    assert got == pytest.approx(stored, rel=1e-12, abs=1e-12)
    res = cli("metrics", out)
    assert res.exit_code == 0 and "safety_margin_m" in res.stdout


def test_metrics_bad_trajectory(cli, write_json, out_dir, assert_bad_input):
    out = out_dir / "t.json"
    assert cli("propagate", "--scenario", "default", "--out", out).exit_code == 0
    traj = json.loads(out.read_text())
    out.unlink()
    traj["roe_m"] = traj["roe_m"][:-1]
    bad = write_json("bad.traj.json", traj)
    assert_bad_input(cli("metrics", bad), "trajectory.roe_m", out_dir)
    traj["schema"] = "intentguide.scenario/1"
    bad = write_json("bad2.traj.json", traj)
    assert_bad_input(cli("metrics", bad), "trajectory.schema", out_dir)
