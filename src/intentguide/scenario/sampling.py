"""Randomised scenarios (paper supplement, Table 4).

Case `index` of `seed` draws, from its own generator
`np.random.default_rng(np.random.SeedSequence([seed, index]))` (so it depends only on
(seed, index)), in this order:
1. the chief's mean anomaly from linspace(0, 2 pi, 20) (other elements: DEFAULT_CHIEF);
2. r_koz in {20, 30, 40} m; 3. beta in {0.75, 1, 1.25, 1.5, 2};
4. the mission, uniform over the three types (drawn even when `mission` is given, so the
   other draws do not depend on whether it is forced);
5. a behaviour sequence, uniform over all admissible sequences of that mission over all
   start domains (Table 3); 6. x0 uniform in the sequence's start domain, random E/I sign;
7. the intent, a random permutation of the four metrics. dt is 900 s.

`distribution="broad"` (the broadened training distribution of the shipped
waypointer) draws from the same per-case generator, in this order: the chief's mean
anomaly uniform on [0, 360) deg, altitude uniform in BROAD_ALTITUDE_KM, inclination
uniform in BROAD_INCLINATION_DEG, eccentricity uniform in BROAD_ECCENTRICITY (RAAN and
argument of perigee: DEFAULT_CHIEF's; the mean J2 dynamics do not depend on RAAN, and the
mean-anomaly draw covers the argument of latitude), dt = the chief period / the paper's
steps per orbit (so the phase windows stay within N_max, as `scenario.inputs` derives
it); then, up to MAX_START_DRAWS times, r_koz uniform in BROAD_R_KOZ_M, beta uniform in
BROAD_BETA, the mission, the sequence and x0 as above (in the domains scaled for r_koz,
`domains.domain_scale`: above 40 m they grow with it), until the start is clear of the
keep-out zone (`safety.start`: x0 and its one-orbit free drift outside it; `plan`
refuses any other start, so it is no training case); then the intent.
"""

from __future__ import annotations

import math

import numpy as np

from ..astro.constants import DT_S, R_E_M
from ..astro.elements import KeplerElements
from ..astro.stm import free_drift_rtn
from ..errors import InputError
from ..schemas import DEFAULT_CHIEF, SCENARIO_SCHEMA, Scenario
from ..vocab import METRICS, MISSIONS
from .domains import domain_scale, sample_in_domain
from .missions import DEFAULT_PERIOD_S, SequenceSpec, admissible_sequences

MEAN_ANOMALY_GRID_RAD = np.linspace(0.0, 2.0 * math.pi, 20)
R_KOZ_CHOICES_M = (20.0, 30.0, 40.0)
BETA_CHOICES = (0.75, 1.0, 1.25, 1.5, 2.0)

DISTRIBUTIONS = ("paper", "broad")
"""Scenario distributions of the sampler (module docstring)."""
BROAD_ALTITUDE_KM = (350.0, 1250.0)
BROAD_INCLINATION_DEG = (0.5, 98.0)
"""Inclination range [deg]: qnsROE are singular at i = 0 (the scenario refuses it)."""
BROAD_ECCENTRICITY = (0.0, 0.01)
BROAD_R_KOZ_M = (10.0, 100.0)
BROAD_BETA = (0.75, 3.0)
BROAD_STEPS_PER_ORBIT = DEFAULT_PERIOD_S / DT_S
"""The paper's steps per chief orbit (= scenario.inputs.STEPS_PER_ORBIT)."""
MAX_START_DRAWS = 200
"""Most draws of (r_koz, beta, mission, sequence, x0) for a clear start (broad)."""
START_CHECK_ORBITS = 1.0
START_CHECK_SAMPLES_PER_ORBIT = 2000
"""The clear-start rule of `plan` (safety.start: START_DRIFT_ORBITS,
START_SAMPLES_PER_ORBIT; a test keeps them equal), applied to the sampler's sphere (the
safety layer sits above this one)."""


def case_rng(seed: int, index: int) -> np.random.Generator:
    """The generator of case `index` of `seed`: depends only on (seed, index)."""
    for name, v in (("seed", seed), ("index", index)):
        if isinstance(v, bool) or not isinstance(v, (int, np.integer)) or v < 0:
            raise InputError(name, f"must be a non-negative integer (got {v!r})")
    return np.random.default_rng(np.random.SeedSequence([int(seed), int(index)]))


def check_distribution(distribution: str, field: str = "distribution") -> str:
    """`distribution` if it is one of DISTRIBUTIONS, else an InputError naming `field`."""
    if distribution not in DISTRIBUTIONS:
        raise InputError(field, f"unknown distribution {distribution!r} (expected "
                         f"one of {', '.join(DISTRIBUTIONS)})")
    return distribution


def sample_case(seed: int, index: int, mission: str | None = None,
                distribution: str = "paper") -> tuple[Scenario, SequenceSpec]:
    """Scenario `index` of `seed` and the admissible sequence its x0 was drawn for."""
    if mission is not None and mission not in MISSIONS:
        raise InputError("mission", f"unknown mission {mission!r} (expected one of "
                         f"{', '.join(MISSIONS)})")
    rng = case_rng(seed, index)
    if check_distribution(distribution) == "broad":
        return _sample_broad(rng, mission, seed, index)
    chief = dict(DEFAULT_CHIEF)
    chief["mean_anomaly_deg"] = math.degrees(float(rng.choice(MEAN_ANOMALY_GRID_RAD)))
    r_koz = float(rng.choice(R_KOZ_CHOICES_M))
    beta = float(rng.choice(BETA_CHOICES))
    drawn = MISSIONS[int(rng.integers(len(MISSIONS)))]
    mission = drawn if mission is None else mission
    period_s = KeplerElements.from_degrees(**chief).period_s
    specs = admissible_sequences(mission, None, period_s=period_s, dt_s=DT_S)
    spec = specs[int(rng.integers(len(specs)))]
    x0 = sample_in_domain(rng, spec.start, None, domain_scale(r_koz))
    intent = [str(m) for m in rng.permutation(np.array(METRICS))]
    scenario = Scenario.model_validate({
        "schema": SCENARIO_SCHEMA, "chief": chief, "x0_roe_m": [float(v) for v in x0],
        "r_koz_m": r_koz, "beta": beta, "dt_s": DT_S, "mission": mission,
        "intent": intent})
    return scenario, spec


def _uniform(rng: np.random.Generator, lo_hi: tuple[float, float]) -> float:
    return float(rng.uniform(lo_hi[0], lo_hi[1]))


def _sample_broad(rng: np.random.Generator, mission: str | None, seed: int, index: int
                  ) -> tuple[Scenario, SequenceSpec]:
    chief = dict(DEFAULT_CHIEF)
    chief["mean_anomaly_deg"] = _uniform(rng, (0.0, 360.0))
    chief["a_m"] = R_E_M + 1e3 * _uniform(rng, BROAD_ALTITUDE_KM)
    chief["i_deg"] = _uniform(rng, BROAD_INCLINATION_DEG)
    chief["e"] = _uniform(rng, BROAD_ECCENTRICITY)
    kep = KeplerElements.from_degrees(**chief)
    dt_s = kep.period_s / BROAD_STEPS_PER_ORBIT
    n = int(math.ceil(START_CHECK_ORBITS * START_CHECK_SAMPLES_PER_ORBIT))
    t = np.linspace(0.0, START_CHECK_ORBITS * kep.period_s, n + 1)
    for _ in range(MAX_START_DRAWS):
        r_koz = _uniform(rng, BROAD_R_KOZ_M)
        beta = _uniform(rng, BROAD_BETA)
        drawn = MISSIONS[int(rng.integers(len(MISSIONS)))]
        mis = drawn if mission is None else mission
        specs = admissible_sequences(mis, None, period_s=kep.period_s, dt_s=dt_s)
        spec = specs[int(rng.integers(len(specs)))]
        x0 = sample_in_domain(rng, spec.start, None, domain_scale(r_koz))
        if float(np.min(np.linalg.norm(free_drift_rtn(kep, x0, t), axis=1))) < r_koz:
            continue
        intent = [str(m) for m in rng.permutation(np.array(METRICS))]
        scenario = Scenario.model_validate({
            "schema": SCENARIO_SCHEMA, "chief": chief, "x0_roe_m": [float(v) for v in x0],
            "r_koz_m": r_koz, "beta": beta, "dt_s": dt_s, "mission": mis, "intent": intent})
        return scenario, spec
    raise InputError("seed", f"broad case {index} of seed {seed} found no start clear of "
                     f"the keep-out zone in {MAX_START_DRAWS} draws")


def sample_scenario(seed: int, index: int, mission: str | None = None,
                    distribution: str = "paper") -> Scenario:
    """Randomised scenario `index` of `seed` (Table 4, or the broadened distribution); see
    the module docstring."""
    return sample_case(seed, index, mission, distribution)[0]
