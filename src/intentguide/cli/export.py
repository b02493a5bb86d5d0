"""Verb `export`: a trajectory JSON as a standard file (docs/FORMATS.md): CCSDS OEM 3.0
(`oem`, KVN; `oem-xml`), CSV of the relative RTN states and burns (`csv`), the burn table
alone (`burns-csv`), or the maneuver plan as a CCSDS OPM 3.0 (`opm`). Every format flies
the trajectory's burn plan (`scp.burns`: impulses below --min-impulse-mps removed, the
states re-propagated and re-verified). A trajectory that is not a valid plan (not
converged, failed verification, or a burn plan that fails re-verification:
`export.validity`) is refused with exit 3 unless --allow-unverified, and then each file
says so in its first comment lines."""

from __future__ import annotations

import sys
from pathlib import Path

import typer

from ..errors import InputError
from ..limits import MAX_SAMPLES_PER_STEP
from .common import (
    EXIT_NOT_CONVERGED,
    MIN_IMPULSE_OPTION,
    check_out_file,
    check_size,
    command,
    console,
    read_trajectory,
)

FORMATS = ("oem", "oem-xml", "csv", "burns-csv", "opm")


def beside(out: Path, tag: str, default_suffix: str) -> Path:
    """The second file of a format, beside --out: NAME.TAG.SUFFIX (burns of `csv`, the
    chief's OEM of `oem`)."""
    return out.with_name(f"{out.stem}.{tag}{out.suffix or default_suffix}")


@command("export")
def export_cmd(
    trajectory: Path = typer.Argument(..., help="trajectory JSON (from plan, solve, "
                                      "propagate)"),
    fmt: str = typer.Option(..., "--format", help="oem (CCSDS OEM 3.0 KVN: deputy in --out, "
                            "chief in NAME.chief.oem) | oem-xml | csv (relative RTN "
                            "states + NAME.burns.csv) | burns-csv (the burn table: UTC, "
                            "RTN delta-v, magnitude) | opm (maneuvers)"),
    out: Path = typer.Option(..., "--out", help="file to write"),
    samples_per_step: int = typer.Option(10, "--samples-per-step", help="oem: states per "
                                         "step between nodes (dense along the arcs), at "
                                         f"most {MAX_SAMPLES_PER_STEP}"),
    mass_kg: float = typer.Option(100.0, "--mass-kg", help="opm: deputy wet mass, for "
                                  "MAN_DELTA_MASS"),
    isp_s: float = typer.Option(220.0, "--isp-s", help="opm: specific impulse, for "
                                "MAN_DELTA_MASS"),
    min_impulse_mps: float | None = MIN_IMPULSE_OPTION,
    allow_unverified: bool = typer.Option(False, "--allow-unverified", help="export a "
                                          "trajectory that did not converge or failed "
                                          "verification; the files then say so in a "
                                          "comment"),
) -> None:
    """Export a trajectory as CCSDS OEM/OPM or CSV (absolute times from the scenario's
    epoch_utc; OEM/OPM need it). A trajectory that did not converge or failed verification
    is refused (exit 3) unless --allow-unverified."""
    from ..export import (
        ExportRefused,
        burns_csv,
        ephemeris_of,
        export_notes,
        oem_kvn,
        oem_xml,
        opm_kvn,
        relative_csv,
    )
    from ..schemas import write_bytes_atomic
    from ..scp.burns import burn_plan

    if fmt not in FORMATS:
        raise InputError("--format", f"expected one of {', '.join(FORMATS)} (got {fmt!r})")
    if out.is_dir():
        raise InputError("--out", f"{str(out)!r} is a directory, expected a file")
    check_out_file(out)
    check_size("--samples-per-step", samples_per_step, MAX_SAMPLES_PER_STEP,
               "states per step")
    traj = read_trajectory(trajectory)
    plan = burn_plan(traj, traj.min_impulse_mps if min_impulse_mps is None
                     else min_impulse_mps)
    try:
        notes = export_notes(traj, allow_unverified, plan)
    except ExportRefused as exc:  # read and understood, not a plan: exit 3, nothing written
        print(f"error: {exc.field}: {exc.reason}; nothing exported (pass --allow-unverified "
              "to export it anyway, marked in the file)", file=sys.stderr)
        raise typer.Exit(code=EXIT_NOT_CONVERGED) from None
    files: dict[Path, str] = {}
    if fmt == "csv":
        files[out] = relative_csv(traj, notes, plan)
        files[beside(out, "burns", ".csv")] = burns_csv(traj, notes, plan)
    elif fmt == "burns-csv":
        files[out] = burns_csv(traj, notes, plan)
    else:
        eph = ephemeris_of(traj, samples_per_step, plan)
        if fmt == "opm":
            files[out] = opm_kvn(eph, mass_kg, isp_s, notes)
        else:  # one object per OEM: the deputy in --out, the chief beside it
            write = oem_xml if fmt == "oem-xml" else oem_kvn
            files[out] = write(eph, "deputy", notes)
            files[beside(out, "chief", ".oem" if fmt == "oem" else ".xml")] = write(
                eph, "chief", notes)
    written: list[Path] = []
    for path, text in files.items():  # every file built before the first is written
        try:
            write_bytes_atomic(path, text.encode())
        except OSError as exc:  # none of the files stays behind
            for p in written:
                p.unlink(missing_ok=True)
            raise InputError("--out", f"cannot write {str(path)!r}: "
                             f"{exc.strerror or exc}") from None
        written.append(path)
    for note in notes:
        print(note, file=sys.stderr)
    console.print(plan.summary(), markup=False)
    for path in written:
        console.print(f"wrote {path}", markup=False)
