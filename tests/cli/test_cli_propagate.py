"""`intentguide propagate`: the linear J2 model, --dv impulses, --truth and --plot."""

from __future__ import annotations

import json

import numpy as np
import pytest

from intentguide.astro.stm import propagate_linear
from intentguide.scenario.context import chief_elements
from intentguide.schemas import Trajectory, default_scenario

PNG_MAGIC = b"\x89PNG\r\n\x1a\n"


def test_propagate_default(cli, out_dir):
    out = out_dir / "t.json"
    res = cli("propagate", "--scenario", "default", "--out", out)
    assert res.exit_code == 0, res.stderr
    traj = json.loads(out.read_text())
    Trajectory.model_validate(traj)
    assert traj["status"] == "propagated"
    n = 24
    assert len(traj["t_s"]) == n + 1 and len(traj["dv_rtn_mps"]) == n
    assert np.allclose(traj["t_s"], np.arange(n + 1) * 900.0)
    sc = default_scenario()
    x = propagate_linear(chief_elements(sc), np.array(sc.x0_roe_m), np.array(traj["t_s"]))
    assert np.allclose(traj["roe_m"], x, atol=1e-9)
    assert traj["metrics"]["fuel_mps"] == 0.0
    assert traj["metrics"]["safety_margin_m"] > 0.0
    assert "truth_rtn_m" not in traj
    assert sorted(p.name for p in out_dir.iterdir()) == ["t.json"]  # no temporary file left


def test_propagate_truth_and_plot(cli, out_dir):
    """The nonlinear truth stays within 1 m of the linear model over 24 steps (6 h) for the
    default scenario (measured: 0.23 m)."""
    out, png = out_dir / "t.json", out_dir / "t.png"
    res = cli("propagate", "--scenario", "default", "--truth", "--out", out, "--plot", png)
    assert res.exit_code == 0, res.stderr
    traj = json.loads(out.read_text())
    truth = np.asarray(traj["truth_rtn_m"])
    assert truth.shape == (25, 3)
    err = np.linalg.norm(truth - np.asarray(traj["rtn_m"]), axis=1)
    assert err.max() < 1.0, err.max()
    assert png.read_bytes()[:8] == PNG_MAGIC
    assert sorted(p.name for p in out_dir.iterdir()) == ["t.json", "t.png"]


def test_propagate_with_dv(cli, write_json, out_dir):
    dv = np.zeros((8, 3))
    dv[0] = [0.0, 0.01, 0.0]
    dv[3] = [0.002, 0.0, -0.003]
    path = write_json("dv.json", {"dv_rtn_mps": dv.tolist()})
    out = out_dir / "t.json"
    res = cli("propagate", "--scenario", "default", "--steps", 8, "--dv", path, "--out", out)
    assert res.exit_code == 0, res.stderr
    traj = json.loads(out.read_text())
    assert np.allclose(traj["dv_rtn_mps"], dv)
    assert traj["metrics"]["fuel_mps"] == pytest.approx(np.linalg.norm(dv, axis=1).sum())
    sc = default_scenario()
    x = propagate_linear(chief_elements(sc), np.array(sc.x0_roe_m), np.arange(9) * 900.0, dv)
    assert np.allclose(traj["roe_m"], x, atol=1e-9)
    # a tangential impulse of 1 cm/s changes da by 2 u / n (GVE) = about 230 m
    assert traj["roe_m"][1][0] == pytest.approx(2 * 0.01 / chief_elements(sc).n_radps,
                                                rel=1e-9)
    # --steps defaults to the rows of --dv
    res = cli("propagate", "--scenario", "default", "--dv", path, "--out", out_dir / "u.json")
    assert res.exit_code == 0, res.stderr
    assert len(json.loads((out_dir / "u.json").read_text())["dv_rtn_mps"]) == 8


@pytest.mark.parametrize(("dv", "field"), [
    ({"dv_rtn_mps": [[0.0, 0.0, 0.0]] * 7}, "dv.dv_rtn_mps"),              # N = 8 expected
    ({"dv_rtn_mps": [[0.0, 0.0, 0.0]] * 3 + [[0.0, 0.0]] + [[0.0] * 3] * 4},
     "dv.dv_rtn_mps[3]"),
    ({"dv_rtn_mps": [[0.0, 0.0, 0.0]] * 5 + [[0.0, "x", 0.0]] + [[0.0] * 3] * 2},
     "dv.dv_rtn_mps[5][1]"),
    ({"dv_rtn_mps": [[0.0, 0.0, 0.0]] * 8, "extra": 1}, "dv.extra"),
    ({"dv": []}, "dv.dv_rtn_mps"),
    ('{"dv_rtn_mps": [[Infinity, 0, 0]]}', "dv"),
    ("not json", "dv"),
])
def test_bad_dv(cli, write_json, out_dir, assert_bad_input, dv, field):
    path = write_json("dv.json", dv)
    res = cli("propagate", "--scenario", "default", "--steps", 8, "--dv", path,
              "--out", out_dir / "t.json", "--plot", out_dir / "t.png")
    assert_bad_input(res, field, out_dir)


@pytest.mark.parametrize("steps", [0, -3])
def test_bad_steps(cli, out_dir, assert_bad_input, steps):
    res = cli("propagate", "--scenario", "default", "--steps", steps, "--out", out_dir / "t.json")
    assert_bad_input(res, "--steps", out_dir)
