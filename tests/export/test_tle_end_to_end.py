"""A scenario given by a TLE and an epoch plans end to
end (`intentguide plan`) and exports an OEM that the independent reader (`oem`) parses,
with states matching the truth propagator and the TLE's SGP4 state at the epoch."""

from __future__ import annotations

import json
from pathlib import Path

import erfa
import numpy as np
import pytest
from astropy.time import Time
from oem import OrbitEphemerisMessage
from typer.testing import CliRunner

from intentguide.astro.epochs import Epoch
from intentguide.astro.roe import eci_to_rtn_relative
from intentguide.astro.tle import TLE, tle_state
from intentguide.astro.truth import propagate_eci
from intentguide.cli import app

EXAMPLE = Path(__file__).resolve().parents[2] / "examples" / "tle_case.json"
KM = 1000.0
SGP4_START_TOL_M = 5.0     # mean <-> osculating round trip of the chief (measured mm)
REPROP_TOL_M = 0.05        # DOP853 re-run from the file's first state over ~1 day
PLAN_VS_TRUTH_TOL_M = 5.0  # linear plan vs truth, 90 steps with burns: measured 1.6 m


def _run(*args: str) -> None:
    res = CliRunner().invoke(app, list(args), catch_exceptions=False)
    assert res.exit_code == 0, res.stderr


@pytest.mark.parametrize("stages", [
    pytest.param("heuristic", id="heuristic"),
    pytest.param("neural", id="neural", marks=pytest.mark.slow),
])
def test_tle_scenario_plans_and_exports_an_oem(tmp_path: Path, stages: str) -> None:
    _run("plan", "--scenario", str(EXAMPLE), "--reasoning", stages, "--waypointer", stages,
         "--out", str(tmp_path / "run"), "--no-figures")
    traj_path = tmp_path / "run" / "trajectory.json"
    traj = json.loads(traj_path.read_text())
    sc = traj["scenario"]
    assert sc["epoch_utc"] == "2008-09-20T18:00:00Z" and sc["input"]["chief"]["form"] == "tle"
    _run("export", str(traj_path), "--format", "oem", "--out", str(tmp_path / "d.oem"))
    t0 = Time("2008-09-20T18:00:00", scale="utc")

    def read(p: Path) -> list[tuple[np.ndarray, np.ndarray]]:
        segs = OrbitEphemerisMessage.open(p).segments
        out = []
        for seg in segs:
            assert seg.metadata["REF_FRAME"] == "GCRF"
            st = list(seg.states)
            out.append((np.array([(s.epoch - t0).sec for s in st]),
                        np.array([np.concatenate([s.position, s.velocity]) for s in st]) * KM))
        return out

    (tc, xc), = read(tmp_path / "d.chief.oem")
    deputy = read(tmp_path / "d.oem")
    line1, line2 = sc["input"]["chief"]["line1"], sc["input"]["chief"]["line2"]
    sgp4 = tle_state(TLE.parse(line1, line2), Epoch.parse(sc["epoch_utc"]), "GCRF")
    assert np.linalg.norm(xc[0, :3] - sgp4[:3]) < SGP4_START_TOL_M
    assert tc[-1] == pytest.approx(traj["t_s"][-1], abs=2e-6)
    tt = Time(sc["epoch_utc"].rstrip("Z"), scale="utc").tt
    m = np.asarray(erfa.pnm06a(tt.jd1, tt.jd2))   # J2 about the true pole (astro/pole.py)
    s0 = np.concatenate([m @ xc[0, :3], m @ xc[0, 3:]])
    again = propagate_eci(s0, (0.0, tc[-1]), t_eval=tc)[:, 0, :3] @ m
    assert np.max(np.linalg.norm(again - xc[:, :3], axis=1)) < REPROP_TOL_M
    nodes = {}
    for t, x in deputy:
        for tt, xx in zip(t, x, strict=True):
            nodes.setdefault(round(float(tt), 3), xx)
    err = []
    for j, tj in enumerate(traj["t_s"]):
        i = int(np.argmin(np.abs(tc - tj)))
        rho, _ = eci_to_rtn_relative(xc[i], nodes[round(tj, 3)])
        err.append(np.linalg.norm(rho - np.asarray(traj["rtn_m"][j])))
    assert max(err) < PLAN_VS_TRUTH_TOL_M
