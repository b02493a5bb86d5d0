"""Mission types as admissible domain sequences (paper supplement, Table 3).

Table 3 is declared once, as data (`MISSION_TABLE`): each mission has rows, each row three
phases, each phase a set of alternatives, an alternative being a transfer (src) -> (dst)
or a no-op "(src) -> ." that contributes no behaviour. A behaviour sequence is the chain of
Table-2 edges of one choice of alternative per phase (docs/CONCEPTS.md). Fixed typo
(project reading): ducking, phase 3, row 1 reads "(e) -> ." where the paper prints "(c) -> .".

Phase time windows (from the paper's public code) are in chief orbits and are
converted to integer steps of dt as [ceil(lo T / dt), floor(hi T / dt)]; the total is
bounded by N_MAX = 100 steps (Table 4). A sequence whose shortest duration exceeds N_MAX
is inadmissible. T is the chief's Keplerian period 2 pi / n from its mean semi-major axis
(`KeplerElements.period_s`; about 5505 s for the default chief), not the J2 draconic period.
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Sequence
from dataclasses import dataclass
from functools import lru_cache
from typing import Any

import numpy as np

from ..astro.constants import N_MAX
from ..astro.elements import KeplerElements
from ..errors import InputError
from ..schemas import DEFAULT_CHIEF, Chief
from ..vocab import BEHAVIORS, DOMAINS, MISSIONS
from .behaviors import edge_behaviors
from .domains import X0_TOL_M, domain_of


@dataclass(frozen=True)
class PhaseOption:
    """One alternative of a Table-3 cell: (src) -> (dst), or a no-op at src if dst is None."""

    src: str
    dst: str | None = None

    @property
    def noop(self) -> bool:
        return self.dst is None

    def __str__(self) -> str:
        return f"({self.src})->" + ("." if self.dst is None else f"({self.dst})")


@dataclass(frozen=True)
class Phase:
    """One cell of Table 3: the alternatives of a phase."""

    options: tuple[PhaseOption, ...]


@dataclass(frozen=True)
class MissionRow:
    """One row of Table 3: three phases."""

    phases: tuple[Phase, Phase, Phase]


def _t(src: str, dst: str | None = None) -> PhaseOption:
    return PhaseOption(src, dst)


def _row(*cells: Sequence[PhaseOption]) -> MissionRow:
    phases = tuple(Phase(tuple(c)) for c in cells)
    assert len(phases) == 3
    return MissionRow(phases)  # type: ignore[arg-type]


MISSION_TABLE: dict[str, tuple[MissionRow, ...]] = {
    "circumnavigation": (
        _row([_t("b", "a"), _t("c", "a"), _t("d", "a"), _t("e", "a")],
             [_t("a", "a")],
             [_t("a", "b"), _t("a", "c"), _t("a", "d"), _t("a", "e")]),
    ),
    "flyby": (
        _row([_t("c", "b"), _t("b")], [_t("b", "d")], [_t("d", "e"), _t("d")]),
        _row([_t("e", "d"), _t("d")], [_t("d", "b")], [_t("b", "c"), _t("b")]),
    ),
    "ducking": (
        _row([_t("b", "c"), _t("c")], [_t("c", "e")], [_t("e", "d"), _t("e")]),  # typo fixed
        _row([_t("d", "e"), _t("e")], [_t("e", "c")], [_t("c", "b"), _t("c")]),
    ),
}
assert tuple(MISSION_TABLE) == MISSIONS

PHASE_WINDOWS_ORBITS: dict[str, tuple[tuple[float, float], ...]] = {
    "circumnavigation": ((2.0, 5.0), (3.0, 5.0), (2.0, 5.0)),
    "flyby": ((2.0, 5.0), (6.0, 10.0), (2.0, 5.0)),
    "ducking": ((2.0, 5.0), (1.0, 2.0), (2.0, 5.0)),
}
"""Per-phase duration windows [orbits] of each mission (docs/CONCEPTS.md, "Missions")."""

DEFAULT_PERIOD_S = KeplerElements.from_degrees(**DEFAULT_CHIEF).period_s
"""T of the default chief (no function defaults to it: a scenario's T comes from its own
chief, `context.ScenarioContext`)."""


@dataclass(frozen=True)
class SequenceSpec:
    """One admissible behaviour sequence of Table 3.

    b_seq: the behaviours; domains: start domain then each behaviour's target domain
    (len(b_seq) + 1); phases: the phase index 0..2 of each behaviour; mission, row: the
    Table-3 row (0-based); options: the chosen alternative (0-based) of each of the three
    phases, in the order of `MISSION_TABLE` (a no-op is an alternative too).
    """

    b_seq: tuple[str, ...]
    domains: tuple[str, ...]
    phases: tuple[int, ...]
    mission: str
    row: int
    options: tuple[int, ...] = ()

    @property
    def start(self) -> str:
        return self.domains[0]


def chief_period_s(chief: Chief) -> float:
    """Keplerian period 2 pi / n [s] of a scenario's chief (schemas.Chief); inside the
    library use `scenario.context.ScenarioContext.of(scenario).period_s`."""
    return KeplerElements.from_degrees(chief.a_m, chief.e, chief.i_deg, chief.raan_deg,
                                       chief.argp_deg, chief.mean_anomaly_deg).period_s


def _enumerate(mission: str) -> list[SequenceSpec]:
    """Every chain of Table-3 alternatives (and Table-2 behaviours) of one mission."""
    out: list[SequenceSpec] = []
    for r, row in enumerate(MISSION_TABLE[mission]):
        cells = [list(enumerate(p.options)) for p in row.phases]
        for choice in itertools.product(*cells):
            domains: list[str] = [choice[0][1].src]
            per_phase: list[list[str]] = []
            ok = True
            for _, opt in choice:
                if opt.src != domains[-1]:
                    ok = False
                    break
                if opt.noop:
                    per_phase.append([])
                    continue
                bs = edge_behaviors(opt.src, opt.dst)  # type: ignore[arg-type]
                assert bs, f"Table 3 transfer {opt} is not an edge of Table 2"
                per_phase.append(bs)
                domains.append(opt.dst)  # type: ignore[arg-type]
            if not ok:
                continue
            slots = [(p, bs) for p, bs in enumerate(per_phase) if bs]
            for bseq in itertools.product(*(bs for _, bs in slots)):
                out.append(SequenceSpec(tuple(bseq), tuple(domains),
                                        tuple(p for p, _ in slots), mission, r,
                                        tuple(i for i, _ in choice)))
    return out


TABLE3_SEQUENCES: dict[str, tuple[SequenceSpec, ...]] = {m: tuple(_enumerate(m))
                                                         for m in MISSIONS}
"""All sequences of Table 3 before the N_MAX filter, by mission."""


def windows_steps(spec: SequenceSpec, period_s: float, dt_s: float
                  ) -> list[tuple[int, int]]:
    """Duration window [lo, hi] in steps of each behaviour of spec (its phase's window).

    lo = ceil(lo_orbits T / dt), hi = min(floor(hi_orbits T / dt), N_MAX); a 1e-9 slack
    keeps exact multiples from rounding the wrong way.
    """
    out = []
    for p in spec.phases:
        lo_o, hi_o = PHASE_WINDOWS_ORBITS[spec.mission][p]
        lo = max(1, math.ceil(lo_o * period_s / dt_s - 1e-9))
        hi = min(N_MAX, math.floor(hi_o * period_s / dt_s + 1e-9))
        out.append((lo, hi))
    return out


def tf_range_s(spec: SequenceSpec, period_s: float, dt_s: float) -> tuple[float, float]:
    """(shortest, longest) total time [s] of spec: sums of the windows, longest capped at N_MAX."""
    w = windows_steps(spec, period_s, dt_s)
    lo = sum(a for a, _ in w)
    hi = min(sum(b for _, b in w), N_MAX)
    return lo * dt_s, hi * dt_s


def _feasible(spec: SequenceSpec, period_s: float, dt_s: float) -> bool:
    w = windows_steps(spec, period_s, dt_s)
    return all(a <= b for a, b in w) and sum(a for a, _ in w) <= N_MAX


@lru_cache(maxsize=256)
def _admissible(mission: str | None, start: str | None, period_s: float, dt_s: float
                ) -> tuple[SequenceSpec, ...]:
    missions = MISSIONS if mission is None else (mission,)
    return tuple(s for m in missions for s in TABLE3_SEQUENCES[m]
                 if (start is None or s.start == start) and _feasible(s, period_s, dt_s))


def _check_mission(mission: str | None, field: str = "scenario.mission") -> None:
    if mission is not None and mission not in MISSIONS:
        raise InputError(field, f"unknown mission {mission!r} (expected one of "
                         f"{', '.join(MISSIONS)})")


def admissible_sequences(mission: str | None, start_domain: str | None, *,
                         period_s: float, dt_s: float
                         ) -> list[SequenceSpec]:
    """Admissible sequences of `mission` (None: any mission) starting in `start_domain`
    (None: any start domain), in Table-3 order, without those longer than N_MAX steps."""
    _check_mission(mission)
    if start_domain is not None and start_domain not in DOMAINS:
        raise InputError("domain", f"unknown domain {start_domain!r} (expected one of "
                         f"{', '.join(DOMAINS)})")
    return list(_admissible(mission, start_domain, float(period_s), float(dt_s)))


def start_domains(mission: str | None, *, period_s: float, dt_s: float) -> list[str]:
    """Domains from which `mission` has at least one admissible sequence."""
    specs = admissible_sequences(mission, None, period_s=period_s, dt_s=dt_s)
    return [d for d in DOMAINS if any(s.start == d for s in specs)]


def _mission_words(mission: str | None) -> str:
    return "any mission" if mission is None else f"mission {mission!r}"


def no_sequence_error(mission: str | None, start: str, *, period_s: float, dt_s: float
                      ) -> InputError:
    """The real cause when no admissible sequence of `mission` starts in domain `start`:
    Table 3 has none from there (field `scenario.x0_roe_m`), or every one from there is
    longer than N_MAX steps of dt_s at the chief period T (field `scenario.dt_s`, naming
    T, the cap and the dt_s it would take)."""
    missions = MISSIONS if mission is None else (mission,)
    table = [s for m in missions for s in TABLE3_SEQUENCES[m] if s.start == start]
    if not table:
        starts = ", ".join(start_domains(mission, period_s=period_s, dt_s=dt_s)) or "none"
        return InputError("scenario.x0_roe_m", f"lies in domain {start!r}, where no "
                          f"sequence of {_mission_words(mission)} starts (start domains "
                          f"at this dt_s and chief period: {starts})")

    def shortest_orbits(spec: SequenceSpec) -> float:
        return sum(PHASE_WINDOWS_ORBITS[spec.mission][p][0] for p in spec.phases)

    best = min(table, key=lambda s: sum(a for a, _ in windows_steps(s, period_s, dt_s)))
    orbits = shortest_orbits(best)
    n_min = sum(a for a, _ in windows_steps(best, period_s, dt_s))
    if n_min <= N_MAX:  # not the cap: a phase window holds no whole step of dt_s
        return InputError("scenario.dt_s", f"{dt_s:g} s is too long for the chief period "
                          f"T = {period_s:.0f} s: a phase window of the sequences from x0's "
                          f"domain {start!r} holds no whole step (windows in "
                          f"docs/CONCEPTS.md, \"Missions\")")
    dt_need_s = min(shortest_orbits(s) for s in table) * period_s / N_MAX
    return InputError("scenario.dt_s", f"{dt_s:g} s is too short for the chief period "
                      f"T = {period_s:.0f} s: the shortest sequence of "
                      f"{_mission_words(mission)} from x0's domain {start!r} lasts "
                      f"{orbits:g} orbits = {n_min} steps, above the N_max = {N_MAX} step "
                      f"cap (Table 4); it takes dt_s >= {dt_need_s:.0f} s (or a chief with "
                      f"a period <= {N_MAX * dt_s / orbits:.0f} s)")


def no_domain_message(nearest: str, dist: float, tol_m: float, scale: float) -> str:
    """The text of the InputError for an x0 in no domain (at `scale`, `domains`)."""
    table = "Table 1" if scale == 1.0 else f"Table 1 (scaled x{scale:.4g} for the keep-out radius)"
    return (f"lies in no domain of {table} (nearest: {nearest!r} at {dist:.3g} m, "
            f"tolerance {tol_m:g} m)")


def check_sequence(b_seq: Sequence[str], x0_roe_m: Any, mission: str | None,
                   tol_m: float = X0_TOL_M, *, period_s: float, dt_s: float,
                   scale: float = 1.0) -> SequenceSpec:
    """The SequenceSpec of b_seq if it is admissible from x0 for `mission`, else InputError.

    The error explains the first violation: `scenario.x0_roe_m` when x0 lies in no domain
    within tol_m (the x0 tolerance: nearest domain and distance) or no sequence of the
    mission starts there, `scenario.dt_s` when sequences start there but none fits the
    N_MAX cap at this dt and chief period (`no_sequence_error`);
    `plan.b_seq[k]` naming behaviour k and its source domain with the allowed
    behaviours; `plan.b_seq` when the sequence stops before its mission is complete.
    """
    _check_mission(mission)
    for k, b in enumerate(b_seq):
        if b not in BEHAVIORS:
            raise InputError(f"plan.b_seq[{k}]", f"unknown behaviour {b!r} (expected one "
                             f"of {', '.join(BEHAVIORS)})")
    if len(b_seq) == 0:
        raise InputError("plan.b_seq", "must not be empty")
    x0 = np.asarray(x0_roe_m, float)
    name, nearest, dist = domain_of(x0, tol_m, scale)
    if name is None:
        raise InputError("scenario.x0_roe_m", no_domain_message(nearest, dist, tol_m, scale))
    specs = admissible_sequences(mission, name, period_s=period_s, dt_s=dt_s)
    if not specs:
        raise no_sequence_error(mission, name, period_s=period_s, dt_s=dt_s)
    seq = tuple(b_seq)
    cur = name
    for k in range(len(seq)):
        nxt = [s for s in specs if s.b_seq[:k + 1] == seq[:k + 1]]
        if not nxt:
            allowed = sorted({s.b_seq[k] for s in specs if len(s.b_seq) > k},
                             key=BEHAVIORS.index)
            if any(len(s.b_seq) == k for s in specs):
                allowed.append("end of sequence")
            raise InputError(f"plan.b_seq[{k}]", f"{seq[k]!r} is not admissible from domain "
                             f"{cur!r} for {_mission_words(mission)} (allowed: "
                             f"{', '.join(allowed)})")
        specs = nxt
        cur = specs[0].domains[k + 1]
    done = [s for s in specs if len(s.b_seq) == len(seq)]
    if not done:
        expected = sorted({s.b_seq[len(seq)] for s in specs}, key=BEHAVIORS.index)
        raise InputError("plan.b_seq", f"is incomplete for {_mission_words(mission)}: it "
                         f"ends in domain {cur!r}; expected next: {', '.join(expected)}")
    return done[0]
