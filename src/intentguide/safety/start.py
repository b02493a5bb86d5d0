"""The start state against the keep-out zone: a deputy whose initial range, or whose free
drift from x0 over one chief orbit, lies inside the scenario's keep-out zone (sphere
r_koz_m or the ellipsoid koz_semi_axes_rtn_m) cannot be planned from (`plan`
and `solve` refuse it; the passive-safety constraints hold only after the first burn).

The drift is the linear J2 model of the SCP: x(t) = Phi(t, 0) x0 (Koenig et al. 2017),
RTN position p(t) = Psi_pos(t) x(t) (D'Amico 2010), sampled densely over one orbit."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..astro.elements import KeplerElements
from ..astro.stm import free_drift_rtn
from ..errors import InputError
from ..schemas import Scenario
from .koz import KeepOutZone

START_DRIFT_ORBITS = 1.0
"""Horizon [chief orbits] of the free drift from x0 that must clear the keep-out zone."""
START_SAMPLES_PER_ORBIT = 2000
"""Drift samples per orbit: at 1 m ROE amplitude per 1e-3 orbit the sampled minimum of a
>= 20 m zone is within 1e-4 of the true one (the range varies on the orbit scale)."""


def koz_of(scenario: Scenario) -> KeepOutZone:
    """The scenario's keep-out zone: its ellipsoid if given, else the sphere r_koz_m."""
    if scenario.koz_semi_axes_rtn_m is not None:
        a = scenario.koz_semi_axes_rtn_m
        return KeepOutZone((float(a[0]), float(a[1]), float(a[2])))
    return KeepOutZone.sphere(scenario.r_koz_m)


@dataclass(frozen=True)
class StartClearance:
    """The closest approach of the free drift from x0: its keep-out distance ratio d (< 1
    inside the zone), the time t_s [s] after t = 0 and the range [m] there."""

    ratio: float
    t_s: float
    range_m: float

    @property
    def clear(self) -> bool:
        return self.ratio >= 1.0


def start_clearance(chief: KeplerElements, x0_roe_m: np.ndarray, koz: KeepOutZone,
                    drift_orbits: float = START_DRIFT_ORBITS,
                    samples_per_orbit: int = START_SAMPLES_PER_ORBIT) -> StartClearance:
    """Closest approach to `koz` of the free drift from x0 over drift_orbits (t = 0, the
    initial range, included)."""
    n = max(2, int(np.ceil(drift_orbits * samples_per_orbit)))
    t = np.linspace(0.0, drift_orbits * chief.period_s, n + 1)
    pos = free_drift_rtn(chief, x0_roe_m, t)
    ratio = koz.distance_ratio(pos)
    k = int(np.argmin(ratio))
    return StartClearance(float(ratio[k]), float(t[k]), float(np.linalg.norm(pos[k])))


def check_start_clear(scenario: Scenario, chief: KeplerElements) -> StartClearance:
    """InputError naming `scenario.x0_roe_m` and `r_koz_m` when the initial range or the
    one-orbit free drift from x0 is inside the scenario's keep-out zone."""
    koz = koz_of(scenario)
    c = start_clearance(chief, np.asarray(scenario.x0_roe_m, float), koz)
    if not c.clear:
        where = ("its initial range" if c.t_s == 0.0 else
                 f"its free drift, {c.t_s:.0f} s after t = 0,")
        zone = ("" if koz.is_sphere else
                f" (the scenario's {koz.describe()} replaces the sphere)")
        raise InputError("scenario.x0_roe_m", f"is unsafe: {where} comes within "
                         f"{c.range_m:.3g} m of the chief, inside the keep-out zone "
                         f"r_koz_m = {scenario.r_koz_m:g} m{zone} (distance ratio "
                         f"{c.ratio:.3g} < 1 within {START_DRIFT_ORBITS:g} chief orbit); "
                         f"give a start state whose free drift clears it")
    return c
