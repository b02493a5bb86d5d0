"""Default Monte Carlo draws per burn of the safety report and its propagation methods
(light: the CLI reads them for its help text without importing the report's numerics)."""

from ..errors import InputError

MC_DRAWS_VERIFY = 2000   # verify's default Monte Carlo draws per burn
MC_DRAWS_PLAN = 500      # plan: a few tenths of a second of the safety report's time
MC_METHODS = ("tangent", "nonlinear")  # how the truth Monte Carlo propagates its draws
MC_METHOD_DEFAULT = "tangent"            # (safety.montecarlo.truth_drift_hits)


def check_mc_method(method: str, field: str = "mc_method") -> str:
    """`method` if it is one of MC_METHODS, else InputError naming `field`."""
    if method not in MC_METHODS:
        raise InputError(field, f"expected a Monte Carlo method, one of "
                         f"{', '.join(MC_METHODS)}, got {method!r}")
    return method
