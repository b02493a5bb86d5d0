"""Exports (export/, cli/export.py) read back by independent readers from the package
index (`oem` for OEM KVN/XML, `ccsds-ndm` for OPM and OEM) and checked against the
nonlinear truth (astro/truth.py): states re-propagated from the file, impulses as
velocity jumps in the chief's RTN frame, epochs = epoch_utc + t_s, units km and km/s."""

from __future__ import annotations

import csv
import json
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from typer.testing import CliRunner

from intentguide.astro.roe import eci_to_rtn_relative, rtn_basis
from intentguide.astro.stm import propagate_linear
from intentguide.astro.tle import TLE, tle_state
from intentguide.astro.truth import initial_eci, propagate_eci
from intentguide.cli import app
from intentguide.metrics.trajectory import trajectory_of
from intentguide.scenario.context import chief_elements
from intentguide.scenario.inputs import load_scenario, start_states
from intentguide.schemas import default_scenario, dump


# The independent readers (astropy, ccsds-ndm, oem: about 1.2 s to import) are loaded when a
# test uses them, not while every xdist worker collects this file.
def Time(*args: Any, **kw: Any) -> Any:
    from astropy.time import Time as _Time

    return _Time(*args, **kw)


def NdmIo() -> Any:
    from ccsds_ndm.ndm_io import NdmIo as _NdmIo

    return _NdmIo()


class OrbitEphemerisMessage:
    @staticmethod
    def open(path: Any) -> Any:
        from oem import OrbitEphemerisMessage as _Oem

        return _Oem.open(path)

EXAMPLE = Path(__file__).resolve().parents[2] / "examples" / "tle_case.json"
STEPS = 10
BURNS = {0: [0.0, 0.01, 0.0], 3: [0.004, -0.002, 0.003], 7: [0.0, -0.008, 0.001]}
KM = 1000.0
FILE_POS_TOL_M = 1e-3    # 1e-9 km and 1e-12 km/s written
FILE_VEL_TOL_MPS = 1e-6
REPROP_POS_TOL_M = 1e-2  # truth re-propagated from a written state: DOP853 (rtol 1e-12)
REPROP_VEL_TOL_MPS = 1e-5  # restarted at each burn in the export, not here: mm per 3 h
RTN_TOL_M = 1.0          # linear plan vs truth over 10 steps (docs/VALIDATION.md)


def _true_pole(epoch_utc: str) -> np.ndarray:
    """GCRF -> true equator and equinox of the epoch (erfa.pnm06a at TT via astropy): the
    frame in which the export's truth applies J2 (astro/pole.py)."""
    import erfa

    tt = Time(epoch_utc.rstrip("Z"), scale="utc").tt
    return np.asarray(erfa.pnm06a(tt.jd1, tt.jd2))


def _gcrf(states: np.ndarray, m: np.ndarray) -> np.ndarray:
    """States (..., 6) of the true-of-date frame m rotated back to GCRF."""
    return np.concatenate([states[..., :3] @ m, states[..., 3:] @ m], axis=-1)


def _propagate_gcrf(x0: np.ndarray, span: tuple[float, float], t_eval: np.ndarray,
                    m: np.ndarray) -> np.ndarray:
    """The reference truth (scipy DOP853, J2 about the true pole) from a GCRF state x0."""
    s = np.concatenate([m @ x0[:3], m @ x0[3:]])
    return _gcrf(propagate_eci(s, span, t_eval=t_eval)[:, 0], m)


def _trajectory(sc: Any) -> dict[str, Any]:
    t = np.arange(STEPS + 1) * sc.dt_s
    u = np.zeros((STEPS, 3))
    for j, dv in BURNS.items():
        u[j] = dv
    x = propagate_linear(chief_elements(sc), np.asarray(sc.x0_roe_m), t, u)
    return json.loads(json.dumps(trajectory_of(sc, t, x, u, "propagated").to_json()))


@pytest.fixture(scope="module")
def tle_traj(tmp_path_factory: pytest.TempPathFactory) -> tuple[Any, Path]:
    sc = load_scenario(EXAMPLE)
    p = tmp_path_factory.mktemp("traj") / "trajectory.json"
    p.write_text(json.dumps(_trajectory(sc)))
    return sc, p


def _export(traj: Path, fmt: str, out: Path, *extra: str) -> Any:
    return CliRunner().invoke(app, ["export", str(traj), "--format", fmt, "--out", str(out),
                                    *extra], catch_exceptions=False)


def _read_oem(path: Path, epoch_utc: str
              ) -> list[tuple[Any, np.ndarray, np.ndarray]]:
    """(metadata, seconds since epoch_utc, states [m, m/s]) per segment, read by `oem`."""
    t0 = Time(epoch_utc.rstrip("Z"), scale="utc")
    out = []
    for seg in OrbitEphemerisMessage.open(path).segments:
        states = list(seg.states)
        t = np.array([(s.epoch - t0).sec for s in states])
        x = np.array([np.concatenate([s.position, s.velocity]) for s in states]) * KM
        out.append((seg.metadata, t, x))
    return out


@pytest.mark.parametrize("fmt", ["oem", "oem-xml"])
def test_oem_round_trip_against_the_truth(tmp_path: Path, tle_traj: Any, fmt: str) -> None:
    sc, traj = tle_traj
    out = tmp_path / f"t.{fmt}"
    res = _export(traj, fmt, out)
    assert res.exit_code == 0, res.stderr
    chief_file = out.with_name(f"t.chief.{fmt}")
    (cmeta, tc, xc), = _read_oem(chief_file, sc.epoch_utc)
    deputy = _read_oem(out, sc.epoch_utc)
    t_nodes = np.arange(STEPS + 1) * sc.dt_s
    for meta, _, _ in [(cmeta, tc, xc), *deputy]:
        assert meta["REF_FRAME"] == "GCRF" and meta["TIME_SYSTEM"] == "UTC"
        assert meta["CENTER_NAME"] == "EARTH"
    assert cmeta["OBJECT_NAME"] == "ISS (ZARYA)"
    # epochs: epoch_utc + t (10 samples per step), microseconds written
    assert np.allclose(tc, np.linspace(0, t_nodes[-1], 10 * STEPS + 1), atol=2e-6)
    # units: km in the file (|r| ~ 6700 km), read back as metres here
    assert 6.6e6 < np.linalg.norm(xc[0, :3]) < 6.8e6
    # the chief starts where the truth starts (mean -> osculating of the scenario) and
    # that is the TLE's SGP4 state at the epoch within metres
    m = _true_pole(sc.epoch_utc)
    c0, d0 = (_gcrf(s, m) for s in initial_eci(chief_elements(sc), np.asarray(sc.x0_roe_m)))
    assert np.allclose(xc[0], c0, atol=FILE_POS_TOL_M)
    from intentguide.astro.epochs import Epoch

    sgp4 = tle_state(TLE.parse(sc.input["chief"]["line1"], sc.input["chief"]["line2"]),
                     Epoch.parse(sc.epoch_utc), "GCRF")
    assert np.linalg.norm(xc[0, :3] - sgp4[:3]) < 5.0
    # every chief state is the truth from the first one
    again = _propagate_gcrf(xc[0], (0.0, tc[-1]), tc, m)
    assert np.max(np.abs(again[:, :3] - xc[:, :3])) < REPROP_POS_TOL_M
    assert np.max(np.abs(again[:, 3:] - xc[:, 3:])) < REPROP_VEL_TOL_MPS
    # deputy: one segment per burn (the first burn is at node 0), each a truth arc
    assert len(deputy) == len(BURNS)
    assert all(m["OBJECT_NAME"] == "DEPUTY" for m, _, _ in deputy)
    for k, (_, t, x) in enumerate(deputy):
        j = sorted(BURNS)[k]
        assert t[0] == pytest.approx(t_nodes[j], abs=2e-6)
        arc = _propagate_gcrf(x[0], (t[0], t[-1]), t, m)
        assert np.max(np.abs(arc[:, :3] - x[:, :3])) < REPROP_POS_TOL_M
        # the jump at the burn is the planned RTN delta-v of the chief's frame
        pre = d0 if k == 0 else deputy[k - 1][2][-1]
        i = int(np.argmin(np.abs(tc - t[0])))
        dv_rtn = rtn_basis(xc[i]) @ (x[0, 3:] - pre[3:])
        assert np.allclose(dv_rtn, BURNS[j], atol=1e-8)
        assert np.allclose(x[0, :3], pre[:3], atol=FILE_POS_TOL_M)
    # the relative motion of the file's states follows the linear plan at the nodes
    data = json.loads(traj.read_text())
    node_states = {}
    for _, t, x in deputy:
        for tt, xx in zip(t, x, strict=True):
            node_states.setdefault(round(tt, 3), xx)  # pre-impulse: earlier segment wins
    for j, tj in enumerate(t_nodes):
        i = int(np.argmin(np.abs(tc - tj)))
        rho, _ = eci_to_rtn_relative(xc[i], node_states[round(float(tj), 3)])
        assert np.linalg.norm(rho - np.asarray(data["rtn_m"][j])) < RTN_TOL_M


def test_oem_also_reads_with_ccsds_ndm(tmp_path: Path, tle_traj: Any) -> None:
    _, traj = tle_traj
    out = tmp_path / "t.oem"
    assert _export(traj, "oem", out).exit_code == 0
    for path in (out, tmp_path / "t.chief.oem"):
        msg = NdmIo().from_path(path)
        segs = msg.body.segment
        assert segs[0].metadata.ref_frame == "GCRF"
        sv = segs[0].data.state_vector[0]
        assert 6.6e3 < np.linalg.norm([sv.x.value, sv.y.value, sv.z.value]) < 6.8e3


@pytest.mark.parametrize(("fmt", "name", "vers"), [
    ("oem", "t.oem", "CCSDS_OEM_VERS"), ("oem-xml", "t.xml", "CCSDS_OEM_VERS"),
    ("opm", "t.opm", "CCSDS_OPM_VERS")])
def test_messages_are_the_version_they_cite(tmp_path: Path, tle_traj: Any, fmt: str,
                                           name: str, vers: str) -> None:
    """The files cite CCSDS 502.0-B-3, which defines OEM and OPM version 3.0: they say 3.0
    and both readers take them as 3.0 messages (ccsds-ndm: its NDM/XML 4.0 models)."""
    _, traj = tle_traj
    out = tmp_path / name
    assert _export(traj, fmt, out).exit_code == 0
    text = out.read_text()
    if fmt == "oem-xml":
        assert f'id="{vers}" version="3.0"' in text and "ndmxml-4.0.0" in text
    else:
        assert text.splitlines()[0] == f"{vers} = 3.0"
    msg = NdmIo().from_path(out)
    assert (msg.id, msg.version) == (vers, "3.0")
    assert ".ndmxml4." in type(msg).__module__
    if fmt != "opm":
        assert OrbitEphemerisMessage.open(out).version == "3.0"


def test_opm_maneuvers(tmp_path: Path, tle_traj: Any) -> None:
    sc, traj = tle_traj
    out = tmp_path / "plan.opm"
    assert _export(traj, "opm", out, "--mass-kg", "50", "--isp-s", "300").exit_code == 0
    seg = NdmIo().from_path(out).body.segment
    assert seg.metadata.ref_frame == "GCRF" and seg.metadata.time_system == "UTC"
    sv = seg.data.state_vector
    d0 = _gcrf(initial_eci(chief_elements(sc), np.asarray(sc.x0_roe_m))[1],
               _true_pole(sc.epoch_utc))
    got = np.array([sv.x.value, sv.y.value, sv.z.value, sv.x_dot.value, sv.y_dot.value,
                    sv.z_dot.value]) * KM
    assert np.allclose(got[:3], d0[:3], atol=FILE_POS_TOL_M)
    assert np.allclose(got[3:], d0[3:], atol=FILE_VEL_TOL_MPS)  # pre-burn state
    mans = seg.data.maneuver_parameters
    assert len(mans) == len(BURNS)
    t0 = Time(sc.epoch_utc.rstrip("Z"), scale="utc")
    mass = 50.0
    for man, j in zip(mans, sorted(BURNS), strict=True):
        assert man.man_ref_frame == "RTN" and man.man_duration.value == 0.0
        assert (Time(man.man_epoch_ignition, scale="utc") - t0).sec == pytest.approx(
            j * sc.dt_s, abs=2e-6)
        dv = np.array([man.man_dv_1.value, man.man_dv_2.value, man.man_dv_3.value]) * KM
        assert np.allclose(dv, BURNS[j], atol=1e-9)
        dm = -mass * (1 - np.exp(-np.linalg.norm(BURNS[j]) / (300 * 9.80665)))
        assert man.man_delta_mass.value == pytest.approx(dm, rel=1e-6)
        mass += dm


def test_csv_relative_states_and_burns(tmp_path: Path, tle_traj: Any) -> None:
    sc, traj = tle_traj
    out = tmp_path / "rel.csv"
    assert _export(traj, "csv", out).exit_code == 0
    data = json.loads(traj.read_text())
    rows = list(csv.DictReader(out.open()))
    assert len(rows) == STEPS + 1
    t0 = Time(sc.epoch_utc.rstrip("Z"), scale="utc")
    for j, row in enumerate(rows):
        assert int(row["node"]) == j and float(row["t_s"]) == data["t_s"][j]
        assert (Time(row["epoch_utc"].rstrip("Z"), scale="utc") - t0).sec == pytest.approx(
            data["t_s"][j], abs=2e-6)
        assert [float(row[k]) for k in ("rtn_r_m", "rtn_t_m", "rtn_n_m")] == data["rtn_m"][j]
        assert [float(row[k]) for k in ("rtn_vr_mps", "rtn_vt_mps", "rtn_vn_mps")] == \
            data["rtn_mps"][j]
    burns = list(csv.DictReader((tmp_path / "rel.burns.csv").open()))
    assert [int(b["node"]) for b in burns] == sorted(BURNS)
    for b in burns:
        dv = [float(b[k]) for k in ("dv_r_mps", "dv_t_mps", "dv_n_mps")]
        assert dv == BURNS[int(b["node"])]
        assert float(b["dv_mps"]) == pytest.approx(np.linalg.norm(dv), rel=1e-12)


def test_export_with_given_eci_states_starts_there(tmp_path: Path) -> None:
    """A scenario given by ECI states is exported from exactly those states."""
    sc0 = default_scenario()
    c0, d0 = initial_eci(chief_elements(sc0), np.asarray(sc0.x0_roe_m))
    c0 = c0 + np.array([30.0, -20.0, 10.0, 0.01, 0.0, -0.02])  # any nearby osculating state
    p = tmp_path / "sc.json"
    p.write_text(json.dumps({"schema": "intentguide.scenario/1",
                             "epoch_utc": "2026-12-15T12:00:00Z", "eci_frame": "EME2000",
                             "chief": {"form": "eci", "r_m": c0[:3].tolist(),
                                       "v_mps": c0[3:].tolist()},
                             "deputy": {"form": "eci", "r_m": d0[:3].tolist(),
                                        "v_mps": d0[3:].tolist()},
                             "r_koz_m": 30.0, "beta": 1.0}))
    sc = load_scenario(p)
    assert start_states(sc) is not None
    traj = tmp_path / "traj.json"
    traj.write_text(json.dumps(_trajectory(sc)))
    out = tmp_path / "e.oem"
    assert _export(traj, "oem", out, "--samples-per-step", "2").exit_code == 0
    msg = OrbitEphemerisMessage.open(tmp_path / "e.chief.oem")
    seg = msg.segments[0]
    assert seg.metadata["REF_FRAME"] == "EME2000"
    first = next(iter(seg.states))
    assert np.allclose(np.concatenate([first.position, first.velocity]) * KM, c0, atol=1e-5)
    assert str(first.epoch.utc.isot).startswith("2026-12-15T12:00:00.000")


def test_export_bad_input(tmp_path: Path, tle_traj: Any) -> None:
    _, traj = tle_traj
    out = tmp_path / "x.oem"
    res = _export(traj, "sp3", out)
    assert res.exit_code == 2 and "--format" in res.stderr and not out.exists()
    no_epoch = tmp_path / "noepoch.json"
    no_epoch.write_text(json.dumps(_trajectory(default_scenario())))
    res = _export(no_epoch, "oem", out)
    assert res.exit_code == 2 and "trajectory.scenario.epoch_utc" in res.stderr
    assert not out.exists() and not list(tmp_path.glob("x*"))
    res = _export(no_epoch, "csv", tmp_path / "ok.csv")  # relative times need no epoch
    assert res.exit_code == 0
    assert next(csv.reader((tmp_path / "ok.csv").open()))[0] == "node"
    bad = json.loads(no_epoch.read_text())
    bad["dv_rtn_mps"] = bad["dv_rtn_mps"][:-1]
    (tmp_path / "bad.json").write_text(json.dumps(bad))
    res = _export(tmp_path / "bad.json", "opm", out)
    assert res.exit_code == 2 and "trajectory.dv_rtn_mps" in res.stderr
    res = _export(tmp_path / "missing.json", "csv", out)
    assert res.exit_code == 2 and res.stderr.count("\n") == 1
    (tmp_path / "plain").write_text("")
    res = _export(no_epoch, "csv", tmp_path / "plain" / "x.csv")  # parent is a file
    assert res.exit_code == 2 and "--out" in res.stderr and "Traceback" not in res.output


def _with(tmp_path: Path, traj: Path, name: str, **keys: Any) -> Path:
    data = json.loads(traj.read_text())
    data.update(keys)
    p = tmp_path / name
    p.write_text(json.dumps(data))
    return p


FAILED_CHECKS = {"passed": False, "status": "converged", "checks": [
    {"name": "truth drift arcs: min range - r_koz [m]", "passed": False, "value": -3.0,
     "limit": 0.0, "detail": ""}]}


@pytest.mark.parametrize(("keys", "field"), [
    ({"status": "max_iterations"}, "trajectory.status"),
    ({"status": "infeasible"}, "trajectory.status"),
    ({"status": "converged", "verification": FAILED_CHECKS}, "trajectory.verification")])
@pytest.mark.parametrize("fmt", ["oem", "oem-xml", "opm", "csv"])
def test_a_trajectory_that_is_not_a_valid_plan_is_refused(tmp_path: Path, tle_traj: Any,
                                                          keys: dict, field: str,
                                                          fmt: str) -> None:
    """Not converged or failed verification: exit 3, one line naming the field, nothing
    written; with --allow-unverified the files say so in their first comment lines."""
    _, traj = tle_traj
    bad = _with(tmp_path, traj, "bad.json", **keys)
    out = tmp_path / "x" / f"t.{fmt}"
    res = _export(bad, fmt, out)
    assert res.exit_code == 3, res.output
    lines = res.stderr.splitlines()
    assert len(lines) == 1 and lines[0].startswith(f"error: {field}: ")
    assert "--allow-unverified" in lines[0] and not out.parent.exists()
    res = _export(bad, fmt, out, "--allow-unverified")
    assert res.exit_code == 0, res.output
    files = sorted(out.parent.iterdir())
    assert len(files) == (1 if fmt == "opm" else 2)
    for f in files:
        first = f.read_text().splitlines()[:4]
        want = "# WARNING: NOT A VALID PLAN: " if fmt == "csv" else "WARNING: NOT A VALID PLAN: "
        assert any(want in ln for ln in first), first
    if fmt == "csv":  # the table follows the comment line
        rows = list(csv.DictReader(ln for ln in out.open() if not ln.startswith("#")))
        assert len(rows) == STEPS + 1
    else:  # still a message both readers take
        msg = NdmIo().from_path(out)
        assert any("NOT A VALID PLAN" in c for c in msg.header.comment)
        if fmt != "opm":
            assert len(OrbitEphemerisMessage.open(out).segments) == len(BURNS)


def test_a_verified_plan_exports_without_a_warning(tmp_path: Path, tle_traj: Any) -> None:
    _, traj = tle_traj
    good = _with(tmp_path, traj, "good.json", status="converged",
                 verification={**FAILED_CHECKS, "passed": True, "checks": []})
    out = tmp_path / "t.opm"
    res = _export(good, "opm", out)
    assert res.exit_code == 0 and res.stderr == ""
    assert "NOT A VALID PLAN" not in out.read_text()


def test_legacy_scenario_dump_keeps_its_keys() -> None:
    d = dump(default_scenario())
    assert d["epoch_utc"] is None and d["input"] is None and d["eci_frame"] == "GCRF"
