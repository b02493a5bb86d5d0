"""The settings of a closed-loop simulation (`intentguide simulate`): how the guidance
re-plans, the error scale, and the faults, each checked at the boundary (InputError naming
the field)."""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass
from typing import Any

from ..errors import InputError

REPLAN_WAYPOINTS = ("domains", "pinned")
"""What a re-solve keeps of the remaining waypoints: their domains (a waypoint of the
learned or heuristic stages may move inside its domain box, as `plan`'s region solve lets
it; an operator's stays) or the plan's waypoint states themselves (every one pinned: the
plan's exact arrival states, at a delta-v cost)."""
REPLAN_MODES = ("every-burn", "none")
"""every-burn: at every node where the current plan burns, the remaining plan is re-solved
from the navigation estimate; none: the nominal burns are executed as planned (open loop)."""
SAFE_MODE_ACTIONS = ("resume", "stop")
"""After a safe-mode drift: resume the plan (its remaining schedule delayed by the drift) or
stop there (the run ends after the drift)."""
MIN_RESOLVE_STEPS = 2
"""A re-solve needs at least this many steps to the next waypoint: one impulse (3
components) cannot meet a waypoint's 4 to 6 equality constraints, two can. Nearer, the
current plan's burn is executed as it is (not a failure)."""
TERMINAL_TOL_M = 5.0
"""The final true state (mean qnsROE) is in the target domain when its distance to the last
waypoint's domain box (`scenario.domains.distance_to_domain`) is at most this [m]: the
navigation-grade tolerance of a start state's domain (interfaces.md, at least 5 m)."""
BURN_MIN_MPS = 1e-6
"""A commanded impulse of at least this [m/s] is a burn: executed (with the Gates error of
the separation model, whose fixed term ramps in below the minimum impulse,
`safety.covariance.fixed_weight`) and a re-solve point. Smaller ones are solver round-off
(1e-9 m/s and below in converged plans) and are not executed. The optimizer does use
impulses just below the 0.1 mm/s minimum impulse (0.094 mm/s in the default plan, 0.16 m of
da, 8 m along-track after 10 h), so they are flown."""
SAMPLES_PER_STEP = 20
"""Truth samples of the range per step (45 s at dt = 900 s): the minimum range and the
keep-out entries are read on them."""
MAX_THRUST_SCALE_SIGMA = 0.5
"""Largest --thrust-scale-sigma (a 50 % 1-sigma thrust error)."""
MAX_NAV_BIAS_SIGMA = 10.0
"""Largest --nav-bias-sigma (a navigation bias of 10 standard deviations)."""
MAX_ERROR_SCALE = 10.0
"""Largest --error-scale."""


@dataclass(frozen=True)
class SimSettings:
    """One simulation's choices. missed_burn: None, a burn index of the nominal plan (its
    nodes with |dv| >= the minimum impulse, in order) or "random" (one per run, uniform);
    thrust_scale_sigma: a per-run thrust scale error s ~ N(0, sigma^2), every executed burn
    (1 + s) times its command; nav_bias_sigma: a per-run constant navigation bias of b ~ N(0,
    sigma^2) standard deviations per component; safe_mode: None, "resume" or "stop" (a
    safe mode at a random node, uniform over the plan: no burn for the passive-safety
    horizon); error_scale: factor on the navigation and execution standard deviations (0:
    none, the plan flown in the truth without errors); replan_waypoints: REPLAN_WAYPOINTS."""

    replan: str = "every-burn"
    missed_burn: int | str | None = None
    thrust_scale_sigma: float = 0.0
    nav_bias_sigma: float = 0.0
    safe_mode: str | None = None
    error_scale: float = 1.0
    replan_waypoints: str = "domains"

    def __post_init__(self) -> None:
        if self.replan_waypoints not in REPLAN_WAYPOINTS:
            raise InputError("replan_waypoints", f"expected one of "
                             f"{', '.join(REPLAN_WAYPOINTS)} (got {self.replan_waypoints!r})")
        if self.replan not in REPLAN_MODES:
            raise InputError("replan", f"expected one of {', '.join(REPLAN_MODES)} "
                             f"(got {self.replan!r})")
        mb = self.missed_burn
        if mb is not None and mb != "random" and (isinstance(mb, bool)
                                                  or not isinstance(mb, int) or mb < 0):
            raise InputError("missed_burn", f"expected a burn index >= 0 or 'random' "
                             f"(got {mb!r})")
        for name, v, hi in (("thrust_scale_sigma", self.thrust_scale_sigma,
                             MAX_THRUST_SCALE_SIGMA),
                            ("nav_bias_sigma", self.nav_bias_sigma, MAX_NAV_BIAS_SIGMA),
                            ("error_scale", self.error_scale, MAX_ERROR_SCALE)):
            if isinstance(v, bool) or not isinstance(v, int | float) or not (
                    math.isfinite(v) and 0.0 <= v <= hi):
                raise InputError(name, f"expected a number in [0, {hi:g}] (got {v!r})")
        if self.safe_mode is not None and self.safe_mode not in SAFE_MODE_ACTIONS:
            raise InputError("safe_mode", f"expected one of {', '.join(SAFE_MODE_ACTIONS)} "
                             f"(got {self.safe_mode!r})")

    def to_dict(self) -> dict[str, Any]:
        return asdict(self)
