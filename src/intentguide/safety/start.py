"""The start state against the keep-out zone: a deputy whose initial range, or whose free
drift from x0 over one chief orbit, lies inside the scenario's keep-out zone (sphere
r_koz_m or the ellipsoid koz_semi_axes_rtn_m) cannot be planned from (`plan`
and `solve` refuse it; the passive-safety constraints hold only after the first burn).

The drift is the linear J2 model of the SCP: x(t) = Phi(t, 0) x0 (Koenig et al. 2017),
RTN position p(t) = Psi_pos(t) x(t) (D'Amico 2010), sampled densely over one orbit.

The same test on the domain boxes (`domain_overlaps`) says which part of a domain of Table 1
lies in the keep-out zone: for parallel E/I vectors (dey = diy = v, dex = dix = 0) the
relative orbit's radial-normal section is a circle of radius |v|, and the along-track
offset dlambda - 2 v cos u passes through 0 whenever |dlambda| <= 2 |v| (D'Amico &
Montenbruck 2006), so a domain-a state comes within |v| of the chief every orbit: the part
|v| < r_koz of domain a (a quarter of it from r_koz = 40 m on, the domains scaled by
r_koz / 40 m above that) drifts into the sphere, and a waypoint there is infeasible."""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache

import numpy as np

from ..astro.elements import KeplerElements
from ..astro.stm import free_drift_rtn, rtn_map, stm_j2
from ..errors import InputError
from ..scenario.context import chief_elements
from ..scenario.domains import DOMAIN_TOL_M, boxes, domain_of, domain_param_to_roe, domain_scale
from ..schemas import Scenario
from .koz import KeepOutZone

START_DRIFT_ORBITS = 1.0
"""Horizon [chief orbits] of the free drift from x0 that must clear the keep-out zone."""
START_SAMPLES_PER_ORBIT = 2000
"""Drift samples per orbit: at 1 m ROE amplitude per 1e-3 orbit the sampled minimum of a
>= 20 m zone is within 1e-4 of the true one (the range varies on the orbit scale)."""
OVERLAP_GRID = (11, 101)
"""(dlambda, |v|) grid points per domain box and E/I sign of `domain_overlaps`: |v| steps of
1 % of its range, the crossing of the zone interpolated between them."""
OVERLAP_SAMPLES_PER_ORBIT = 360
"""Drift samples per orbit of `domain_overlaps` (the sampled minimum range of a domain-a
state is within 1e-4 of |v|)."""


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


@dataclass(frozen=True)
class DomainOverlap:
    """The part of one domain box whose free drift over one orbit enters the keep-out zone:
    `fraction` of the box's (dlambda, v) area, every such state with dlambda in
    `dlambda_m` and |v| in `v_m` (v itself for the V-bar axis domains c, e) [m]."""

    domain: str
    fraction: float
    dlambda_m: tuple[float, float]
    v_m: tuple[float, float]

    def part(self) -> str:
        """'|v| 75 to 100 m, dlambda -12.5 to 12.5 m: 25 % of the box'."""
        v = "v" if self.domain in ("c", "e") else "|v|"
        share = f"{100 * self.fraction:.0f} %" if self.fraction >= 0.01 else "under 1 %"
        return (f"{v} {self.v_m[0]:.4g} to {self.v_m[1]:.4g} m, dlambda "
                f"{self.dlambda_m[0]:.4g} to {self.dlambda_m[1]:.4g} m: {share} of the box")

    def describe(self) -> str:
        return (f"domain {self.domain}: its part {self.part()} drifts into the keep-out "
                "zone within one orbit: no passively safe waypoint there")

    def to_dict(self) -> dict[str, object]:
        return {"fraction": self.fraction, "dlambda_m": list(self.dlambda_m),
                "v_m": list(self.v_m)}


def _upper_crossing(v: np.ndarray, ratio: np.ndarray, enters: np.ndarray) -> float:
    """The largest v at which a row of ratio(v) leaves the zone (ratio crosses 1 upward),
    interpolated between the grid points around it (rows with an entering point)."""
    best = -np.inf
    for row, hit in zip(ratio, enters, strict=True):
        if not hit.any():
            continue
        k = int(np.flatnonzero(hit)[-1])
        if k + 1 == v.size:
            return float(v[-1])
        r0, r1 = row[k], row[k + 1]
        best = max(best, float(v[k] + (1.0 - r0) / (r1 - r0) * (v[k + 1] - v[k])))
    return best


@lru_cache(maxsize=8)
def _drift_rows(chief: KeplerElements, koz: KeepOutZone) -> tuple[np.ndarray, ...]:
    """Per RTN axis, the map (6, T) from a qnsROE state to its zone-scaled position over one
    orbit of free drift (linear J2 model, OVERLAP_SAMPLES_PER_ORBIT samples)."""
    t = np.linspace(0.0, chief.period_s, OVERLAP_SAMPLES_PER_ORBIT + 1)
    m = np.einsum("tij,tjk->tik", rtn_map(chief, t)[:, :3], stm_j2(chief, 0.0, t))
    return tuple(m[:, i, :].T * np.sqrt(koz.weights()[i]) for i in range(3))


@lru_cache(maxsize=64)
def domain_overlap(chief: KeplerElements, koz: KeepOutZone, scale: float, name: str
                   ) -> DomainOverlap | None:
    """The part of domain `name`'s box at `scale` whose free drift over one chief orbit
    (linear J2 model) enters `koz`, or None when the whole box clears it (module
    docstring), on an OVERLAP_GRID grid of each E/I sign."""
    n_lam, n_v = OVERLAP_GRID
    p = np.stack(np.meshgrid(np.linspace(0.0, 1.0, n_lam), np.linspace(0.0, 1.0, n_v),
                             indexing="ij"), axis=-1)                     # (n_lam, n_v, 2)
    box = boxes(scale)[name]
    lam = box.dlambda_m[0] + p[:, 0, 0] * (box.dlambda_m[1] - box.dlambda_m[0])
    v = box.ei_m[0] + p[0, :, 1] * (box.ei_m[1] - box.ei_m[0])
    hits = []
    for sign in ((1, -1) if box.safe else (1,)):
        x = domain_param_to_roe(name, p, sign, scale).reshape(-1, 6)
        d2 = sum((x @ mi) ** 2 for mi in _drift_rows(chief, koz))      # (n_lam n_v, T)
        ratio = np.sqrt(d2.min(axis=-1)).reshape(n_lam, n_v)
        hits.append((ratio, ratio < 1.0))
    enters = np.concatenate([h for _, h in hits])
    if not enters.any():
        return None
    rows, cols = np.nonzero(np.logical_or.reduce([h for _, h in hits]))
    v_hi = max(_upper_crossing(v, r, h) for r, h in hits)
    return DomainOverlap(name, float(enters.mean()),
                         (float(lam[rows.min()]), float(lam[rows.max()])),
                         (float(v[cols.min()]), v_hi))


def domain_overlaps(chief: KeplerElements, koz: KeepOutZone, scale: float
                    ) -> dict[str, DomainOverlap | None]:
    """`domain_overlap` of every domain of Table 1, in `vocab.DOMAINS` order."""
    return {name: domain_overlap(chief, koz, scale, name) for name in boxes(scale)}


def scenario_domain_overlaps(scenario: Scenario) -> dict[str, DomainOverlap | None]:
    """`domain_overlaps` of the scenario's chief, keep-out zone and domain scale."""
    return domain_overlaps(chief_elements(scenario.chief), koz_of(scenario),
                           domain_scale(scenario.r_koz_m))


def waypoint_overlap_note(chief: KeplerElements, koz: KeepOutZone, r_koz_m: float,
                          wp_roe_m: np.ndarray) -> str:
    """Why a waypoint whose own free drift enters the zone cannot be made safe, when it lies
    in the part of its domain that drifts into the zone (`domain_overlaps`): that part,
    named; "" otherwise (a waypoint off every domain, or in a part that clears)."""
    scale = domain_scale(r_koz_m)
    name, _, _ = domain_of(np.asarray(wp_roe_m, float), DOMAIN_TOL_M, scale)
    part = domain_overlap(chief, koz, scale, name) if name is not None else None
    if part is None:
        return ""
    x = np.asarray(wp_roe_m, float)
    v = 0.5 * (x[3] + x[5])
    v = v if name in ("c", "e") else abs(v)
    if not part.v_m[0] <= v <= part.v_m[1]:
        return ""
    return (f" (the waypoint lies in the part of domain {name} whose free drift enters the "
            f"keep-out zone: {part.part()})")
