"""The three stage interfaces of the pipeline and their heuristic implementations.

reasoner (scenario, intent) -> plan, and its K ranked proposals for the decision stage
(`decision.propose.Proposer`); waypointer (scenario, plan) -> waypoints;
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

from collections.abc import Callable, Mapping, Sequence
from dataclasses import replace
from typing import Any, Protocol, runtime_checkable

import numpy as np

from .. import seeds
from ..decision.propose import OnFirst, Proposal, Proposals, check_search
from ..decision.select import scored, strict_best
from ..errors import InputError
from ..intent.limits import Admit
from ..learning.reasoning.reasoner import neural_reasoner
from ..learning.waypoints.predict import neural_waypointer
from ..metrics.trajectory import MeasuredSolution, measure
from ..scenario.admissibility import start_sequences
from ..scenario.context import ScenarioContext
from ..scenario.heuristics import heuristic_plan, heuristic_waypoints
from ..schemas import PLAN_SCHEMA, Plan, Scenario, Waypoints
from ..scp import api as scp_api
from ..scp.solver import SCPSettings
from ..seeds import stream_rng
from .overrides import check_waypoints_override

HEURISTIC_DRAWS_PER_PROPOSAL = 20
"""Draws of the heuristic stream tried per wanted proposal before it stops looking for
distinct plans (a scenario may have fewer distinct admissible answers than K)."""


@runtime_checkable
class Reasoner(Protocol):
    """Reasoning stage: a behaviour sequence and t_f for the scenario and intent, and the
    K ranked proposals of the decision stage (`decision.propose.Proposer`)."""

    @property
    def name(self) -> str: ...

    def plan(self, scenario: Scenario, intent: list[str]) -> Plan: ...

    def propose(self, scenario: Scenario, intent: Sequence[str], k: int, *,
                on_first: OnFirst | None = None, admit: Admit | None = None
                ) -> Proposals: ...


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
        # The intent is deliberately not echoed: naming its metrics in the reason would
        # count as intent-reasoning agreement in the end-to-end evaluation.
        plan = heuristic_plan(scenario, stage_rng(self.seed, seeds.REASONER_STAGE))
        return plan.model_copy(update={"reasoning": plan.reasoning
                                       + " The intent is not used by this baseline."})

    def propose(self, scenario: Scenario, intent: Sequence[str], k: int, *,
                on_first: OnFirst | None = None, admit: Admit | None = None
                ) -> Proposals:
        """The first k distinct plans of the seeded stream: proposal 0 is `plan` (the same
        generator state), the next ones continue the stream. With an intent's answer
        filter `admit`: k distinct answers it allows, drawn uniformly from them by the
        same seeded stream. `on_first` is not called (every plan is drawn at once)."""
        del on_first
        check_search(k)
        if admit is not None:
            return Proposals(self._admitted(scenario, k, admit))
        first = self.plan(scenario, list(intent))
        rng = stage_rng(self.seed, seeds.REASONER_STAGE)
        heuristic_plan(scenario, rng)  # the draw of `first`: the stream continues after it
        out = [Proposal(first, 0, None)]
        seen = {(tuple(first.b_seq), first.tf_s)}
        for _ in range(k * HEURISTIC_DRAWS_PER_PROPOSAL):
            if len(out) == k:
                break
            p = heuristic_plan(scenario, rng)
            key = (tuple(p.b_seq), p.tf_s)
            if key not in seen:  # the reason text depends on the start domain and mission
                seen.add(key)
                out.append(Proposal(p.model_copy(update={"reasoning": first.reasoning}),
                                    len(out), None))
        return Proposals(out)

    def _admitted(self, scenario: Scenario, k: int, admit: Admit) -> list[Proposal]:
        start, specs = start_sequences(scenario)
        ctx = ScenarioContext.of(scenario)
        allowed = [(s, n) for s in specs
                   for n in range(ctx.n_range(s)[0], ctx.n_range(s)[1] + 1) if admit(s, n)]
        rng = stage_rng(self.seed, seeds.REASONER_STAGE)
        what = "any mission" if scenario.mission is None else f"the {scenario.mission} mission"
        out = []
        for r, j in enumerate(rng.permutation(len(allowed))[:k]):
            spec, n = allowed[int(j)]
            out.append(Proposal(Plan.model_validate({
                "schema": PLAN_SCHEMA, "tf_s": n * ctx.dt_s, "b_seq": list(spec.b_seq),
                "reasoning": (f"Random admissible behaviour sequence from domain {start!r} "
                              f"for {what} within the intent's rules (heuristic baseline)."),
                "source": "heuristic"}), r, None))
        return out


class HeuristicWaypointer:
    """Waypoints uniform in their target domains, durations uniform in the windows summing
    to the plan's N (`scenario.heuristics.heuristic_waypoints`)."""

    name = "heuristic"

    def __init__(self, seed: int = 0) -> None:
        stage_rng(seed, seeds.WAYPOINTER_STAGE)
        self.seed = int(seed)

    def waypoints(self, scenario: Scenario, plan: Plan) -> Waypoints:
        return heuristic_waypoints(scenario, plan, stage_rng(self.seed, seeds.WAYPOINTER_STAGE))


class SCPStageSolver:
    """The chance-constrained safe SCP (`scp.api.solve`) and its metrics
    (`metrics.trajectory.measure`); never raises on non-convergence, the status is the
    solution's."""

    name = "scp"

    def __init__(self, settings: SCPSettings | None = None) -> None:
        self.settings = settings

    def pinned(self) -> SCPStageSolver:
        return SCPStageSolver(replace(self.settings or SCPSettings(), waypoint_regions="none"))

    def solve(self, scenario: Scenario, waypoints: Waypoints, plan: Plan | None
              ) -> MeasuredSolution:
        """The solve; when the stage's waypoints moved (waypoint regions) and the pinned
        plan converged too, the one of the two that the scenario's intent prefers (strict
        lexicographic, `decision.select`): moving waypoints lowers the fuel the
        optimizer minimises, which may cost a higher-priority metric."""
        sol = scp_api.solve(scenario, waypoints, plan, self.settings)
        moved = measure(sol)
        alt = sol.pinned()
        if alt is None or scenario.intent is None:
            return moved
        pinned = measure(alt)
        return [moved, pinned][strict_best(scored([moved, pinned]), scenario.intent) or 0]


class StageEvaluator:
    """The decision stage's case evaluator of pipeline stages (`decision.evaluate`):
    `waypointer.waypoints`, the waypoint checks of `run.prepare`, `solver.solve`.
    Picklable when its stages are (the shipped ones are): a pool worker receives it
    once, with its loaded model, and keeps it."""

    def __init__(self, waypointer: Waypointer, solver: Solver) -> None:
        self.waypointer = waypointer
        self.solver = solver

    def __call__(self, scenario: Scenario, plan: Plan) -> MeasuredSolution:
        wps = self.waypointer.waypoints(scenario, plan)
        check_waypoints_override(scenario, plan, wps)
        return self.solver.solve(scenario, wps, plan)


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


def check_stages(reasoning: str, waypointer: str) -> None:
    """InputError `reasoning` / `waypointer` where a name is not a registered stage (what
    make_reasoner / make_waypointer raise), without loading a model."""
    _lookup(REASONERS, reasoning, "reasoning")
    _lookup(WAYPOINTERS, waypointer, "waypointer")


def make_reasoner(name: str, seed: int = 0) -> Reasoner:
    """The registered reasoner `name` (InputError `reasoning` listing the choices)."""
    return _lookup(REASONERS, name, "reasoning")(seed)


def make_waypointer(name: str, seed: int = 0) -> Waypointer:
    """The registered waypointer `name` (InputError `waypointer` listing the choices)."""
    return _lookup(WAYPOINTERS, name, "waypointer")(seed)
