"""Input forms of a scenario file, resolved once (at load) into the canonical Scenario.

The rest of the code sees only the canonical form: mean Keplerian chief elements,
`x0_roe_m` (mean qnsROE) and `dt_s`. A file may instead give (docs/FORMATS.md):
- chief: `{"form": "mean", ...}` (today's form, also without `form`), `"osculating"`
  elements (same keys), `"eci"` position/velocity in `eci_frame` at the epoch, or `"tle"`
  (two lines; SGP4 to the epoch, TEME -> `eci_frame`, astro/tle.py);
- deputy: `{"form": "roe", "roe_m": [...]}` (the same as `x0_roe_m`), `"rtn"` position
  and velocity relative to the chief in the chief's rotating RTN frame, or `"eci"`;
- `epoch_utc` (ISO 8601 UTC; a TLE without it takes the TLE's epoch);
- `dt_s` may be left out: it is then derived from the chief's period so that an orbit has
  as many steps as in the paper (900 s for the ISS-like chief), which keeps the missions'
  phase windows (given in orbits) within N_MAX. A file in today's form keeps the default
  900 s, unchanged.
Osculating states become mean elements with astro.conversions.osculating_to_mean, chief
and deputy together (their conversion errors cancel in the ROE). With an epoch the states
are first rotated into the true equator and equinox of the epoch (astro/pole.py: J2 acts
about the true pole), so the chief's mean elements are those of that frame (a TLE of the
ISS: mean inclination 51.64 deg, as its line 2 says); without one, J2 acts about the z
axis of eci_frame. What was given is kept in `Scenario.input`, with the osculating start
states (in eci_frame) that the exports propagate.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any, Literal

import numpy as np
from pydantic import Field

from ..astro.constants import DT_S as DEFAULT_DT_S
from ..astro.constants import MU_M3PS2, R_E_M
from ..astro.conversions import mean_to_eci, osculating_to_mean, rtn_to_eci_relative
from ..astro.elements import KeplerElements
from ..astro.epochs import Epoch, EpochError
from ..astro.pole import pole_of, rotate_states
from ..astro.roe import eci_to_oe, oe_to_eci, oe_to_roe
from ..astro.tle import TLE, TLEError, tle_state
from ..errors import InputError
from ..schemas import (
    Chief,
    EciFrame,
    Finite,
    Scenario,
    Vec3,
    Vec6,
    _Strict,
    default_scenario,
    parse_model,
    perigee_problem,
    read_json,
    require_schema,
)
from .missions import DEFAULT_PERIOD_S

STEPS_PER_ORBIT = DEFAULT_PERIOD_S / DEFAULT_DT_S
"""The paper's steps per chief orbit: its 900 s step over the ISS-like chief's period."""

INPUT_SCHEMA = "intentguide.scenario-input/1"
CHIEF_FORMS = ("mean", "osculating", "eci", "tle")
DEPUTY_FORMS = ("roe", "rtn", "eci")


class MeanChief(Chief):
    form: Literal["mean"]


class OsculatingChief(Chief):
    """Osculating Keplerian elements at the epoch, in eci_frame; angles in degrees."""

    form: Literal["osculating"]


class EciState(_Strict):
    """Position [m] and velocity [m/s] in eci_frame at the epoch."""

    form: Literal["eci"]
    r_m: Vec3
    v_mps: Vec3


class TleChief(_Strict):
    form: Literal["tle"]
    line1: str
    line2: str
    name: str | None = None


class RoeDeputy(_Strict):
    form: Literal["roe"]
    roe_m: Vec6


class RtnDeputy(_Strict):
    """Deputy position [m] and velocity [m/s] relative to the chief, in the chief's
    rotating RTN frame (velocity as seen in that frame: roe.eci_to_rtn_relative)."""

    form: Literal["rtn"]
    r_m: Vec3
    v_mps: Vec3


_CHIEF_MODELS: dict[str, type[_Strict]] = {"mean": MeanChief, "osculating": OsculatingChief,
                                           "eci": EciState, "tle": TleChief}
_DEPUTY_MODELS: dict[str, type[_Strict]] = {"roe": RoeDeputy, "rtn": RtnDeputy,
                                            "eci": EciState}
_FORM_FIELDS = ("chief", "deputy", "x0_roe_m", "epoch_utc", "eci_frame", "dt_s")


class _Common(_Strict):
    epoch_utc: str | None = None
    eci_frame: EciFrame = "GCRF"
    dt_s: Finite | None = Field(None, gt=0.0)


def needs_resolution(data: Any) -> bool:
    """True for a file that uses an input form beyond today's canonical scenario."""
    if not isinstance(data, dict):
        return False
    chief = data.get("chief")
    return "deputy" in data or (isinstance(chief, dict) and "form" in chief)


def _parse_form(data: Any, models: dict[str, type[_Strict]], prefix: str) -> Any:
    if not isinstance(data, dict):
        raise InputError(prefix, "expected an object")
    form = data.get("form", "mean" if models is _CHIEF_MODELS else None)
    if form not in models:
        raise InputError(f"{prefix}.form", f"expected one of {', '.join(models)} "
                         f"(got {form!r})")
    return parse_model({**data, "form": form}, models[form], prefix, strict=True)


def _epoch(text: str | None) -> Epoch | None:
    if text is None:
        return None
    try:
        return Epoch.parse(text)
    except EpochError as exc:
        raise InputError("scenario.epoch_utc", str(exc)) from None


def _bound_orbit(state: np.ndarray, prefix: str, orbit_field: str | None = None) -> None:
    """A state that is not an orbit above the Earth: name the field (a km/m mix-up is
    the usual cause). An elliptic orbit whose perigee lies below the minimum altitude
    (schemas.perigee_problem) is refused too, naming `orbit_field` (default: the
    velocity)."""
    r = float(np.linalg.norm(state[:3]))
    if r <= R_E_M:
        raise InputError(f"{prefix}.r_m", f"|r| = {r:.6g} m is inside the Earth (metres "
                         "are expected, not km)")
    field = orbit_field or f"{prefix}.v_mps"
    a, e = _a_e(state)
    if not (a > R_E_M and 0.0 <= e < 1.0):
        raise InputError(field, f"the state is not an elliptic orbit above the Earth (a = "
                         f"{a:.6g} m, e = {e:.4g}; m/s are expected, not km/s)")
    problem = perigee_problem(a, e)
    if problem is not None:
        raise InputError(field, f"the state's orbit (a = {a:.7g} m, e = {e:.4g}) {problem}")


def _a_e(state: np.ndarray) -> tuple[float, float]:
    """Semi-major axis [m] (negative for a hyperbola) and eccentricity of an ECI state, from
    the energy and the eccentricity vector (valid for every conic)."""
    r, v = state[:3], state[3:]
    rn = float(np.linalg.norm(r))
    energy = 0.5 * float(v @ v) - MU_M3PS2 / rn
    a = -MU_M3PS2 / (2.0 * energy) if energy != 0.0 else math.inf
    e_vec = ((float(v @ v) - MU_M3PS2 / rn) * r - float(r @ v) * v) / MU_M3PS2
    return a, float(np.linalg.norm(e_vec))


def _chief_start(chief: Any, epoch: Epoch | None, frame: str) -> tuple[np.ndarray | None,
                                                                       np.ndarray | None]:
    """(mean elements, osculating ECI state) of the chief; one of them None."""
    if isinstance(chief, MeanChief):
        kep = KeplerElements.from_degrees(chief.a_m, chief.e, chief.i_deg, chief.raan_deg,
                                          chief.argp_deg, chief.mean_anomaly_deg)
        return kep.as_array(), None
    if isinstance(chief, OsculatingChief):
        oe = np.radians([0.0, 0.0, chief.i_deg, chief.raan_deg, chief.argp_deg,
                         chief.mean_anomaly_deg])
        oe[0], oe[1] = chief.a_m, chief.e
        return None, oe_to_eci(oe)
    if isinstance(chief, EciState):
        state = np.array([*chief.r_m, *chief.v_mps])
        _bound_orbit(state, "scenario.chief")
        return None, state
    assert isinstance(chief, TleChief) and epoch is not None
    try:
        tle = TLE.parse(chief.line1, chief.line2)
        state = tle_state(tle, epoch, frame)  # type: ignore[arg-type]
    except TLEError as exc:
        field = "scenario.epoch_utc" if exc.field == "epoch_utc" else f"scenario.chief.{exc.field}"
        raise InputError(field, str(exc)) from None
    _bound_orbit(state, "scenario.chief", "scenario.chief.line2")  # e and n are in line 2
    return None, state


def _degrees(oe: np.ndarray) -> dict[str, float]:
    a, e, i, raan, argp, M = (float(v) for v in oe)
    return {"a_m": a, "e": e, "i_deg": math.degrees(i), "raan_deg": math.degrees(raan) % 360.0,
            "argp_deg": math.degrees(argp) % 360.0,
            "mean_anomaly_deg": math.degrees(M) % 360.0}


def resolve_scenario(data: dict[str, Any]) -> Scenario:
    """The canonical Scenario of a file in any input form (module docstring)."""
    common = parse_model({k: data[k] for k in ("epoch_utc", "eci_frame", "dt_s") if k in data},
                         _Common, "scenario", strict=True)
    chief = _parse_form(data.get("chief"), _CHIEF_MODELS, "scenario.chief")
    if "deputy" in data and "x0_roe_m" in data:
        raise InputError("scenario.deputy", "give either deputy or x0_roe_m, not both")
    if "deputy" in data:
        deputy = _parse_form(data["deputy"], _DEPUTY_MODELS, "scenario.deputy")
    elif "x0_roe_m" in data:
        deputy = parse_model({"form": "roe", "roe_m": data["x0_roe_m"]}, RoeDeputy,
                             "scenario", strict=True)
    else:
        raise InputError("scenario.deputy", "is required (or x0_roe_m)")
    epoch_text = common.epoch_utc
    if isinstance(chief, TleChief) and epoch_text is None:
        try:
            epoch_text = TLE.parse(chief.line1, chief.line2).epoch.iso(zulu=True)
        except TLEError as exc:
            raise InputError(f"scenario.chief.{exc.field}", str(exc)) from None
    epoch = _epoch(epoch_text)
    frame = common.eci_frame

    chief_mean, chief_eci = _chief_start(chief, epoch, frame)
    # mean elements and the truth live in the true-of-date frame of the epoch where there
    # is one (J2 about the true pole, astro/pole.py); the start states stay in eci_frame
    pole = pole_of(epoch, frame)
    deputy_eci = None
    if isinstance(deputy, RtnDeputy | EciState):
        if chief_eci is None:
            assert chief_mean is not None
            chief_eci = rotate_states(mean_to_eci(chief_mean)[0], pole.T)
        if isinstance(deputy, RtnDeputy):
            deputy_eci = rtn_to_eci_relative(chief_eci, np.asarray(deputy.r_m),
                                             np.asarray(deputy.v_mps))
        else:
            deputy_eci = np.array([*deputy.r_m, *deputy.v_mps])
        _bound_orbit(deputy_eci, "scenario.deputy")
        both = osculating_to_mean(eci_to_oe(rotate_states(np.stack([chief_eci, deputy_eci]),
                                                          pole)))
        x0_roe = oe_to_roe(both[0], both[1])
        if chief_mean is None:
            chief_mean = both[0]
    else:
        x0_roe = np.asarray(deputy.roe_m, float)
        if chief_mean is None:
            assert chief_eci is not None
            chief_mean = osculating_to_mean(eci_to_oe(rotate_states(chief_eci[None], pole)))[0]

    mean_deg = _degrees(chief_mean)
    period_s = 2.0 * math.pi / KeplerElements(*chief_mean).n_radps
    dt_s = common.dt_s if common.dt_s is not None else period_s / STEPS_PER_ORBIT
    record: dict[str, Any] = {
        "schema": INPUT_SCHEMA, "chief": data["chief"],
        "deputy": data.get("deputy", {"form": "roe", "roe_m": data.get("x0_roe_m")}),
        "dt_s": "given" if common.dt_s is not None else
                f"derived: chief period {period_s:.6g} s / {STEPS_PER_ORBIT:.6g} steps per orbit"}
    if chief_eci is not None:
        record["start_eci"] = {"chief": chief_eci.tolist(),
                               "deputy": None if deputy_eci is None else deputy_eci.tolist()}
    if isinstance(chief, TleChief):
        tle = TLE.parse(chief.line1, chief.line2)
        assert epoch is not None
        record["tle_epoch_utc"] = tle.epoch.iso(zulu=True)
        record["tle_age_s"] = epoch.seconds_since(tle.epoch)
    canonical = {k: v for k, v in data.items() if k not in _FORM_FIELDS}
    canonical.update({"chief": mean_deg, "x0_roe_m": x0_roe.tolist(), "dt_s": dt_s,
                      "epoch_utc": epoch_text, "eci_frame": frame, "input": record})
    return parse_model(canonical, Scenario, "scenario")


def dynamics_rotation(scenario: Scenario) -> np.ndarray:
    """M (3, 3): r_dynamics = M r_eci_frame, the frame of the scenario's mean elements and
    of the truth (astro/pole.py: true of date at the epoch; the identity without one)."""
    epoch = _epoch(scenario.epoch_utc)
    return pole_of(epoch, scenario.eci_frame)


def start_states(scenario: Scenario) -> tuple[np.ndarray, np.ndarray] | None:
    """The osculating chief and deputy ECI states at t = 0 that the input gave (or that
    its resolution computed), in the scenario's eci_frame, when both are known; None
    otherwise (then the truth starts from the mean elements, truth.initial_eci)."""
    rec = (scenario.input or {}).get("start_eci") or {}
    c, d = rec.get("chief"), rec.get("deputy")
    if c is None or d is None:
        return None
    c_arr, d_arr = np.asarray(c, float), np.asarray(d, float)
    if c_arr.shape != (6,) or d_arr.shape != (6,) or not (np.all(np.isfinite(c_arr))
                                                          and np.all(np.isfinite(d_arr))):
        raise InputError("scenario.input.start_eci", "expected two finite 6-vectors")
    return c_arr, d_arr


def parse_scenario(data: Any) -> Scenario:
    """A scenario from its JSON data, types taken strictly; the chief/deputy input forms of
    this module (a chief with a `form`, a `deputy`) are resolved here, once, into the
    canonical mean-element Scenario."""
    if needs_resolution(data):
        require_schema(data, Scenario, "scenario")
        return resolve_scenario(data)
    return parse_model(data, Scenario, "scenario", strict=True)


def load_scenario(spec: str | Path) -> Scenario:
    """The scenario of a file (any input form), or the built-in one for `default`."""
    if str(spec) == "default":
        return default_scenario()
    return parse_scenario(read_json(spec, "scenario"))
