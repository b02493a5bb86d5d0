"""J2 about the true pole of date for absolute states (astro/pole.py), against SGP4.

The reference is the `sgp4` package (the TLE's own theory; TEME -> GCRF by astro/tle.py,
IAU 1976/1980, an independent chain from the IAU 2006/2000A matrix of astro/pole.py).
Measured (examples/tle_case.json and the same TLE moved to a 2026 epoch, where the true
pole is 0.15 deg from the GCRF z axis): mean inclination 51.6416 deg both (J2 about the
GCRF z axis gave 51.597 and 51.506); over 6 h the exported chief's largest normal error
against SGP4 68 m and position error 216 m (J2 about the z axis, 2026: 240 m and 1.9 km).
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from intentguide.astro.epochs import Epoch
from intentguide.astro.pole import pole_of, pole_tilt_deg, rotate_states, to_true_of_date
from intentguide.astro.tle import TLE, teme_to_inertial_matrix
from intentguide.export import ephemeris_of
from intentguide.scenario.inputs import dynamics_rotation, parse_scenario
from intentguide.schemas import default_scenario

EXAMPLE = Path(__file__).parents[2] / "examples" / "tle_case.json"
TLE_INCLINATION_DEG = 51.6416       # line 2 of the example TLE (TEME: the true equator)
NORMAL_TOL_M = 100.0                # 6 h, largest normal error against SGP4 (measured 68 m)
POSITION_TOL_M = 400.0              # 6 h, largest position error (measured 216 m)


def _checksum(line: str) -> str:
    total = sum(int(c) if c.isdigit() else (1 if c == "-" else 0) for c in line[:68])
    return line[:68] + str(total % 10)


def _scenario_data(year_2026: bool) -> dict:
    data = json.loads(EXAMPLE.read_text())
    if year_2026:  # the same elements at a 2026 epoch: the pole is 0.15 deg from GCRF z
        l1 = data["chief"]["line1"]
        data["chief"]["line1"] = _checksum(l1[:18] + "26264.51782528" + l1[32:])
        data["epoch_utc"] = "2026-09-21T18:00:00Z"
    return data


@pytest.mark.parametrize("year_2026", [False, True])
def test_tle_mean_inclination_is_that_of_the_true_equator(year_2026):
    sc = parse_scenario(_scenario_data(year_2026))
    assert abs(sc.chief.i_deg - TLE_INCLINATION_DEG) < 0.01, sc.chief.i_deg


def test_exported_chief_follows_sgp4_over_six_hours():
    data = _scenario_data(True)
    sc = parse_scenario(data)
    N = round(6 * 3600.0 / sc.dt_s)          # 6 h of the scenario's steps, no burn
    from intentguide.astro.stm import stm_j2
    from intentguide.metrics.trajectory import trajectory_of
    from intentguide.scenario.context import chief_elements

    t = np.arange(N + 1) * sc.dt_s
    x = np.einsum("nij,j->ni", stm_j2(chief_elements(sc.chief), np.zeros_like(t), t),
                  np.asarray(sc.x0_roe_m, float))   # the free drift of the linear model
    traj = trajectory_of(sc, t, x, np.zeros((N, 3)), "converged")
    eph = ephemeris_of(traj, 1)
    tle = TLE.parse(data["chief"]["line1"], data["chief"]["line2"])
    epoch = Epoch.parse(sc.epoch_utc)
    teme = tle.teme_at(epoch, eph.chief.t_s)
    m = teme_to_inertial_matrix(epoch, "GCRF")
    r_ref, v_ref = teme[:, :3] @ m.T, teme[:, 3:] @ m.T
    d = eph.chief.states[:, :3] - r_ref
    h = np.cross(r_ref, v_ref)
    normal = np.sum(d * h / np.linalg.norm(h, axis=1)[:, None], axis=1)
    assert np.max(np.abs(normal)) < NORMAL_TOL_M, normal
    assert np.max(np.linalg.norm(d, axis=1)) < POSITION_TOL_M


def test_pole_matrix_is_a_rotation_by_the_precession_angle():
    epoch = Epoch.parse("2026-09-21T18:00:00Z")
    m = to_true_of_date(epoch, "GCRF")
    assert np.allclose(m @ m.T, np.eye(3), atol=1e-14)
    assert 0.13 < pole_tilt_deg(epoch, "GCRF") < 0.16          # ~50"/yr since J2000
    assert abs(pole_tilt_deg(Epoch.parse("2000-01-01T12:00:00Z"), "EME2000")) < 0.01
    s = np.arange(12.0).reshape(2, 6)
    assert np.allclose(rotate_states(rotate_states(s, m), m.T), s, atol=1e-12)


def test_without_epoch_nothing_moves():
    """No epoch: the dynamics' frame is eci_frame itself, bit for bit (relative results
    and the default scenario's ephemeris unchanged)."""
    sc = default_scenario()
    assert sc.epoch_utc is None
    assert np.array_equal(dynamics_rotation(sc), np.eye(3))
    assert np.array_equal(pole_of(None, "GCRF"), np.eye(3))
    s = np.random.default_rng(0).normal(size=(5, 6)) * 7e6
    assert np.array_equal(rotate_states(s, np.eye(3)), s)


def test_relative_start_is_frame_independent():
    """The deputy's mean qnsROE from an RTN start barely depends on the J2 axis (relative
    geometry): the 2026 TLE chief with a deputy 200 m along-track."""
    data = _scenario_data(True)
    data["deputy"] = {"form": "rtn", "r_m": [0.0, 200.0, 0.0], "v_mps": [0.0, 0.0, 0.0]}
    x_pole = np.asarray(parse_scenario(data).x0_roe_m)
    assert abs(x_pole[1] - 200.0) < 2.0 and np.all(np.abs(x_pole[[0, 2, 3, 4, 5]]) < 1.0)
