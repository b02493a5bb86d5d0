"""What every rule of the scenario model needs of one scenario, computed once: the chief's
mean elements, its Keplerian period T, the node spacing dt and the mission, with the
admissible sequences, the phase windows and the admissible range of N that follow
(paper supplement, Tables 3-4; `missions` holds the tables themselves)."""

from __future__ import annotations

from dataclasses import dataclass

from ..astro.elements import KeplerElements
from ..schemas import Chief, Scenario
from .missions import (
    N_MAX,
    SequenceSpec,
    admissible_sequences,
    start_domains,
    tf_range_s,
    windows_steps,
)


def chief_elements(of: Chief | Scenario) -> KeplerElements:
    """The chief's mean elements (radians) of a scenario, or of its chief's file form
    (degrees): the one place they are computed."""
    chief = of.chief if isinstance(of, Scenario) else of
    return KeplerElements.from_degrees(chief.a_m, chief.e, chief.i_deg, chief.raan_deg,
                                       chief.argp_deg, chief.mean_anomaly_deg)


@dataclass(frozen=True)
class ScenarioContext:
    """The derived quantities of one scenario (module docstring)."""

    chief: KeplerElements
    period_s: float
    dt_s: float
    mission: str | None

    @classmethod
    def of(cls, scenario: Scenario) -> ScenarioContext:
        chief = chief_elements(scenario.chief)
        return cls(chief, float(chief.period_s), float(scenario.dt_s), scenario.mission)

    def sequences(self, start_domain: str | None) -> list[SequenceSpec]:
        """The mission's admissible sequences from start_domain (None: any)."""
        return admissible_sequences(self.mission, start_domain, period_s=self.period_s,
                                    dt_s=self.dt_s)

    def start_domains(self) -> list[str]:
        return start_domains(self.mission, period_s=self.period_s, dt_s=self.dt_s)

    def windows(self, spec: SequenceSpec) -> list[tuple[int, int]]:
        """Per-behaviour [lo, hi] step windows of spec (Table 3 at this T and dt)."""
        return windows_steps(spec, self.period_s, self.dt_s)

    def tf_range_s(self, spec: SequenceSpec) -> tuple[float, float]:
        return tf_range_s(spec, self.period_s, self.dt_s)

    def n_range(self, spec: SequenceSpec) -> tuple[int, int]:
        """(lo, hi) admissible N of spec: the window sums, hi capped at N_MAX."""
        w = self.windows(spec)
        return sum(a for a, _ in w), min(N_MAX, sum(b for _, b in w))
