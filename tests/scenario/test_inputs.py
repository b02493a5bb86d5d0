"""Input forms of a scenario (scenario/inputs.py) against the nonlinear truth.

Reference: the truth's start of the default scenario (truth.initial_eci: mean ->
osculating, chief and deputy). Every form built from those osculating states must give
back the scenario's mean chief and mean ROE, and the linear model of the resolved
scenario must follow the truth propagated from the given states (docs/VALIDATION.md
tolerances). A wrong frame (RTN read as another triad), a wrong unit (km) or a wrong
epoch moves these by metres to kilometres.
"""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any

import erfa
import numpy as np
import pytest
from astropy.time import Time

from intentguide.astro.constants import R_E_M
from intentguide.astro.roe import eci_to_oe, eci_to_rtn_relative
from intentguide.astro.stm import propagate_linear, rtn_map
from intentguide.astro.tle import TLE, tle_state
from intentguide.astro.truth import initial_eci, propagate_eci
from intentguide.errors import InputError
from intentguide.scenario.context import chief_elements
from intentguide.scenario.inputs import load_scenario
from intentguide.schemas import DEFAULT_CHIEF, default_scenario, dump

X0 = [0.0, 180.0, 0.0, 50.0, 0.0, 50.0]
EPOCH = "2026-12-15T12:00:00Z"
ROE_TOL_M = 0.05        # measured < 5e-3 m (tests/astro/test_conversions.py)
CHIEF_A_TOL_M = 0.05
RTN_TOL_M = 1.0         # linear vs truth over 5 orbits at ~300 m (docs/VALIDATION.md: 0.3 m)
ISS_L1 = "1 25544U 98067A   08264.51782528 -.00002182  00000-0 -11606-4 0  2927"
ISS_L2 = "2 25544  51.6416 247.4627 0006703 130.5360 325.0288 15.72125391563537"
EXAMPLE = Path(__file__).resolve().parents[2] / "examples" / "tle_case.json"


def _true_pole(epoch_utc: str) -> np.ndarray:
    """GCRF -> true equator and equinox of the epoch (erfa.pnm06a at TT via astropy): with
    an epoch, mean elements and the truth are those of this frame (astro/pole.py)."""
    tt = Time(epoch_utc.rstrip("Z"), scale="utc").tt
    return np.asarray(erfa.pnm06a(tt.jd1, tt.jd2))


def _rotate(s: np.ndarray, m: np.ndarray) -> np.ndarray:
    return np.concatenate([s[..., :3] @ m.T, s[..., 3:] @ m.T], axis=-1)


@pytest.fixture(scope="module")
def start() -> tuple[np.ndarray, np.ndarray]:
    """The default scenario's truth start at EPOCH, in GCRF (its mean elements are those of
    the true-of-date frame)."""
    sc = default_scenario()
    m = _true_pole(EPOCH)
    c, d = initial_eci(chief_elements(sc), np.asarray(X0))
    return _rotate(c, m.T), _rotate(d, m.T)


def _file(tmp_path: Path, chief: dict[str, Any], deputy: dict[str, Any] | None = None,
          **extra: Any) -> Path:
    data: dict[str, Any] = {"schema": "intentguide.scenario/1", "chief": chief,
                            "r_koz_m": 30.0, "beta": 1.0, **extra}
    if deputy is not None:
        data["deputy"] = deputy
    p = tmp_path / "sc.json"
    p.write_text(json.dumps(data))
    return p


def _eci(s: np.ndarray) -> dict[str, Any]:
    return {"form": "eci", "r_m": s[:3].tolist(), "v_mps": s[3:].tolist()}


def _osc(s: np.ndarray) -> dict[str, Any]:
    a, e, i, raan, argp, M = eci_to_oe(s)
    return {"form": "osculating", "a_m": a, "e": e, "i_deg": math.degrees(i),
            "raan_deg": math.degrees(raan), "argp_deg": math.degrees(argp),
            "mean_anomaly_deg": math.degrees(M)}


def _rtn(c: np.ndarray, d: np.ndarray) -> dict[str, Any]:
    rho, rho_dot = eci_to_rtn_relative(c, d)
    return {"form": "rtn", "r_m": rho.tolist(), "v_mps": rho_dot.tolist()}


def _check_against_truth(sc: Any, c0: np.ndarray, d0: np.ndarray) -> None:
    """The resolved scenario's linear model follows the truth from the given states."""
    chief = chief_elements(sc)
    t = np.linspace(0.0, 5 * chief.period_s, 61)
    x = propagate_linear(chief, np.asarray(sc.x0_roe_m), t, np.zeros((t.size - 1, 3)))
    lin = np.einsum("jab,jb->ja", rtn_map(chief, t), x)[:, :3]
    m = _true_pole(sc.epoch_utc) if sc.epoch_utc is not None else np.eye(3)
    traj = propagate_eci(_rotate(np.stack([c0, d0]), m), (0.0, float(t[-1])), t_eval=t)
    rho, _ = eci_to_rtn_relative(traj[:, 0], traj[:, 1])
    assert np.max(np.linalg.norm(lin - rho, axis=1)) < RTN_TOL_M


@pytest.mark.parametrize("forms", ["eci+eci", "osculating+rtn", "mean+rtn", "eci+roe"])
def test_input_forms_resolve_to_the_scenario(tmp_path: Path, start: Any, forms: str) -> None:
    c0, d0 = start
    chief_form, deputy_form = forms.split("+")
    chief = {"eci": _eci(c0), "osculating": _osc(c0),
             "mean": {"form": "mean", **DEFAULT_CHIEF}}[chief_form]
    deputy = {"eci": _eci(d0), "rtn": _rtn(c0, d0), "roe": {"form": "roe", "roe_m": X0}}
    sc = load_scenario(_file(tmp_path, chief, deputy[deputy_form], epoch_utc=EPOCH,
                             dt_s=900.0))
    assert sc.input is not None and sc.input["chief"]["form"] == chief_form
    assert sc.epoch_utc == EPOCH and sc.eci_frame == "GCRF"
    assert abs(sc.chief.a_m - DEFAULT_CHIEF["a_m"]) < CHIEF_A_TOL_M
    u = math.radians(sc.chief.argp_deg + sc.chief.mean_anomaly_deg)
    u_ref = math.radians(DEFAULT_CHIEF["argp_deg"] + DEFAULT_CHIEF["mean_anomaly_deg"])
    assert abs(math.remainder(u - u_ref, 2 * math.pi)) * sc.chief.a_m < 0.5
    assert abs(sc.chief.i_deg - DEFAULT_CHIEF["i_deg"]) < 1e-6
    assert np.allclose(sc.x0_roe_m, X0, atol=ROE_TOL_M)
    _check_against_truth(sc, c0, d0)


def test_rtn_deputy_in_another_triad_is_caught(tmp_path: Path, start: Any) -> None:
    """The same numbers read as CCSDS LVLH (x = T, y = -N, z = -R) are another state."""
    c0, d0 = start
    rho, rho_dot = eci_to_rtn_relative(c0, d0)
    lvlh = {"form": "rtn", "r_m": [rho[1], -rho[2], -rho[0]],
            "v_mps": [rho_dot[1], -rho_dot[2], -rho_dot[0]]}
    sc = load_scenario(_file(tmp_path, {"form": "mean", **DEFAULT_CHIEF}, lvlh))
    assert not np.allclose(sc.x0_roe_m, X0, atol=10.0)


def test_km_instead_of_m_is_bad_input(tmp_path: Path, start: Any) -> None:
    c0, _ = start
    with pytest.raises(InputError) as exc:
        load_scenario(_file(tmp_path, _eci(c0 / 1e3), {"form": "roe", "roe_m": X0}))
    assert exc.value.field == "scenario.chief.r_m" and "km" in str(exc.value)
    with pytest.raises(InputError) as exc:
        s = c0.copy()
        s[3:] /= 1e3
        load_scenario(_file(tmp_path, _eci(s), {"form": "roe", "roe_m": X0}))
    assert exc.value.field == "scenario.chief.v_mps"


def test_dt_derived_from_the_chief_period(tmp_path: Path) -> None:
    """Without dt_s a new-form file gets the paper's steps per orbit (900 s for the
    ISS-like chief); a 1200 km orbit gets a longer step; today's form keeps 900 s."""
    sc = load_scenario(_file(tmp_path, {"form": "mean", **DEFAULT_CHIEF}, {"form": "roe",
                                                                         "roe_m": X0}))
    assert sc.dt_s == pytest.approx(900.0, rel=1e-12) and "derived" in sc.input["dt_s"]
    high = {**DEFAULT_CHIEF, "form": "mean", "a_m": 6378136.3 + 1.2e6}
    sc_high = load_scenario(_file(tmp_path, high, {"form": "roe", "roe_m": X0}))
    ratio = (high["a_m"] / DEFAULT_CHIEF["a_m"]) ** 1.5
    assert sc_high.dt_s == pytest.approx(900.0 * ratio, rel=1e-12)
    legacy = dump(default_scenario())
    del legacy["dt_s"]
    p = tmp_path / "legacy.json"
    p.write_text(json.dumps({k: v for k, v in legacy.items()
                             if k not in ("epoch_utc", "eci_frame", "input")}))
    assert load_scenario(p).dt_s == 900.0 and load_scenario(p).input is None


def test_tle_chief_is_the_sgp4_state_at_the_epoch(tmp_path: Path) -> None:
    """The TLE at epoch_utc: the resolved mean chief, mapped back to osculating, is the
    SGP4 state (converted to GCRF) at that epoch within metres; the same TLE at an epoch
    one second later is 7.6 km away."""
    sc = load_scenario(EXAMPLE)
    tle = TLE.parse(ISS_L1, ISS_L2)
    from intentguide.astro.epochs import Epoch

    ref = tle_state(tle, Epoch.parse(sc.epoch_utc), "GCRF")
    c0 = _rotate(initial_eci(chief_elements(sc), np.asarray(sc.x0_roe_m))[0],
                 _true_pole(sc.epoch_utc).T)
    assert np.linalg.norm(c0[:3] - ref[:3]) < 5.0
    assert np.linalg.norm(c0[3:] - ref[3:]) < 5e-3
    assert np.allclose(sc.input["start_eci"]["chief"], ref, atol=1e-6)
    assert sc.input["tle_age_s"] == pytest.approx(5 * 3600 + 34 * 60 + 19.895808, abs=1e-3)
    late = tle_state(tle, Epoch.parse("2008-09-20T18:00:01Z"), "GCRF")
    assert np.linalg.norm(late[:3] - ref[:3]) > 7e3
    eme = load_scenario(_file(tmp_path, {"form": "tle", "line1": ISS_L1, "line2": ISS_L2},
                              {"form": "roe", "roe_m": X0}, epoch_utc=sc.epoch_utc,
                              eci_frame="EME2000"))
    # GCRF and EME2000 differ by the frame bias (~0.7 m at this radius), not more
    d = np.asarray(eme.input["start_eci"]["chief"][:3]) - ref[:3]
    assert 0.05 < np.linalg.norm(d) < 2.0


def test_tle_without_epoch_takes_the_tle_epoch(tmp_path: Path) -> None:
    sc = load_scenario(_file(tmp_path, {"form": "tle", "line1": ISS_L1, "line2": ISS_L2},
                             {"form": "roe", "roe_m": X0}))
    assert sc.epoch_utc == "2008-09-20T12:25:40.104192Z"


@pytest.mark.parametrize("change, field", [
    ({"chief": {"form": "kepler"}}, "scenario.chief.form"),
    ({"deputy": {"form": "lvlh", "r_m": [0, 0, 0]}}, "scenario.deputy.form"),
    ({"x0_roe_m": X0}, "scenario.deputy"),
    ({"epoch_utc": "15/12/2026"}, "scenario.epoch_utc"),
    ({"eci_frame": "TEME"}, "scenario.eci_frame"),
    ({"chief": {"form": "tle", "line1": ISS_L1[:-1] + "0", "line2": ISS_L2}},
     "scenario.chief.line1"),
    ({"deputy": {"form": "rtn", "r_m": [0, 1], "v_mps": [0, 0, 0]}}, "scenario.deputy.r_m"),
])
def test_bad_input_forms_name_the_field(tmp_path: Path, change: dict[str, Any],
                                        field: str) -> None:
    data: dict[str, Any] = {"chief": {"form": "mean", **DEFAULT_CHIEF},
                            "deputy": {"form": "roe", "roe_m": X0}}
    data.update(change)
    extra = {k: v for k, v in data.items() if k not in ("chief", "deputy")}
    with pytest.raises(InputError) as exc:
        load_scenario(_file(tmp_path, data["chief"], data["deputy"], **extra))
    assert exc.value.field == field


def _tle_line2(e: float) -> str:
    """ISS_L2 with another eccentricity (columns 27-33) and its checksum recomputed."""
    body = ISS_L2[:26] + f"{round(e * 1e7):07d}" + ISS_L2[33:68]
    check = sum(int(c) if c.isdigit() else (1 if c == "-" else 0) for c in body) % 10
    return body + str(check)


def _scaled_v(s: np.ndarray, k: float) -> np.ndarray:
    out = s.copy()
    out[3:] *= k
    return out


@pytest.mark.parametrize(("form", "field", "needle"), [
    ("mean e 0.1", "scenario.chief.e", "perigee"),
    ("mean e 1", "scenario.chief.e", "[0, 1)"),
    ("mean a 50 km up", "scenario.chief.a_m", "minimum perigee altitude"),
    ("osculating e 0.06", "scenario.chief.e", "perigee"),
    ("eci hyperbolic", "scenario.chief.v_mps", "not an elliptic orbit"),
    ("eci perigee 28 km below", "scenario.chief.v_mps", "perigee"),
    ("tle e 0.045", "scenario.chief.line2", "perigee"),  # 49 km up: SGP4 takes it
    ("deputy eci hyperbolic", "scenario.deputy.v_mps", "not an elliptic orbit"),
])
def test_impossible_orbits_are_refused_in_every_form(tmp_path: Path, start: Any, form: str,
                                                     field: str, needle: str) -> None:
    """A chief whose perigee a(1 - e) lies below Earth's radius plus the minimum altitude
    (MIN_PERIGEE_ALTITUDE_M), e >= 1 or a hyperbolic state: one InputError naming the
    field, whichever input form gave the orbit."""
    c0, d0 = start
    roe = {"form": "roe", "roe_m": X0}
    chief: dict[str, Any] = {"form": "mean", **DEFAULT_CHIEF}
    deputy: dict[str, Any] = roe
    extra: dict[str, Any] = {"epoch_utc": EPOCH}
    if form == "mean e 0.1":
        chief["e"] = 0.1
    elif form == "mean e 1":
        chief["e"] = 1.0
    elif form == "mean a 50 km up":
        chief.update(a_m=R_E_M + 50e3, e=0.0)
    elif form == "osculating e 0.06":
        chief = {**_osc(c0), "e": 0.06}
    elif form == "eci hyperbolic":
        chief = _eci(_scaled_v(c0, 1.5))
    elif form == "eci perigee 28 km below":  # a above the minimum, perigee below it
        chief = _eci(_scaled_v(c0, 0.985))
    elif form == "tle e 0.045":
        chief = {"form": "tle", "line1": ISS_L1, "line2": _tle_line2(0.045)}
        extra = {}
    else:
        chief, deputy = _eci(c0), _eci(_scaled_v(d0, 1.5))
    with pytest.raises(InputError) as exc:
        load_scenario(_file(tmp_path, chief, deputy, **extra))
    assert exc.value.field == field, str(exc.value)
    assert needle in exc.value.expected and "\n" not in str(exc.value)


def test_minimum_perigee_altitude_is_stated_once() -> None:
    from intentguide.astro.constants import MIN_PERIGEE_ALTITUDE_M
    from intentguide.schemas import MIN_PERIGEE_RADIUS_M, perigee_problem

    assert MIN_PERIGEE_ALTITUDE_M == 100e3
    assert MIN_PERIGEE_RADIUS_M == R_E_M + MIN_PERIGEE_ALTITUDE_M
    a = DEFAULT_CHIEF["a_m"]
    e_max = 1.0 - MIN_PERIGEE_RADIUS_M / a  # 0.0388 for the default chief
    assert perigee_problem(a, e_max * (1 - 1e-9)) is None
    assert perigee_problem(a, e_max * (1 + 1e-6)) is not None
    assert perigee_problem(a, 0.1) is not None


def test_resolved_scenario_reloads_unchanged(tmp_path: Path) -> None:
    """The canonical dump (in every trajectory) loads as it is, without re-resolving."""
    sc = load_scenario(EXAMPLE)
    p = tmp_path / "canon.json"
    p.write_text(json.dumps(dump(sc)))
    assert dump(load_scenario(p)) == dump(sc)
