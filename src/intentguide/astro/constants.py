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

# Burns (the Gates execution model, safety.covariance; the burn plan, scp.burns).
MIN_IMPULSE_MPS = 1e-4
"""Minimum impulse [m/s] of the execution model: a third of the 0.3 mm/s fixed Gates
execution error of any burn. The separation model's execution-error ramp uses it
(safety.covariance): the optimizer takes a smaller impulse to carry less of the fixed
error."""
MIN_IMPULSE_DEFAULT_MPS = 1e-6
"""Default of the operator's minimum impulse [m/s] (scp.burns): below it an impulse is the
conic solver's round-off (1e-6 m/s moves a state by about 2 mm per orbit), so removing it
leaves the plan valid (measured: the burn plans of 20 sampled heuristic solves at 3 orbits
of drift all re-verify at 1e-6 m/s, 13 of 20 at MIN_IMPULSE_MPS, docs/CONCEPTS.md)."""
MIN_IMPULSE_MAX_MPS = 1e-3
"""Largest minimum impulse [m/s] an operator may set: above the fixed execution error of any
burn, so that the setting removes round-off and impulse-bit residue, not manoeuvres."""
