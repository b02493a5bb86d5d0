"""Canonical relative-orbit domains a-e (paper supplement, Table 1).

Each domain is a 2-D set in scaled qnsROE [m] (order da, dlambda, dex, dey, dix, diy):

    {da = dex = dix = 0,  dlambda in [lo, hi],  dey = diy = v}

with v in [30, 70] U [-70, -30] for the passively safe domains a, b, d (the E/I vectors
parallel or anti-parallel; the sign of v is the "E/I sign") and v in [-5, 5] for the V-bar
axis domains c, e (docs/CONCEPTS.md, "Domains a-e"). The paper writes only the
positive range; the anti-parallel branch is the project's reading of Table 1.

Keep-out scaling (this project's extension, docs/CONCEPTS.md "Domains a-e"): Table 1 is
drawn for the paper's keep-out radii (20-40 m). A larger keep-out sphere would swallow the
30-70 m E/I separations of the safe domains and the 100 m V-bar offsets, so no plan through
them could be passively safe. For r_koz above REFERENCE_R_KOZ_M every range of the table
(dlambda, v, the V-bar axis band) is multiplied by `domain_scale(r_koz) = r_koz /
REFERENCE_R_KOZ_M`: the same geometry relative to the keep-out zone (the dynamics are
linear, so a scaled plan is the scaled problem). At or below it the scale is 1 and the
table is the paper's, exactly. Every function takes `scale` (default 1); the scenario's
scale is `domain_scale(scenario.r_koz_m)`.

Everything else (behaviours, missions, sampling, waypoint checks) queries `boxes(scale)`
(`DOMAIN_BOXES` is the unscaled table).
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache

import numpy as np

from ..vocab import DOMAINS

DOMAIN_TOL_M = 1e-6
"""Default membership tolerance [m] of `domain_of` (float round-off only): the exact test
of waypoints, which the waypoint stages place in their domains by construction."""

X0_TOL_M = 10.0
"""Default tolerance [m] of a start state x0 (docs/CONCEPTS.md, "Start states"): x0 comes
from a navigation filter, so it belongs to its nearest domain when the distance `domain_of`
measures (dlambda, dey, diy to the box, da, dex, dix to zero) is at most this. With
N(0, 1 m) errors on all six components the distance is chi-distributed with 4 to 6 degrees
of freedom (300 perturbed scenarios: median 1.8 m, max 4.5 m, docs/RESULTS.md), so 5 m would
refuse about 1 state in 10^4 and 10 m none (tail < 1e-18, and 2 m errors still pass); the
SCP converges as often from 15 m off as from the domain (benchmarks/bench_start_states.py);
10 m stays below half the 25 sqrt(2) m gap between domains, so the domain is unique.
Every x0 check takes `tol_m` to change it; the SCP always starts from the exact x0."""
X0_TOL_MAX_M = 17.0
"""Largest x0 tolerance [m] that keeps the start domain unique (half the domain gap; the
gap grows with the domain scale, so the bound holds at every scale)."""
REFERENCE_R_KOZ_M = 40.0
"""Largest keep-out radius [m] of the paper's sampler ({20, 30, 40} m): Table 1 holds as
written up to it, and scales with r_koz above it (module docstring)."""


@dataclass(frozen=True)
class DomainBox:
    """One row of Table 1.

    `dlambda_m` is the (lo, hi) range of dlambda [m]. `ei_m` is the range of v = dey = diy
    [m]: for a safe domain a magnitude range (lo, hi) with lo > 0, allowed with either sign;
    for a V-bar axis domain the signed range itself, e.g. (-5, 5).
    """

    name: str
    dlambda_m: tuple[float, float]
    ei_m: tuple[float, float]
    safe: bool

    def scaled(self, scale: float) -> DomainBox:
        """The box with every range multiplied by `scale`."""
        if scale == 1.0:
            return self
        return DomainBox(self.name, (self.dlambda_m[0] * scale, self.dlambda_m[1] * scale),
                         (self.ei_m[0] * scale, self.ei_m[1] * scale), self.safe)

    def v_range(self, sign: int) -> tuple[float, float]:
        """Signed (lo, hi) range of v for E/I sign `sign` (sign ignored if not safe)."""
        lo, hi = self.ei_m
        if not self.safe or sign >= 0:
            return lo, hi
        return -hi, -lo


_SAFE_EI = (30.0, 70.0)
_AXIS_EI = (-5.0, 5.0)
DOMAIN_BOXES: dict[str, DomainBox] = {
    "a": DomainBox("a", (-5.0, 5.0), _SAFE_EI, True),     # central, passively safe
    "b": DomainBox("b", (100.0, 250.0), _SAFE_EI, True),  # +V-bar, passively safe
    "c": DomainBox("c", (100.0, 250.0), _AXIS_EI, False),  # +V-bar axis
    "d": DomainBox("d", (-250.0, -100.0), _SAFE_EI, True),  # -V-bar, passively safe
    "e": DomainBox("e", (-250.0, -100.0), _AXIS_EI, False),  # -V-bar axis
}
assert tuple(DOMAIN_BOXES) == DOMAINS


def domain_scale(r_koz_m: float) -> float:
    """Scale of Table 1 for keep-out radius r_koz_m [m]: max(1, r_koz / REFERENCE_R_KOZ_M)
    (module docstring)."""
    return max(1.0, float(r_koz_m) / REFERENCE_R_KOZ_M)


@lru_cache(maxsize=64)
def boxes(scale: float = 1.0) -> dict[str, DomainBox]:
    """The domain boxes at `scale` (>= 1), in `vocab.DOMAINS` order; do not mutate."""
    if not scale >= 1.0:
        raise ValueError(f"domain scale must be >= 1, got {scale!r}")
    return {k: b.scaled(scale) for k, b in DOMAIN_BOXES.items()}


def _box(name: str, scale: float = 1.0) -> DomainBox:
    try:
        return boxes(scale)[name]
    except KeyError:
        raise ValueError(f"unknown domain {name!r} (expected one of {', '.join(DOMAINS)})"
                         ) from None


def _clip_v(box: DomainBox, v: np.ndarray) -> np.ndarray:
    """Nearest allowed v for each v (for a safe box: nearest of the two signed intervals)."""
    if not box.safe:
        return np.clip(v, *box.ei_m)
    sign = np.where(v < 0.0, -1.0, 1.0)
    return sign * np.clip(np.abs(v), *box.ei_m)


def nearest_point(x_roe_m: np.ndarray, name: str, scale: float = 1.0) -> np.ndarray:
    """Nearest point (..., 6) of domain `name` at `scale` to each state x (..., 6) [m]."""
    box = _box(name, scale)
    x = np.asarray(x_roe_m, float)
    v = _clip_v(box, 0.5 * (x[..., 3] + x[..., 5]))
    out = np.zeros_like(x)
    out[..., 1] = np.clip(x[..., 1], *box.dlambda_m)
    out[..., 3] = v
    out[..., 5] = v
    return out


def distance_to_domain(x_roe_m: np.ndarray, name: str, scale: float = 1.0) -> np.ndarray:
    """Euclidean distance [m] from x (..., 6) to the nearest point of domain `name` at
    `scale`.

    Minimising (dey - v)^2 + (diy - v)^2 over v gives v* = (dey + diy)/2, clipped into
    the allowed v set; dlambda is clipped into its range; da, dex, dix go to 0.
    """
    x = np.asarray(x_roe_m, float)
    if x.shape[-1] != 6:
        raise ValueError(f"expected a state of length 6, got shape {x.shape}")
    return np.linalg.norm(x - nearest_point(x, name, scale), axis=-1)


def distances(x_roe_m: np.ndarray, scale: float = 1.0) -> np.ndarray:
    """Distances (..., 5) [m] of x (..., 6) to the domains at `scale`, in `vocab.DOMAINS`
    order."""
    return np.stack([distance_to_domain(x_roe_m, d, scale) for d in DOMAINS], axis=-1)


def domain_of(x_roe_m: np.ndarray, tol_m: float = DOMAIN_TOL_M, scale: float = 1.0
              ) -> tuple[str | None, str, float]:
    """(name or None, nearest domain name, distance to it [m]) of one state x (6,), the
    domains at `scale`.

    `name` is the nearest domain when its distance is at most tol_m, else None. The
    domains are at least 25*sqrt(2)*scale m apart, so at most one holds x for tol_m < 17 m.
    """
    x = np.asarray(x_roe_m, float)
    if x.shape != (6,):
        raise ValueError(f"expected a state of length 6, got shape {x.shape}")
    d = distances(x, scale)
    k = int(np.argmin(d))
    nearest = DOMAINS[k]
    dist = float(d[k])
    return (nearest if dist <= tol_m else None), nearest, dist


def ei_sign(x_roe_m: np.ndarray, scale: float = 1.0) -> int:
    """E/I sign of x: +1 or -1 from dey + diy, 0 inside the V-bar axis band |v*| <= 5 m
    (times `scale`)."""
    x = np.asarray(x_roe_m, float)
    v = 0.5 * (x[3] + x[5])
    if abs(v) <= _AXIS_EI[1] * scale:
        return 0
    return 1 if v > 0 else -1


def domain_param_to_roe(name: str, p: np.ndarray, sign: int | np.ndarray = 1,
                        scale: float = 1.0) -> np.ndarray:
    """Map p (..., 2) in [0, 1]^2 to a state (..., 6) of domain `name` at `scale` (bounded
    parametrisation).

    dlambda = lo + p0 (hi - lo); v = s (vlo + p1 (vhi - vlo)) with (vlo, vhi) = `ei_m`, so
    p in [0, 1]^2 lies in the domain by construction. For the V-bar axis domains c, e the
    sign is ignored (s = 1). `sign` broadcasts against p[..., 0]; 0 counts as +1.
    """
    box = _box(name, scale)
    p = np.asarray(p, float)
    s = np.where(np.asarray(sign) < 0, -1.0, 1.0) if box.safe else 1.0
    lo, hi = box.dlambda_m
    vlo, vhi = box.ei_m
    v = s * (vlo + p[..., 1] * (vhi - vlo))
    out = np.zeros(np.broadcast_shapes(p.shape[:-1], np.shape(s)) + (6,))
    out[..., 1] = lo + p[..., 0] * (hi - lo)
    out[..., 3] = v
    out[..., 5] = v
    return out


def roe_to_domain_param(name: str, x_roe_m: np.ndarray, scale: float = 1.0
                        ) -> tuple[np.ndarray, np.ndarray]:
    """Inverse of `domain_param_to_roe`: (p (..., 2), sign (...)) of x (..., 6).

    Uses v* = (dey + diy)/2 (the projection on dey = diy); da, dex, dix are ignored. The
    sign is that of v* (+1 at 0; always +1 for c, e). p is not clipped: a state outside the
    domain gives p outside [0, 1]^2.
    """
    box = _box(name, scale)
    x = np.asarray(x_roe_m, float)
    v = 0.5 * (x[..., 3] + x[..., 5])
    lo, hi = box.dlambda_m
    vlo, vhi = box.ei_m
    if box.safe:
        sign = np.where(v < 0.0, -1, 1)
        mag = np.abs(v)
    else:
        sign = np.ones(v.shape, dtype=int)
        mag = v
    p = np.stack([(x[..., 1] - lo) / (hi - lo), (mag - vlo) / (vhi - vlo)], axis=-1)
    return p, sign


def sample_in_domain(rng: np.random.Generator, name: str, ei_sign: int | None = None,
                     scale: float = 1.0) -> np.ndarray:
    """A state (6,) uniform in domain `name`: dlambda and v uniform in their ranges.

    For a safe domain, `ei_sign` = +1/-1 picks the branch of v; None draws the sign at
    random (so v is uniform on [30, 70] U [-70, -30]). Ignored for c and e.
    """
    box = _box(name, scale)
    p = rng.uniform(0.0, 1.0, size=2)
    if box.safe and ei_sign is None:
        sign = 1 if rng.random() < 0.5 else -1
    elif box.safe:
        if ei_sign not in (1, -1):
            raise ValueError(f"ei_sign must be +1, -1 or None, got {ei_sign!r}")
        sign = ei_sign
    else:
        sign = 1
    return domain_param_to_roe(name, p, sign, scale)
