"""The maneuver plan as a CCSDS Orbit Parameter Message 3.0 (CCSDS 502.0-B-3, KVN) of the
deputy: its state at the epoch and one maneuver block per burn.

Why OPM: it is the CCSDS message made to carry planned maneuvers with the state they
start from, in the same family as the OEM (same header, frames, time systems, and readers
such as ccsds-ndm or Orekit); the OEM has no maneuver section, and the newer OCM is a
superset few tools read yet. Each burn: MAN_EPOCH_IGNITION at its node, MAN_DURATION = 0
(the plan's impulses are instantaneous), MAN_REF_FRAME = RTN (the chief's RTN, in which
the SCP plans; CCSDS RTN, not LVLH), MAN_DV_1..3 in km/s. MAN_DELTA_MASS (< 0 by the
standard) comes from the rocket equation with the stated mass and specific impulse
(Tsiolkovsky: dm = -m (1 - exp(-dv / (Isp g0)))), which the plan itself does not model.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

from .. import VERSION_STRING
from ..astro.epochs import utc_now_iso
from ..astro.roe import rtn_basis
from ..errors import InputError
from .ephemeris import Ephemeris
from .oem import M_PER_KM, ORIGINATOR, _epoch

OPM_VERSION = "3.0"
"""CCSDS_OPM_VERS of the messages written: the version that CCSDS 502.0-B-3 defines."""
G0_MPS2 = 9.80665  # standard gravity (Isp convention)
DEFAULT_MASS_KG = 100.0
DEFAULT_ISP_S = 220.0  # a hydrazine monopropellant thruster


def opm_kvn(eph: Ephemeris, mass_kg: float = DEFAULT_MASS_KG, isp_s: float = DEFAULT_ISP_S,
            notes: Sequence[str] = ()) -> str:
    """The OPM of the deputy (module docstring); `notes` are the header's first comments."""
    if not (math.isfinite(mass_kg) and mass_kg > 0.0):
        raise InputError("mass_kg", f"must be a positive number (got {mass_kg})")
    if not (math.isfinite(isp_s) and isp_s > 0.0):
        raise InputError("isp_s", f"must be a positive number (got {isp_s})")
    ep = _epoch(eph)
    s0 = eph.deputy_arcs[0].states[0].copy()
    if eph.burns and eph.burns[0].t_s == 0.0:  # the state before the first burn
        s0[3:] -= rtn_basis(eph.chief.states[0]).T @ eph.burns[0].dv_rtn_mps
    km = s0 / M_PER_KM
    lines = [f"CCSDS_OPM_VERS = {OPM_VERSION}",
             *(f"COMMENT {c}" for c in [*notes, eph.plan.summary()]),
             f"COMMENT {VERSION_STRING}: deputy state at the epoch (nonlinear truth start, "
             f"from {eph.source}) and the planned impulses",
             f"CREATION_DATE = {utc_now_iso()}", f"ORIGINATOR = {ORIGINATOR}", "",
             "OBJECT_NAME = DEPUTY", "OBJECT_ID = DEPUTY", "CENTER_NAME = EARTH",
             f"REF_FRAME = {eph.scenario.eci_frame}", "TIME_SYSTEM = UTC", "",
             f"EPOCH = {ep.iso(0.0)}"]
    for key, v in zip(("X", "Y", "Z"), km[:3], strict=True):
        lines.append(f"{key} = {v:.9f} [km]")
    for key, v in zip(("X_DOT", "Y_DOT", "Z_DOT"), km[3:], strict=True):
        lines.append(f"{key} = {v:.12f} [km/s]")
    lines += ["", f"COMMENT wet mass {mass_kg:g} kg, Isp {isp_s:g} s (for MAN_DELTA_MASS "
              "only)", f"MASS = {mass_kg:.6f} [kg]"]
    mass = mass_kg
    for b in eph.burns:
        dv = float(math.fsum(v * v for v in b.dv_rtn_mps)) ** 0.5
        dm = -mass * (1.0 - math.exp(-dv / (isp_s * G0_MPS2)))
        mass += dm
        lines += ["", f"COMMENT burn at node {b.node}",
                  f"MAN_EPOCH_IGNITION = {ep.iso(b.t_s)}", "MAN_DURATION = 0.0 [s]",
                  f"MAN_DELTA_MASS = {dm:.9e} [kg]", "MAN_REF_FRAME = RTN"]
        for k, v in enumerate(b.dv_rtn_mps, start=1):
            lines.append(f"MAN_DV_{k} = {v / M_PER_KM:.15f} [km/s]")
    return "\n".join(lines) + "\n"
