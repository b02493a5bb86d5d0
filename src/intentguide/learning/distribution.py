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
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..astro.constants import DT_S, R_E_M
from ..astro.elements import KeplerElements
from ..scenario import sampling as sp
from ..scenario.domains import DOMAIN_TOL_M, distances, domain_scale
from ..scenario.sampling import BETA_CHOICES, R_KOZ_CHOICES_M
from ..schemas import DEFAULT_CHIEF, Scenario

ALTITUDE_SLACK_KM = 10.0
"""A chief altitude within this of the training chief's counts as in distribution (the
period changes by < 0.2 %, the J2 rates by < 1 %)."""
INCLINATION_SLACK_DEG = 1.0
"""Inclination slack [deg] around the training chief's 51.64 deg."""
ECCENTRICITY_SLACK = 2.5e-4
"""Eccentricity slack around the training chief's 5.581e-4."""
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
        FeatureRange("chief_eccentricity", max(float(c["e"]) - ECCENTRICITY_SLACK, 0.0),
                     float(c["e"]) + ECCENTRICITY_SLACK, ""),
        FeatureRange("steps_per_orbit", spo * (1 - STEPS_PER_ORBIT_SLACK),
                     spo * (1 + STEPS_PER_ORBIT_SLACK), "steps"),
        FeatureRange("r_koz", min(R_KOZ_CHOICES_M), max(R_KOZ_CHOICES_M), "m"),
        FeatureRange("beta", min(BETA_CHOICES), max(BETA_CHOICES), ""),
        FeatureRange("x0_distance_to_domain", 0.0, DOMAIN_TOL_M, "m"),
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
        FeatureRange("x0_distance_to_domain", 0.0, DOMAIN_TOL_M, "m"),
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


def scenario_features(scenario: Scenario) -> dict[str, float]:
    """The features of TRAINING_RANGES of a scenario."""
    ch = scenario.chief
    kep = KeplerElements.from_degrees(ch.a_m, ch.e, ch.i_deg, ch.raan_deg, ch.argp_deg,
                                      ch.mean_anomaly_deg)
    x0 = np.asarray(scenario.x0_roe_m, float)
    return {"chief_altitude": (ch.a_m - R_E_M) / 1e3, "chief_inclination": ch.i_deg,
            "chief_eccentricity": ch.e, "steps_per_orbit": kep.period_s / scenario.dt_s,
            "r_koz": scenario.r_koz_m, "beta": scenario.beta,
            "x0_distance_to_domain": float(np.min(distances(
                x0, domain_scale(scenario.r_koz_m))))}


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
