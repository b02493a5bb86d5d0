"""intentguide: intent-aligned spacecraft guidance.

Reasoning -> waypoints -> chance-constrained safe SCP in quasi-nonsingular relative
orbital elements with J2. See README.md for the tour.
"""

__version__ = "0.1.0"
VERSION_STRING = f"intentguide {__version__}"
