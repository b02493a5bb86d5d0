"""The training distribution of the shipped learned stages, as data, and the check that
names every feature of a scenario outside it.

The shipped reasoner was trained on scenarios of the paper's distribution of
`scenario.sampling.sample_scenario` (reasoning rollouts, seed 2): the ISS-like chief
`schemas.DEFAULT_CHIEF` with only its mean anomaly varied (over the whole circle), r_koz
in R_KOZ_CHOICES_M, beta in BETA_CHOICES, dt = 900 s, x0 inside a Table-1 domain. That
chief is a single point: each of its features gets a named slack, so that a chief within
the slack counts as the training chief. The shipped waypointer was trained on the paper's
distribution and the broad one (`distribution="broad"`: chief altitude, inclination and
eccentricity, r_koz and beta over wider ranges, dt from the period; its model card lists
both datasets): its ranges are the hull of the two (TRAINING_DISTRIBUTIONS). RAAN
and the argument of perigee are not features (the mean J2 dynamics do not depend on RAAN;
the argument of perigee only shifts the argument of latitude, covered whole by the
mean-anomaly draw).

Two ranges are wider than the training draws by what provably does not matter:
- The chief's eccentricity (reasoner). Neither stage is shown e; it reaches their labels
  only through the J2 STM's kappa-scaled e-vector terms. Over the reasoner's training
  horizon (N_MAX steps of 900 s and one orbit of drift) every e in [0,
  REASONER_ECCENTRICITY_MAX] moves the predicted RTN position of every domain state by at
  most X0_RESOLUTION_M (`eccentricity_effect_m`), half the 0.1 m to which the prompt
  states x0: below what the reasoner can be told about the start.
- The start's offset from its domain (both stages). Training starts lie in a domain box
  exactly; a start given as an RTN or ECI state resolves to mean ROE a few centimetres off
  it (da, dex, dix not exactly 0, dey != diy). The feature is the largest offset of a
  component from the domain's nearest point in units of that component's navigation
  standard deviation at x0 (`safety.covariance`): every training label is safe at Q_SIGMA
  of that error from its start, so a start within Q_SIGMA standard deviations of a
  training start is one the labels' passive safety already covers.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..astro.constants import DT_S, R_E_M
from ..astro.elements import KeplerElements
from ..astro.stm import rtn_map, stm_j2
from ..safety.covariance import Q_SIGMA, nav_std_coeffs
from ..scenario import sampling as sp
from ..scenario.domains import DOMAIN_BOXES, distances, domain_scale, nearest_point
from ..scenario.missions import N_MAX
from ..scenario.sampling import BETA_CHOICES, R_KOZ_CHOICES_M
from ..schemas import DEFAULT_CHIEF, Scenario

ALTITUDE_SLACK_KM = 10.0
"""A chief altitude within this of the training chief's counts as in distribution (the
period changes by < 0.2 %, the J2 rates by < 1 %)."""
INCLINATION_SLACK_DEG = 1.0
"""Inclination slack [deg] around the training chief's 51.64 deg."""
X0_RESOLUTION_M = 0.05
"""Half the 0.1 m to which the reasoner's prompt states x0 (`reasoning.prompt.format_x0`)."""
REASONER_ECCENTRICITY_MAX = 2.8e-3
"""Largest chief eccentricity whose STM effect stays within X0_RESOLUTION_M
(`eccentricity_effect_m`, module docstring; tests/learning/test_distribution.py)."""
STEPS_PER_ORBIT_SLACK = 0.01
"""Relative slack of the steps per chief orbit (period / dt) around the training value."""

LEARNED_STAGES = ("waypointer", "reasoner")


@dataclass(frozen=True)
class FeatureRange:
    """The training range [lo, hi] of one scenario feature, in `unit`."""

    name: str
    lo: float
    hi: float
    unit: str


@dataclass(frozen=True)
class OutOfRange:
    """One feature of a scenario outside a stage's training range."""

    stage: str
    feature: str
    value: float
    lo: float
    hi: float
    unit: str

    def message(self) -> str:
        return (f"{self.stage}: {self.feature} = {self.value:.6g} {self.unit} is outside the "
                f"training range [{self.lo:.6g}, {self.hi:.6g}] {self.unit}; results may "
                "degrade (docs/RESULTS.md, generalisation)")

    def to_dict(self) -> dict[str, object]:
        return {"stage": self.stage, "feature": self.feature, "value": self.value,
                "range": [self.lo, self.hi], "unit": self.unit}


def _training_chief() -> KeplerElements:
    return KeplerElements.from_degrees(**DEFAULT_CHIEF)


def _paper_ranges() -> tuple[FeatureRange, ...]:
    c = DEFAULT_CHIEF
    alt_km = (float(c["a_m"]) - R_E_M) / 1e3
    spo = _training_chief().period_s / DT_S
    return (
        FeatureRange("chief_altitude", alt_km - ALTITUDE_SLACK_KM, alt_km + ALTITUDE_SLACK_KM,
                     "km"),
        FeatureRange("chief_inclination", float(c["i_deg"]) - INCLINATION_SLACK_DEG,
                     float(c["i_deg"]) + INCLINATION_SLACK_DEG, "deg"),
        FeatureRange("chief_eccentricity", 0.0, REASONER_ECCENTRICITY_MAX, ""),
        FeatureRange("steps_per_orbit", spo * (1 - STEPS_PER_ORBIT_SLACK),
                     spo * (1 + STEPS_PER_ORBIT_SLACK), "steps"),
        FeatureRange("r_koz", min(R_KOZ_CHOICES_M), max(R_KOZ_CHOICES_M), "m"),
        FeatureRange("beta", min(BETA_CHOICES), max(BETA_CHOICES), ""),
        FeatureRange("x0_offset", 0.0, Q_SIGMA, "nav sigma"),
    )


def _broad_ranges() -> tuple[FeatureRange, ...]:
    spo = sp.BROAD_STEPS_PER_ORBIT
    return (
        FeatureRange("chief_altitude", *sp.BROAD_ALTITUDE_KM, "km"),
        FeatureRange("chief_inclination", *sp.BROAD_INCLINATION_DEG, "deg"),
        FeatureRange("chief_eccentricity", *sp.BROAD_ECCENTRICITY, ""),
        FeatureRange("steps_per_orbit", spo * (1 - STEPS_PER_ORBIT_SLACK),
                     spo * (1 + STEPS_PER_ORBIT_SLACK), "steps"),
        FeatureRange("r_koz", *sp.BROAD_R_KOZ_M, "m"),
        FeatureRange("beta", *sp.BROAD_BETA, ""),
        FeatureRange("x0_offset", 0.0, Q_SIGMA, "nav sigma"),
    )


def distribution_ranges(distributions: tuple[str, ...]) -> tuple[FeatureRange, ...]:
    """Per feature, the hull of its ranges over the sampler's `distributions` (the broad
    ranges contain the paper's, so the hull is their union)."""
    by = {"paper": _paper_ranges, "broad": _broad_ranges}
    sets = [by[d]() for d in distributions]
    return tuple(FeatureRange(rs[0].name, min(r.lo for r in rs), max(r.hi for r in rs),
                              rs[0].unit) for rs in zip(*sets, strict=True))


TRAINING_DISTRIBUTIONS: dict[str, tuple[str, ...]] = {
    "waypointer": ("paper", "broad"), "reasoner": ("paper",)}
"""Per learned stage, the sampler distributions its shipped model was trained on (the
waypointer's model card lists its datasets' distributions; a test keeps the two equal)."""

TRAINING_RANGES: dict[str, tuple[FeatureRange, ...]] = {
    s: distribution_ranges(TRAINING_DISTRIBUTIONS[s]) for s in LEARNED_STAGES}
"""Per learned stage, the training range of each scenario feature (module docstring)."""


def eccentricity_effect_m(e: float, argp_samples: int = 24, tau_samples: int = 400) -> float:
    """The largest change [m] of the RTN position that the J2 STM predicts for a corner
    state of a domain box (Table 1) when the training chief's eccentricity is replaced by
    `e`, over the reasoner's training horizon (0 to N_MAX steps of DT_S plus one orbit) and
    over the chief's argument of perigee (module docstring)."""
    chief = _training_chief()
    tau = np.linspace(0.0, N_MAX * DT_S + chief.period_s, tau_samples)
    corners = np.array([[0.0, lam, 0.0, v, 0.0, v] for b in DOMAIN_BOXES.values()
                        for lam in b.dlambda_m for v in (*b.ei_m, *(-w for w in b.ei_m))])
    worst = 0.0
    for argp in np.linspace(0.0, 2.0 * math.pi, argp_samples, endpoint=False):
        pos = []
        for ecc in (chief.e, e):
            k = KeplerElements(chief.a_m, ecc, chief.i_rad, chief.raan_rad, argp,
                               chief.mean_anomaly_rad)
            m = np.einsum("tij,tjk->tik", rtn_map(k, tau)[:, :3], stm_j2(k, 0.0, tau))
            pos.append(np.einsum("tik,xk->txi", m, corners))
        worst = max(worst, float(np.max(np.linalg.norm(pos[1] - pos[0], axis=-1))))
    return worst


def x0_offset_sigma(scenario: Scenario) -> float:
    """The largest offset of x0's components from the nearest point of its nearest domain,
    each in units of its navigation standard deviation at x0's range (module docstring)."""
    ch = scenario.chief
    kep = KeplerElements.from_degrees(ch.a_m, ch.e, ch.i_deg, ch.raan_deg, ch.argp_deg,
                                      ch.mean_anomaly_deg)
    x0 = np.asarray(scenario.x0_roe_m, float)
    scale = domain_scale(scenario.r_koz_m)
    dom = list(DOMAIN_BOXES)[int(np.argmin(distances(x0, scale)))]
    rho = float(np.linalg.norm(rtn_map(kep, np.array([0.0]))[0, :3] @ x0))
    std = rho * nav_std_coeffs(scenario.beta)
    off = np.abs(x0 - nearest_point(x0, dom, scale))
    return float(np.max(off / std)) if rho > 0.0 else math.inf


def scenario_features(scenario: Scenario) -> dict[str, float]:
    """The features of TRAINING_RANGES of a scenario."""
    ch = scenario.chief
    kep = KeplerElements.from_degrees(ch.a_m, ch.e, ch.i_deg, ch.raan_deg, ch.argp_deg,
                                      ch.mean_anomaly_deg)
    return {"chief_altitude": (ch.a_m - R_E_M) / 1e3, "chief_inclination": ch.i_deg,
            "chief_eccentricity": ch.e, "steps_per_orbit": kep.period_s / scenario.dt_s,
            "r_koz": scenario.r_koz_m, "beta": scenario.beta,
            "x0_offset": x0_offset_sigma(scenario)}


def out_of_distribution(scenario: Scenario, stages: tuple[str, ...] = LEARNED_STAGES
                        ) -> list[OutOfRange]:
    """Every (stage, feature) of `scenario` outside that stage's training range."""
    feats = scenario_features(scenario)
    out = []
    for stage in stages:
        for r in TRAINING_RANGES[stage]:
            v = feats[r.name]
            if not (r.lo <= v <= r.hi) or not math.isfinite(v):
                out.append(OutOfRange(stage, r.name, float(v), r.lo, r.hi, r.unit))
    return out
