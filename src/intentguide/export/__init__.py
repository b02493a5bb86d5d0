"""Standard outputs of a trajectory (docs/FORMATS.md): CCSDS OEM 3.0 (KVN or XML) of the
chief's and deputy's absolute states, CSV of the relative RTN states and of the burns,
and the maneuver plan as a CCSDS OPM 3.0 with maneuver blocks.

Frames, named in every file: absolute states in the scenario's `eci_frame` (GCRF or
EME2000); relative states and delta-v in the chief's RTN frame (R along the chief's
position, N along its orbital angular momentum, T = N x R). RTN is not CCSDS "LVLH"
(SANA: Z to nadir = -R, Y = -N, X = Y x Z); it is what CCSDS names RTN (alias RSW/RIC).

A trajectory that is not a valid plan is refused unless asked for, and then marked inside
the file (validity.py).
"""

from .ephemeris import Ephemeris, ephemeris_of
from .oem import oem_kvn, oem_xml
from .opm import opm_kvn
from .tables import burns_csv, relative_csv
from .validity import ExportRefused, export_notes

__all__ = ["Ephemeris", "ExportRefused", "burns_csv", "ephemeris_of", "export_notes", "oem_kvn",
           "oem_xml", "opm_kvn", "relative_csv"]
