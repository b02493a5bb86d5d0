"""The product's main job: intent -> plan -> waypoints -> safe trajectory, with the
operator's interception points (a plan in place of the reasoner's, waypoints in place of
the waypointer's). Every plan, whatever its source, is checked for admissibility and
every waypoint set against its plan before the solver runs. The result is typed (the
solve and its metrics, `metrics.trajectory.MeasuredSolution`; the verification report);
JSON is made by the front ends where they write a file or an HTTP answer."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

from ..decision.evaluate import DecisionEngine, solve_threads
from ..decision.explain import NO_PLAN
from ..decision.stage import Decision, check_plan_rules, decide, single_decision
from ..errors import InputError
from ..intent.limits import with_mission
from ..intent.model import Intent
from ..intent.resolve import metric_order
from ..learning.distribution import out_of_distribution
from ..metrics.trajectory import MeasuredSolution
from ..safety.start import check_start_clear
from ..scenario.admissibility import start_sequences
from ..scenario.context import chief_elements
from ..schemas import Plan, Scenario, Waypoints
from ..scp import verify as scp_verify
from ..scp.verify import VerifyReport
from ..vocab import METRICS
from .overrides import check_plan_override, check_waypoints_override
from .stages import Reasoner, Solver, StageEvaluator, Waypointer


@dataclass
class PipelineResult:
    plan: Plan
    waypoints: Waypoints
    trajectory: MeasuredSolution
    verification: VerifyReport | None
    plan_source: str        # "reasoner" | "override"
    waypoints_source: str   # "waypointer" | "override"
    decision: Decision[MeasuredSolution]  # every evaluated candidate, the choice
    ood: list[Any] = field(default_factory=list)  # learning.distribution.OutOfRange
    warnings: list[str] = field(default_factory=list)  # e.g. operator waypoints off a box

    def ood_warnings(self) -> list[str]:
        """One warning line per scenario feature outside a used learned stage's training
        range (`learning.distribution`), then the input warnings (an operator's waypoint
        outside its domain's box)."""
        return [f"warning: {o.message()}" for o in self.ood] + list(self.warnings)

    @property
    def status(self) -> str:
        """The trajectory's status; "no plan satisfies" when converged plans were
        evaluated but none meets every limit of the intent (`decision.satisfied`)."""
        if not self.decision.satisfied:
            return NO_PLAN
        return self.trajectory.status


def parse_intent(text: str | None, scenario: Scenario) -> list[str]:
    """Intent from `--intent a,b,c,d`, else the scenario's; InputError `intent` if neither
    or if it is not a permutation of the four metrics (`intent.metric_order`)."""
    return metric_order(text, scenario)


def check_start(scenario: Scenario) -> None:
    """The start state's checks before any stage runs: x0 within the x0 tolerance of a
    domain with an admissible sequence from there (else the real cause: x0 far from every
    domain, or dt_s / the chief period against the N_max cap), and x0 and its one-orbit
    free drift outside the keep-out zone (InputError naming `scenario.x0_roe_m`)."""
    start_sequences(scenario)
    check_start_clear(scenario, chief_elements(scenario.chief))


def prepare(scenario: Scenario, intent: list[str], reasoner: Reasoner, waypointer: Waypointer,
            plan_override: Plan | None = None, waypoints_override: Waypoints | None = None,
            warnings: list[str] | None = None) -> tuple[Scenario, Plan, Waypoints]:
    """The checked (scenario with intent, plan, waypoints): everything before the solver,
    so a caller can reject bad input before it writes or computes anything."""
    if sorted(intent) != sorted(METRICS):
        raise InputError("intent", f"expected a permutation of {','.join(METRICS)}")
    check_start(scenario)
    scenario = scenario.model_copy(update={"intent": list(intent)})
    plan = plan_override if plan_override is not None else reasoner.plan(scenario, intent)
    check_plan_override(scenario, plan)
    if waypoints_override is not None:
        check_waypoints_override(scenario, plan, waypoints_override,
                                 plan_from_reasoner=plan_override is None, warnings=warnings)
        wps = waypoints_override
    else:
        wps = waypointer.waypoints(scenario, plan)
        check_waypoints_override(scenario, plan, wps)
    return scenario, plan, wps


def verify_measured(solution: MeasuredSolution, mc: int = 0, seed: int = 0,
                    shared: Any = None) -> VerifyReport:
    """Independent verification of a solve (`scp.verify.verify` of its trajectory), its
    fuel metric recomputed from the impulses; `shared`: its truth drifts computed once
    (`scp.verify.plan_truth`), shared with the safety report."""
    return scp_verify.verify(solution.trajectory(), mc=mc, seed=seed, shared=shared)


def learned_out_of_distribution(scenario: Scenario, reasoner: Reasoner,
                                waypointer: Waypointer, plan_override: Plan | None,
                                waypoints_override: Waypoints | None) -> list[Any]:
    """The out-of-range features of the scenario for the neural stages this run uses (an
    overridden stage is not used)."""
    used = tuple(stage for stage, name, override in (
        ("reasoner", reasoner.name, plan_override),
        ("waypointer", waypointer.name, waypoints_override))
        if override is None and name == "neural")
    return out_of_distribution(scenario, used) if used else []


def run_pipeline(scenario: Scenario, intent: list[str], reasoner: Reasoner,
                 waypointer: Waypointer, solver: Solver, plan_override: Plan | None = None,
                 waypoints_override: Waypoints | None = None, verify: bool = True,
                 search: int = 1, workers: int = 1, wanted: Intent | None = None
                 ) -> PipelineResult:
    """Run the three stages (module docstring). Non-convergence is a status, not an error;
    bad input (an inadmissible plan, waypoints that do not fit it) is an InputError.

    Without overrides the reasoner's `search` proposals go through the decision stage
    (`decision.stage.decide`, `workers` processes, or one process solving on
    `decision.evaluate.solve_threads()` threads; search = 1 is the paper's single answer);
    an operator's plan or waypoints is the one candidate.

    `wanted`: the operator's intent file (`intent.Intent`, e.g. from `--intent-file` or
    `--intent-text`; `intent` is then its full order): its mission, rules and limits act in
    the decision (`decision.stage.decide`); an operator's plan must keep its rules and its
    trajectory its measured limits."""
    if wanted is not None:
        scenario = with_mission(scenario, wanted)

    if plan_override is None and waypoints_override is None:
        if sorted(intent) != sorted(METRICS):
            raise InputError("intent", f"expected a permutation of {','.join(METRICS)}")
        check_start(scenario)
        threads = solve_threads() if search > 1 else 1  # used with one worker only
        with DecisionEngine(StageEvaluator(waypointer, solver), workers, threads) as engine:
            dec = decide(scenario, intent, reasoner, engine, search, wanted)
        traj = dec.trajectory
        ver = verify_measured(traj) if verify else None
        return PipelineResult(dec.plan, traj.waypoints, traj, ver, "reasoner", "waypointer", dec,
                              learned_out_of_distribution(scenario, reasoner, waypointer,
                                                          None, None))
    warnings: list[str] = []
    scenario, plan, wps = prepare(scenario, intent, reasoner, waypointer, plan_override,
                                  waypoints_override, warnings)
    if wanted is not None:
        check_plan_rules(scenario, plan, wanted)
    # an operator's waypoints stay where they were given (the solver's settings say whether
    # a stage's waypoints may move)
    traj = (solver.pinned() if waypoints_override is not None else solver).solve(
        scenario, wps, plan)
    ver = verify_measured(traj) if verify else None
    return PipelineResult(plan, traj.waypoints, traj, ver,
                          "override" if plan_override is not None else "reasoner",
                          "override" if waypoints_override is not None else "waypointer",
                          single_decision(scenario, plan, traj, intent, wanted),
                          learned_out_of_distribution(scenario, reasoner, waypointer,
                                                      plan_override, waypoints_override),
                          warnings)
