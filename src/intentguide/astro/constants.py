"""Physical constants, stated once (docs/CONCEPTS.md, "Chief, deputy and the RTN frame")."""

MU_M3PS2 = 3.986004415e14  # Earth's gravitational parameter [m^3/s^2] (EGM96/GGM)
R_E_M = 6378136.3  # Earth's equatorial radius [m]
J2 = 1.082635819197e-3  # Earth's second zonal harmonic [-]
MIN_PERIGEE_ALTITUDE_M = 100e3
"""Lowest perigee altitude of a chief orbit [m] above R_E_M: the Karman line; an orbit whose
perigee dips below it re-enters within a revolution or two, and its drag is no part of the
two-body + J2 model. Inputs below it are refused (schemas.Chief, scenario/inputs.py)."""

# Discretisation of the transfer problem (paper supplement, Table 4), defined once here.
DT_S = 900.0  # node spacing dt of every scenario [s] (Table 4)
N_MAX = 100  # longest transfer [steps of dt] (Table 4: N_max)
N_DRIFT = 50  # passive-safety drift samples per chief period (safety.passive, Table 4)
