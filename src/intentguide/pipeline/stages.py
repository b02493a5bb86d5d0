"""The three stage interfaces of the pipeline and their heuristic implementations.

reasoner (scenario, intent) -> plan; waypointer (scenario, plan) -> waypoints;
solver (scenario, waypoints, plan) -> the typed solve with its metrics
(`metrics.trajectory.MeasuredSolution`; its JSON is made only where a file or an HTTP
answer is written). The stages are registered by name
in one place, the `REASONERS` and `WAYPOINTERS` literals below (heuristic and the learned
`neural` ones; a caller may add its own); the pipeline and the CLI only see the protocols
and the registry.

Heuristic stages draw from `seeds.stream_rng(seed, stage)`
with stage = seeds.REASONER_STAGE or seeds.WAYPOINTER_STAGE, a fresh generator per call: the same
(scenario, seed) always gives the same plan and waypoints, and the seed (recorded in
run.json by the CLI) is all it takes to reproduce a run.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from typing import Any, Protocol, runtime_checkable

import numpy as np

from .. import seeds
from ..errors import InputError
from ..learning.reasoning.reasoner import neural_reasoner
from ..learning.waypoints.predict import neural_waypointer
from ..metrics.trajectory import MeasuredSolution
from ..schemas import Plan, Scenario, Waypoints
from ..scp.solver import SCPSettings
from ..seeds import stream_rng


@runtime_checkable
class Reasoner(Protocol):
    """Reasoning stage: a behaviour sequence and t_f for the scenario and intent."""

    name: str

    def plan(self, scenario: Scenario, intent: list[str]) -> Plan: ...


@runtime_checkable
class Waypointer(Protocol):
    """Waypoint stage: one waypoint (state, domain, steps) per behaviour of the plan."""

    name: str

    def waypoints(self, scenario: Scenario, plan: Plan) -> Waypoints: ...


@runtime_checkable
class Solver(Protocol):
    """Trajectory stage: the solve through the waypoints with its status and metrics."""

    name: str

    def solve(self, scenario: Scenario, waypoints: Waypoints, plan: Plan | None
              ) -> MeasuredSolution: ...

    def pinned(self) -> Solver:
        """The same solver with every waypoint pinned (an operator's waypoints)."""
        ...


def stage_rng(seed: int, stream: int) -> np.random.Generator:
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0:
        raise InputError("seed", f"must be a non-negative integer (got {seed!r})")
    return stream_rng(seed, stream)


class HeuristicReasoner:
    """The paper's heuristic baseline: a uniformly random admissible sequence from x0's
    domain for the scenario's mission, durations uniform in the phase windows
    (`scenario.heuristics.heuristic_plan`). It does not use the intent."""

    name = "heuristic"

    def __init__(self, seed: int = 0) -> None:
        stage_rng(seed, seeds.REASONER_STAGE)  # validate now
        self.seed = int(seed)

    def plan(self, scenario: Scenario, intent: list[str]) -> Plan:
        from ..scenario.heuristics import heuristic_plan

        # The intent is deliberately not echoed: naming its metrics in the reason would
        # count as intent-reasoning agreement in the end-to-end evaluation.
        plan = heuristic_plan(scenario, stage_rng(self.seed, seeds.REASONER_STAGE))
        return plan.model_copy(update={"reasoning": plan.reasoning
                                       + " The intent is not used by this baseline."})


class HeuristicWaypointer:
    """Waypoints uniform in their target domains, durations uniform in the windows summing
    to the plan's N (`scenario.heuristics.heuristic_waypoints`)."""

    name = "heuristic"

    def __init__(self, seed: int = 0) -> None:
        stage_rng(seed, seeds.WAYPOINTER_STAGE)
        self.seed = int(seed)

    def waypoints(self, scenario: Scenario, plan: Plan) -> Waypoints:
        from ..scenario.heuristics import heuristic_waypoints

        return heuristic_waypoints(scenario, plan, stage_rng(self.seed, seeds.WAYPOINTER_STAGE))


class SCPStageSolver:
    """The chance-constrained safe SCP (`scp.api.solve`) and its metrics
    (`metrics.trajectory.measure`); never raises on non-convergence, the status is the
    solution's."""

    name = "scp"

    def __init__(self, settings: SCPSettings | None = None) -> None:
        self.settings = settings

    def pinned(self) -> SCPStageSolver:
        from dataclasses import replace

        return SCPStageSolver(replace(self.settings or SCPSettings(), waypoint_regions="none"))

    def solve(self, scenario: Scenario, waypoints: Waypoints, plan: Plan | None
              ) -> MeasuredSolution:
        """The solve; when the stage's waypoints moved (waypoint regions) and the pinned
        plan converged too, the one of the two that the scenario's intent prefers (strict
        lexicographic, `metrics.selection`): moving waypoints lowers the fuel the
        optimizer minimises, which may cost a higher-priority metric."""
        from ..metrics.selection import strict_best
        from ..metrics.trajectory import measure
        from ..scp.api import solve

        sol = solve(scenario, waypoints, plan, self.settings)
        moved = measure(sol)
        alt = sol.pinned()
        if alt is None or scenario.intent is None:
            return moved
        pinned = measure(alt)
        return [moved, pinned][strict_best([moved, pinned], scenario.intent) or 0]


ReasonerFactory = Callable[[int], Reasoner]
WaypointerFactory = Callable[[int], Waypointer]

# The learned stages load their shipped models (intentguide/assets/models) when a factory
# is called; naming them here does not import torch.
REASONERS: dict[str, ReasonerFactory] = {"heuristic": HeuristicReasoner,
                                          "neural": neural_reasoner}
"""Reasoning stages by name; a factory takes the run's seed."""
WAYPOINTERS: dict[str, WaypointerFactory] = {"heuristic": HeuristicWaypointer,
                                             "neural": neural_waypointer}
"""Waypoint stages by name; a factory takes the run's seed."""


def _lookup(registry: Mapping[str, Any], name: str, field: str) -> Any:
    if name not in registry:
        raise InputError(field, f"unknown stage {name!r} (expected one of "
                         f"{', '.join(sorted(registry))})")
    return registry[name]


def make_reasoner(name: str, seed: int = 0) -> Reasoner:
    """The registered reasoner `name` (InputError `reasoning` listing the choices)."""
    return _lookup(REASONERS, name, "reasoning")(seed)


def make_waypointer(name: str, seed: int = 0) -> Waypointer:
    """The registered waypointer `name` (InputError `waypointer` listing the choices)."""
    return _lookup(WAYPOINTERS, name, "waypointer")(seed)
