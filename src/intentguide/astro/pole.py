"""The frame of the dynamics for absolute states: the true equator and equinox of the epoch.

J2 acts about the Earth's rotation axis, the true (celestial intermediate) pole of date,
not about the z axis of GCRF or EME2000: at 2026 the two are 0.151 deg apart (precession
since J2000 and nutation), which, taken as the J2 axis, puts 0.8 km (6 h) and 3.3 km (24 h)
of error into absolute states and tilts mean elements by that angle (a TLE of the ISS gives
a mean inclination of 51.51 instead of 51.64 deg). Where a scenario has an epoch, the truth
and the mean elements therefore live in the true-of-date frame of that epoch: r_tod = M r,
M = erfa.pnm06a (IAU 2006/2000A bias-precession-nutation, GCRS -> true equator and equinox
of date) at the epoch in TT, with the IAU 2006 frame bias (erfa.bp06) first for EME2000.
The frame is held fixed at the epoch (quasi-inertial): the pole moves about 0.14 arcsec a
day (precession) plus nutation (9 arcsec at most over 18.6 years), 4e-3 m a day at LEO.
No EOP corrections (celestial pole offsets, ~0.1-0.3 mas) are applied. Without an epoch
the frame of the states is the scenario's eci_frame and J2 acts about its z axis (stated in
docs/FORMATS.md); relative results do not depend on the frame.
"""

from __future__ import annotations

import erfa
import numpy as np

from .epochs import Epoch


def to_true_of_date(epoch: Epoch, frame: str) -> np.ndarray:
    """3x3 rotation M with r_tod = M r_frame (module docstring); frame GCRF or EME2000."""
    tt1_arr, tt2_arr = epoch.tt()
    tt1, tt2 = float(tt1_arr), float(tt2_arr)
    m = erfa.pnm06a(tt1, tt2)                      # GCRS -> true equator/equinox of date
    if frame == "EME2000":
        rb, _, _ = erfa.bp06(tt1, tt2)             # GCRS -> mean J2000: r_J2000 = rb r_GCRS
        m = m @ rb.T
    elif frame != "GCRF":
        raise ValueError(f"frame {frame!r}: expected GCRF or EME2000")
    return np.asarray(m, float)


def rotate_states(states: np.ndarray, m: np.ndarray) -> np.ndarray:
    """States (..., 6) [m, m/s] with position and velocity rotated by m (3, 3) (a fixed
    frame rotation: no transport term)."""
    s = np.asarray(states, float)
    out = np.empty_like(s)
    out[..., :3] = s[..., :3] @ m.T
    out[..., 3:] = s[..., 3:] @ m.T
    return out


def pole_of(epoch: Epoch | None, frame: str) -> np.ndarray:
    """The rotation into the dynamics' frame: `to_true_of_date` with an epoch, else the
    identity (the frame's own z axis)."""
    return np.eye(3) if epoch is None else to_true_of_date(epoch, frame)


def pole_tilt_deg(epoch: Epoch, frame: str) -> float:
    """Angle [deg] between the frame's z axis and the true pole of date at the epoch."""
    m = to_true_of_date(epoch, frame)
    return float(np.degrees(np.arccos(np.clip(m[2, 2], -1.0, 1.0))))
