"""Default Monte Carlo draws per burn of the safety report (light: the CLI reads them for
its help text without importing the report's numerics)."""

MC_DRAWS_VERIFY = 2000   # verify's default Monte Carlo draws per burn
MC_DRAWS_PLAN = 500      # plan: a few tenths of a second of the safety report's time
