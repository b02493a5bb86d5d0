"""UTC epochs: ISO 8601 text <-> two-part Julian dates, leap seconds via ERFA.

A scenario's `epoch_utc` is t = 0; times in files are seconds since it (interfaces.md).
Seconds are SI seconds (added on TAI, so a leap second inside a plan is counted); the
ERFA two-part Julian dates (jd1, jd2) keep microsecond resolution.

UTC - TAI is known only where ERFA's leap-second table holds (from 1960 to a few years
after the table's release; ERFA calls other years "dubious"). An epoch outside is refused
(`EpochError`, one line): a leap second more or less there would move absolute states by
about 7.6 km along track in LEO. Inside the conversions ERFA's warnings are silenced (a
plan's end may reach past the table by hours); they never reach the terminal.
"""

from __future__ import annotations

import warnings
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import dataclass
from datetime import UTC, datetime, timedelta

import erfa
import numpy as np

SECONDS_PER_DAY = 86400.0
ISO_DECIMALS = 6  # microseconds in written epochs


class EpochError(ValueError):
    """An epoch text that is not ISO 8601 UTC, or a UTC instant whose UTC - TAI is not
    known (module docstring)."""


@contextmanager
def _quiet_erfa() -> Iterator[None]:
    """ERFA's "dubious year" warnings silenced (module docstring)."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", erfa.ErfaWarning)
        yield


def leap_seconds_known(year: int, month: int = 1, day: int = 1) -> bool:
    """Whether ERFA's leap-second table gives UTC - TAI on that date (not "dubious")."""
    with warnings.catch_warnings():
        warnings.simplefilter("error", erfa.ErfaWarning)
        try:
            erfa.dat(year, month, day, 0.0)
        except (erfa.ErfaWarning, erfa.ErfaError):
            return False
    return True


def _known_years() -> tuple[int, int]:
    """First and last year of ERFA's leap-second table (for the error message)."""
    first, last = 1960, datetime.now(UTC).year
    while leap_seconds_known(last + 1):
        last += 1
    while last > first and not leap_seconds_known(last):
        last -= 1
    return first, last


@dataclass(frozen=True)
class Epoch:
    """A UTC instant as an ERFA two-part Julian date (UTC quasi-JD, as erfa.dtf2d)."""

    jd1: float
    jd2: float

    @classmethod
    def parse(cls, text: str) -> Epoch:
        """ISO 8601 date-time in UTC: `2026-12-15T12:00:00Z`, `+00:00` or no offset
        (read as UTC); any other offset is refused, so that no local time slips in."""
        try:
            dt = datetime.fromisoformat(text.strip())
        except ValueError:
            raise EpochError(f"expected an ISO 8601 UTC date-time such as "
                             f"2026-12-15T12:00:00Z (got {text!r})") from None
        if dt.tzinfo is not None:
            if dt.utcoffset() != timedelta(0):
                raise EpochError(f"must be in UTC (offset Z or +00:00), got {text!r}")
            dt = dt.replace(tzinfo=None)
        if not leap_seconds_known(dt.year, dt.month, dt.day):
            first, last = _known_years()
            raise EpochError(f"{text!r}: UTC - TAI is known only from {first} to {last} "
                             "(ERFA's leap-second table); a leap second more or less "
                             "moves a LEO state about 7.6 km along track")
        sec = dt.second + dt.microsecond * 1e-6
        try:
            with _quiet_erfa():
                jd1, jd2 = erfa.dtf2d("UTC", dt.year, dt.month, dt.day, dt.hour, dt.minute,
                                      sec)
        except erfa.ErfaError as exc:  # pragma: no cover - datetime already checked fields
            raise EpochError(f"not a valid UTC date-time ({exc})") from None
        return cls(float(jd1), float(jd2))

    @classmethod
    def from_jd(cls, jd1: float, jd2: float) -> Epoch:
        return cls(float(jd1), float(jd2))

    def plus_s(self, t_s: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """UTC two-part JDs of self + t_s SI seconds (array), through TAI."""
        t = np.asarray(t_s, float)
        with _quiet_erfa():
            tai1, tai2 = erfa.utctai(self.jd1, self.jd2)
            return erfa.taiutc(np.full(t.shape, tai1), tai2 + t / SECONDS_PER_DAY)

    def tt(self, t_s: np.ndarray | float = 0.0) -> tuple[np.ndarray, np.ndarray]:
        """Terrestrial Time two-part JDs of self + t_s (for precession-nutation)."""
        t = np.asarray(t_s, float)
        with _quiet_erfa():
            tai1, tai2 = erfa.utctai(self.jd1, self.jd2)
            return erfa.taitt(np.full(t.shape, tai1), tai2 + t / SECONDS_PER_DAY)

    def seconds_since(self, other: Epoch) -> float:
        """SI seconds from other to self."""
        with _quiet_erfa():
            a1, a2 = erfa.utctai(self.jd1, self.jd2)
            b1, b2 = erfa.utctai(other.jd1, other.jd2)
        return float(((a1 - b1) + (a2 - b2)) * SECONDS_PER_DAY)

    def iso(self, t_s: float = 0.0, decimals: int = ISO_DECIMALS, zulu: bool = False) -> str:
        """ISO 8601 text of self + t_s, e.g. 2026-12-15T12:15:00.000000 (CCSDS: no zone
        letter, TIME_SYSTEM says UTC; zulu=True appends Z)."""
        return self.iso_list(np.array([t_s]), decimals, zulu)[0]

    def iso_list(self, t_s: np.ndarray, decimals: int = ISO_DECIMALS, zulu: bool = False
                 ) -> list[str]:
        """`iso` of self + each of t_s."""
        j1, j2 = self.plus_s(np.atleast_1d(np.asarray(t_s, float)))
        with _quiet_erfa():
            years, months, days, hmsf = erfa.d2dtf("UTC", decimals, j1, j2)
        out = []
        for y, mo, d, f in zip(years, months, days, hmsf, strict=True):
            h, mi, s, frac = (int(v) for v in f)
            text = f"{y:04d}-{mo:02d}-{d:02d}T{h:02d}:{mi:02d}:{s:02d}"
            if decimals > 0:
                text += f".{frac:0{decimals}d}"
            out.append(text + ("Z" if zulu else ""))
        return out


def utc_now_iso() -> str:
    """Now, UTC, to the second (CCSDS CREATION_DATE)."""
    return datetime.now(UTC).strftime("%Y-%m-%dT%H:%M:%S")
