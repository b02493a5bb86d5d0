"""Mission scenario model (paper supplement, Tables 1-4), declared once as data.

- `domains`: domains a-e (Table 1), membership, distances, sampling, bounded parametrisation.
- `behaviors`: the 11 behaviours as edges of the domain graph (Table 2).
- `missions`: mission types, phases, no-ops and phase windows (Table 3); admissibility.
- `sampling`: seeded randomised scenarios (Table 4).
- `context`: `ScenarioContext`, a scenario's chief elements, period, dt and windows,
  computed once.
- `admissibility`: the rules a plan and its waypoints must satisfy (x0's domain, the
  sequence, N, the waypoints' domains and steps).
- `heuristics`: heuristic reasoning and waypoint baselines.
"""

from .admissibility import check_plan, check_waypoints, start_sequences, x0_domain
from .behaviors import BEHAVIOR_EDGES, edge_behaviors, out_edges, target_domain
from .context import ScenarioContext, chief_elements
from .domains import (
    DOMAIN_BOXES,
    DOMAIN_TOL_M,
    REFERENCE_R_KOZ_M,
    X0_TOL_M,
    DomainBox,
    boxes,
    distance_to_domain,
    domain_of,
    domain_param_to_roe,
    domain_scale,
    ei_sign,
    roe_to_domain_param,
    sample_in_domain,
)
from .heuristics import (
    heuristic_plan,
    heuristic_waypoints,
    sample_durations,
)
from .missions import (
    MISSION_TABLE,
    N_MAX,
    PHASE_WINDOWS_ORBITS,
    SequenceSpec,
    admissible_sequences,
    check_sequence,
    chief_period_s,
    tf_range_s,
    windows_steps,
)
from .sampling import sample_case, sample_scenario

__all__ = [
    "BEHAVIOR_EDGES", "DOMAIN_BOXES", "DOMAIN_TOL_M", "X0_TOL_M", "MISSION_TABLE", "N_MAX",
    "PHASE_WINDOWS_ORBITS", "REFERENCE_R_KOZ_M", "DomainBox", "boxes", "domain_scale",
    "ScenarioContext", "SequenceSpec",
    "admissible_sequences", "chief_elements", "start_sequences", "x0_domain",
    "check_plan", "check_sequence", "check_waypoints", "chief_period_s",
    "distance_to_domain", "domain_of", "domain_param_to_roe", "edge_behaviors", "ei_sign",
    "heuristic_plan", "heuristic_waypoints", "out_edges", "roe_to_domain_param",
    "sample_case", "sample_durations", "sample_in_domain", "sample_scenario",
    "target_domain", "tf_range_s", "windows_steps",
]
