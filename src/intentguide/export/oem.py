"""CCSDS Orbit Ephemeris Message 3.0 (CCSDS 502.0-B-3, ODM), KVN and XML (NDM/XML 4.0,
whose OEM schema is version 3.0).

One object per message (the standard's rule): the chief (one segment) or the deputy (one
segment per arc between burns, ephemeris.py). Units km and km/s as the standard requires;
TIME_SYSTEM = UTC; REF_FRAME = the scenario's eci_frame (GCRF or EME2000); CENTER_NAME =
EARTH.
"""

from __future__ import annotations

import xml.etree.ElementTree as ET
from collections.abc import Iterator, Sequence

from .. import VERSION_STRING
from ..astro.epochs import Epoch, utc_now_iso
from ..errors import InputError
from .ephemeris import Arc, Ephemeris

OEM_VERSION = "3.0"
"""CCSDS_OEM_VERS of the messages written: the version that CCSDS 502.0-B-3 defines."""
ORIGINATOR = "intentguide"
M_PER_KM = 1000.0
INTERPOLATION = "LAGRANGE"
MAX_INTERPOLATION_DEGREE = 7
XSD = "https://sanaregistry.org/r/ndmxml_unqualified/ndmxml-4.0.0-master-4.0.xsd"


def _epoch(eph: Ephemeris) -> Epoch:
    if eph.epoch is None:
        raise InputError("trajectory.scenario.epoch_utc", "is required for a CCSDS message "
                         "(absolute times); give the scenario an epoch_utc")
    return eph.epoch


def _comments(eph: Ephemeris, notes: Sequence[str] = ()) -> list[str]:
    """The header's comments: `notes` first (export.validity's warnings), then the burn
    plan's summary (what was removed below the minimum impulse) and where the states come
    from."""
    return [*notes, eph.plan.summary(),
            f"{VERSION_STRING}: chief and deputy states of the nonlinear two-body + J2 "
            f"truth (intentguide.astro.truth), started from {eph.source}",
            f"deputy impulses applied at {len(eph.burns)} nodes; the deputy's segments "
            "break at each burn (post-impulse first state)",
            f"J2 is taken about the z axis of {eph.scenario.eci_frame}"]


def _intl_designator(line1: str) -> str | None:
    """OBJECT_ID as CCSDS recommends (international designator YYYY-NNNP) from TLE line 1
    columns 10-17 (two-digit launch year: 57-99 -> 19xx, as the TLE convention)."""
    yy, rest = line1[9:11], line1[11:17].strip()
    if not (yy.isdigit() and rest):
        return None
    year = int(yy) + (1900 if int(yy) >= 57 else 2000)
    return f"{year}-{rest}"


def object_arcs(eph: Ephemeris, which: str) -> tuple[str, str, list[Arc]]:
    """(OBJECT_NAME, OBJECT_ID, segments) of "chief" or "deputy". An OEM holds one object
    (CCSDS 502.0-B-3 sec. 5.1), so each gets its own file."""
    if which == "deputy":
        return "DEPUTY", "DEPUTY", eph.deputy_arcs
    chief = (eph.scenario.input or {}).get("chief") or {}
    name = chief.get("name") or "CHIEF"
    obj_id = (_intl_designator(chief["line1"]) if chief.get("form") == "tle"
              and isinstance(chief.get("line1"), str) else None) or "CHIEF"
    return str(name), obj_id, [eph.chief]


def _metadata(eph: Ephemeris, name: str, obj_id: str, arc: Arc) -> list[tuple[str, str]]:
    ep = _epoch(eph)
    start, stop = ep.iso(float(arc.t_s[0])), ep.iso(float(arc.t_s[-1]))
    return [("OBJECT_NAME", name), ("OBJECT_ID", obj_id), ("CENTER_NAME", "EARTH"),
            ("REF_FRAME", eph.scenario.eci_frame), ("TIME_SYSTEM", "UTC"),
            ("START_TIME", start), ("USEABLE_START_TIME", start),
            ("USEABLE_STOP_TIME", stop), ("STOP_TIME", stop),
            ("INTERPOLATION", INTERPOLATION),
            ("INTERPOLATION_DEGREE", str(min(MAX_INTERPOLATION_DEGREE, arc.t_s.size - 1)))]


def _rows(eph: Ephemeris, arc: Arc) -> Iterator[tuple[str, list[str]]]:
    epochs = _epoch(eph).iso_list(arc.t_s)
    for text, s in zip(epochs, arc.states, strict=True):
        km = s / M_PER_KM
        yield text, [f"{v:.9f}" for v in km[:3]] + [f"{v:.12f}" for v in km[3:]]


def oem_kvn(eph: Ephemeris, which: str = "deputy", notes: Sequence[str] = ()) -> str:
    """The OEM of one object ("chief" or "deputy") in Keyword = Value Notation; `notes`
    are the header's first comments."""
    lines = [f"CCSDS_OEM_VERS = {OEM_VERSION}"]
    lines += [f"COMMENT {c}" for c in _comments(eph, notes)]
    lines += [f"CREATION_DATE = {utc_now_iso()}", f"ORIGINATOR = {ORIGINATOR}", ""]
    name, obj_id, arcs = object_arcs(eph, which)
    for arc in arcs:
        lines.append("META_START")
        lines += [f"{k} = {v}" for k, v in _metadata(eph, name, obj_id, arc)]
        lines += ["META_STOP", "", "COMMENT units: km, km/s"]
        lines += [" ".join([e, *vals]) for e, vals in _rows(eph, arc)]
        lines.append("")
    return "\n".join(lines)


def oem_xml(eph: Ephemeris, which: str = "deputy", notes: Sequence[str] = ()) -> str:
    """The OEM of one object ("chief" or "deputy") in NDM/XML 4.0 (unqualified schema, OEM
    version 3.0); `notes` are the header's first comments."""
    root = ET.Element("oem", {"xmlns:xsi": "http://www.w3.org/2001/XMLSchema-instance",
                              "xsi:noNamespaceSchemaLocation": XSD,
                              "id": "CCSDS_OEM_VERS", "version": OEM_VERSION})
    header = ET.SubElement(root, "header")
    for c in _comments(eph, notes):
        ET.SubElement(header, "COMMENT").text = c
    ET.SubElement(header, "CREATION_DATE").text = utc_now_iso()
    ET.SubElement(header, "ORIGINATOR").text = ORIGINATOR
    body = ET.SubElement(root, "body")
    name, obj_id, arcs = object_arcs(eph, which)
    for arc in arcs:
        seg = ET.SubElement(body, "segment")
        meta = ET.SubElement(seg, "metadata")
        for k, v in _metadata(eph, name, obj_id, arc):
            ET.SubElement(meta, k).text = v
        data = ET.SubElement(seg, "data")
        for text, vals in _rows(eph, arc):
            sv = ET.SubElement(data, "stateVector")
            ET.SubElement(sv, "EPOCH").text = text
            for key, v in zip(("X", "Y", "Z", "X_DOT", "Y_DOT", "Z_DOT"), vals, strict=True):
                ET.SubElement(sv, key, {"units": "km" if "DOT" not in key else "km/s"}).text = v
    ET.indent(root, space=" ")
    return '<?xml version="1.0" encoding="UTF-8"?>\n' + ET.tostring(root, "unicode") + "\n"
