"""The main job, written once for every front end: a checked plan request in, a plan outcome
out.

`plan_request` takes what a front end parsed (the scenario in any input form already
resolved by `scenario.inputs`, the intent, the overrides, the options) and checks every
option against its limit; `plan` runs the three stages with the decision stage
(`pipeline.run_pipeline`), the independent verification, the safety report and, when
asked, the figures, and collects the warnings a user must see. The CLI's `plan` and the
console's `/api/plan` call these two functions and only format the outcome (files and a
table; a JSON answer), so the same request gives the same plan, status, metrics, warnings
and candidates whichever front end asked. Every default (the search K, the Monte Carlo
draws, the waypoint regions) is set here.
"""

from __future__ import annotations

import math
import time
from collections.abc import Sequence
from contextlib import ExitStack
from dataclasses import dataclass, field, replace
from functools import lru_cache
from pathlib import Path
from typing import TYPE_CHECKING, Any

from ..errors import InputError
from ..limits import DEFAULT_SEARCH, MAX_MC, MAX_SEARCH, MAX_WORKERS
from ..safety.draws import MC_DRAWS_PLAN, MC_METHOD_DEFAULT, check_mc_method
from ..schemas import Plan, Scenario, Waypoints, json_safe

if TYPE_CHECKING:  # the solver stack is imported when a job runs, not with the front end
    from ..safety.report import SafetyReport
    from ..scp.trajectory import Trajectory

DEFAULT_MC = MC_DRAWS_PLAN
"""Monte Carlo draws per burn of a plan's safety report."""
DEFAULT_STAGE = "neural"
"""The reasoning and waypoint stages used unless another is named (the shipped models)."""
MAX_SEED = 2**32 - 1
SAFETY_MODEL_DEFAULT = "separation"


def check_count(name: str, value: int, lo: int, hi: int, what: str) -> None:
    """InputError `name` unless lo <= value <= hi (an integer option's limit)."""
    if value < lo:
        raise InputError(name, f"must be {'a non-negative' if lo == 0 else 'a positive'} "
                         f"integer (got {value})")
    if value > hi:
        raise InputError(name, f"at most {hi:,}{' ' + what if what else ''} (got {value:,})")


def with_drift_orbits(scenario: Scenario, drift_orbits: float | None) -> Scenario:
    """The scenario with the passive-safety horizon H [chief orbits] applied (None: the
    scenario's own); InputError `drift_orbits` outside (0, DRIFT_ORBITS_MAX]."""
    from ..safety.passive import DRIFT_ORBITS_MAX  # lazy: cli.pipeline loads jobs for `--help`

    if drift_orbits is None:
        return scenario
    if not (math.isfinite(drift_orbits) and 0.0 < drift_orbits <= DRIFT_ORBITS_MAX):
        raise InputError("drift_orbits", f"must lie in (0, {DRIFT_ORBITS_MAX:g}] chief "
                         f"orbits (got {drift_orbits!r})")
    return scenario.model_copy(update={"drift_orbits": float(drift_orbits)})


@dataclass(frozen=True)
class PlanRequest:
    """A checked plan request (`plan_request` builds it): the scenario (canonical form, the
    horizon applied), the intent, the stages, the operator's overrides and the options."""

    scenario: Scenario
    intent: tuple[str, ...]
    reasoning: str = DEFAULT_STAGE
    waypointer: str = DEFAULT_STAGE
    plan: Plan | None = None                 # the operator's plan (or from `behaviors`)
    behaviors: tuple[str, ...] | None = None  # the operator's behaviours, when given so
    waypoints: Waypoints | None = None       # the operator's waypoints
    seed: int = 0
    search: int = DEFAULT_SEARCH
    workers: int = 1
    verify: bool = True
    safety: bool = True
    mc: int = DEFAULT_MC
    safety_model: str = SAFETY_MODEL_DEFAULT
    waypoint_regions: str = "learned"
    missed_burn_safe: bool = False
    min_impulse_mps: float | None = None     # the burn plan's (None: scp.burns' default)
    wanted: Any = None                       # intent.Intent: limits, tie bands, rules
    understood: tuple[str, ...] = ()         # the parser's lines when given in words
    mc_method: str = MC_METHOD_DEFAULT       # how the truth Monte Carlo propagates draws

    @property
    def overridden(self) -> bool:
        """An operator's plan or waypoints: the one candidate, no search."""
        return self.plan is not None or self.waypoints is not None


def plan_request(scenario: Scenario, *, intent: Sequence[str] | str | None = None,
                 wanted: Any = None, understood: Sequence[str] = (),
                 reasoning: str = DEFAULT_STAGE, waypointer: str = DEFAULT_STAGE,
                 behaviors: Sequence[str] | None = None, plan: Plan | None = None,
                 waypoints: Waypoints | None = None, seed: int = 0,
                 search: int = DEFAULT_SEARCH, workers: int = 1, verify: bool = True,
                 safety: bool = True, mc: int = DEFAULT_MC,
                 drift_orbits: float | None = None,
                 safety_model: str = SAFETY_MODEL_DEFAULT,
                 waypoint_regions: str | None = None,
                 missed_burn_safe: bool = False,
                 min_impulse_mps: float | None = None,
                 mc_method: str = MC_METHOD_DEFAULT) -> PlanRequest:
    """The checked request of a plan (InputError naming the field: `intent`, `behaviors`,
    `plan`, `seed`, `search`, `workers`, `mc`, `drift_orbits`, `reasoning`, `waypointer`,
    `safety_model`, `waypoint_regions`, `mc_method`). The intent is a list of metric names or the
    comma-separated form (None: the scenario's), `wanted` the operator's intent object
    (`intent.Intent`: limits, tie bands, rules; from a file, an API object or words, whose
    parser lines are `understood`); waypoint regions default to "learned", and to "none"
    (pinned) with the operator's waypoints."""
    from ..pipeline import parse_intent, plan_from_behaviors
    from ..pipeline.stages import check_stages
    from ..scp.solver import operator_settings

    sc = with_drift_orbits(scenario, drift_orbits)
    text = intent if intent is None or isinstance(intent, str) else ",".join(intent)
    prio = parse_intent(text, sc)
    check_count("seed", seed, 0, MAX_SEED, "")
    check_count("search", search, 1, MAX_SEARCH, "proposals")
    check_count("workers", workers, 1, MAX_WORKERS, "worker processes")
    check_count("mc", mc, 0, MAX_MC, "draws per burn")
    check_mc_method(mc_method)
    check_stages(reasoning, waypointer)  # the names (the models load in `plan`)
    if behaviors is not None and plan is not None:
        raise InputError("plan", "give either behaviors or a plan, not both")
    if behaviors is not None:
        plan = plan_from_behaviors(sc, list(behaviors), field="behaviors")
    regions = waypoint_regions or ("none" if waypoints is not None else "learned")
    operator_settings(safety_model, regions, missed_burn_safe)  # checks the names
    if min_impulse_mps is not None:
        from ..scp.burns import check_min_impulse

        check_min_impulse(min_impulse_mps, "min_impulse_mps")
    return PlanRequest(sc, tuple(prio), reasoning, waypointer, plan,
                       tuple(behaviors) if behaviors is not None else None, waypoints,
                       seed, search, workers, verify, safety, mc, safety_model, regions,
                       missed_burn_safe, min_impulse_mps, wanted, tuple(understood),
                       mc_method)


@lru_cache(maxsize=16)
def reasoner_stage(name: str, seed: int) -> Any:
    """A registered reasoner, loaded once per process (the neural model takes seconds)."""
    from ..pipeline import make_reasoner

    return make_reasoner(name, seed)


@lru_cache(maxsize=16)
def waypointer_stage(name: str, seed: int) -> Any:
    """A registered waypointer, loaded once per process."""
    from ..pipeline import make_waypointer

    return make_waypointer(name, seed)


class Outcome:
    """What every job's outcome answers from its trajectory (no metrics there unless it
    converged: an iterate's numbers are no results, in every front end)."""

    trajectory: Trajectory

    @property
    def status(self) -> str:
        return self.trajectory.status

    @property
    def converged(self) -> bool:
        """The trajectory converged (a plan may still miss a limit of the intent)."""
        return self.trajectory.converged

    @property
    def metrics(self) -> dict[str, Any] | None:
        """The trajectory's metrics, None unless it converged."""
        m = self.trajectory.metrics
        return None if m is None else dict(m)


@dataclass
class PlanOutcome(Outcome):
    """What a plan produced, for any front end to format: the pipeline's typed result
    (its verification filled in when asked), the trajectory with its verification and
    burn-plan records (no metrics unless it converged), the safety report (None when not
    asked), the warnings a user must see, the figures (PNG bytes by name, when asked) and
    the wall times."""

    request: PlanRequest
    result: Any                       # pipeline.run.PipelineResult
    trajectory: Trajectory
    safety: SafetyReport | None
    warnings: list[str] = field(default_factory=list)
    figures: dict[str, bytes] = field(default_factory=dict)
    burns: Any = None                 # scp.burns.BurnPlan: the burns that are executed
    wall_s: float = 0.0
    safety_wall_s: float = 0.0

    @property
    def status(self) -> str:
        """The trajectory's, or "no plan satisfies" (`pipeline.run.PipelineResult.status`)."""
        return str(self.result.status)

    @property
    def ok(self) -> bool:
        """A plan: converged, within every limit and, where run, verified (exit code 0;
        else 3)."""
        ver = self.result.verification
        return self.status == "converged" and (ver is None or ver.passed)

    @property
    def diagnosis(self) -> str:
        """Why this is not a plan: the solver's diagnosis, or the limits the closest plan
        misses ("no plan satisfies: ..."); empty for a plan."""
        if self.status == "converged":
            return ""
        if self.converged:  # every converged candidate misses a limit
            return str(self.result.decision.reason)
        return str(self.result.trajectory.diagnosis or self.status)

    @property
    def stages(self) -> dict[str, str]:
        r = self.request
        return {"reasoner": "operator" if r.plan is not None else r.reasoning,
                "waypointer": "operator" if r.waypoints is not None else r.waypointer,
                "solver": "scp"}

    @property
    def search(self) -> int:
        """The proposals asked for (1 with an operator's plan or waypoints)."""
        return 1 if self.request.overridden else self.request.search

    def candidates_json(self) -> Any:
        """candidates.json (intentguide.candidates/1)."""
        return self.result.decision.candidates_json()

    def run_record(self, argv: Sequence[str], scenario: str, files: dict[str, Path],
                   plan_file: Path | None = None,
                   waypoints_file: Path | None = None) -> dict[str, Any]:
        """run.json of this outcome (`pipeline.record.run_record`)."""
        from ..pipeline.record import run_record

        r = self.request
        rs = reasoner_stage(r.reasoning, r.seed)
        ws = waypointer_stage(r.waypointer, r.seed)
        return run_record(
            argv=argv, scenario=scenario, intent=r.intent, seed=r.seed,
            reasoner=rs.name, waypointer=ws.name, plan_override=r.plan,
            plan_from_behaviors=r.behaviors is not None, plan_file=plan_file,
            waypoints_override=r.waypoints, waypoints_file=waypoints_file,
            result=self.result, files=files, search=r.search, workers=r.workers,
            drift_orbits=r.scenario.drift_orbits, mc=r.mc if r.safety else 0, models={
                "reasoner": getattr(rs, "model_dir", None) if r.plan is None else None,
                "waypointer": (getattr(ws, "model_dir", None)
                               if r.waypoints is None else None)})


def search_note(request: PlanRequest, result: Any) -> str | None:
    """The line a user reads when the search asked for more proposals than the scenario has
    admissible answers (the decision stage evaluated them all); None otherwise. The option
    is named in backticks, as in an InputError, so each front end shows its own name."""
    if request.overridden:
        return None  # the one candidate, no search
    n = len(result.decision.candidates)
    if n >= request.search:
        return None
    answers = result.decision.answers
    what = (f"the scenario has {answers} admissible answers" if answers is not None
            else f"the reasoner found {n} distinct admissible plans")
    return f"note: `search` {request.search} clipped to {n}: {what}"


def plan(request: PlanRequest, figures: bool = False) -> PlanOutcome:
    """Run a checked plan request (module docstring). Non-convergence and a failed
    verification are the outcome's status; bad input is an InputError raised before
    anything is solved. With `figures` the trajectory and safety figures are drawn in a
    forked worker (`jobs.background`, started before the models load so that it imports
    matplotlib meanwhile) beside the safety report and the verification, which share one
    truth drift (`scp.verify.plan_truth`); the report runs first, so that the safety figure
    is drawn while the verification runs, in the worker's second lane, beside the
    trajectory figure."""
    from ..intent.limits import with_mission
    from ..pipeline import SCPStageSolver, run_pipeline
    from ..pipeline.run import check_start
    from ..scp.burns import with_burn_plan
    from ..scp.certify import trajectory_safety
    from ..scp.solver import operator_settings
    from ..scp.verify import plan_truth, verify
    from .background import Background

    t0 = time.perf_counter()
    r = request
    # the start's checks (run_pipeline repeats them, cached) before a figure process starts
    check_start(r.scenario if r.wanted is None else with_mission(r.scenario, r.wanted))
    cfg = operator_settings(r.safety_model, r.waypoint_regions, r.missed_burn_safe)
    pngs: dict[str, Any] = {}
    safety = None
    with ExitStack() as stack:
        bg = stack.enter_context(Background()) if figures else None
        if bg is not None:  # forked now: the worker imports matplotlib while the models
            from ..plotting import warm_up  # load, then forks its second lane in that state

            bg.warm(warm_up)
        reasoner = reasoner_stage(r.reasoning, r.seed)  # loaded once per process
        waypointer = waypointer_stage(r.waypointer, r.seed)
        result = run_pipeline(r.scenario, list(r.intent), reasoner, waypointer,
                              SCPStageSolver(cfg), r.plan, r.waypoints, verify=False,
                              search=r.search, workers=r.workers, wanted=r.wanted)
        solved = result.trajectory.trajectory()  # with the metrics the verification checks
        # an iterate's numbers are no results, in every front end
        traj = solved if solved.converged else solved.without_metrics()
        if bg is not None:
            from ..plotting import trajectory_png

            pngs["trajectory"] = bg.submit(trajectory_png, traj)  # needs no verification
        shared = plan_truth(solved) if r.verify or r.safety else None  # one truth drift
        # the safety report first: its figure then renders while the verification runs,
        # instead of after it
        t1 = time.perf_counter()
        if r.safety:
            safety = trajectory_safety(solved, mc=r.mc, seed=r.seed, mc_method=r.mc_method,
                                       min_impulse_mps=r.min_impulse_mps, shared=shared)
            if bg is not None:
                from ..safety.figure import safety_png

                pngs["safety"] = bg.submit_beside(safety_png, safety)  # beside the other
        if r.verify:
            ver = verify(solved, shared=shared)
            result = replace(result, verification=ver)
            traj = traj.with_record("verification", json_safe(ver.to_dict()))
        t2 = time.perf_counter()
        traj, burns = with_burn_plan(traj, r.min_impulse_mps)  # what is executed
        drawn = {k: v.result() for k, v in pngs.items()}  # a failed figure fails here
    note = search_note(r, result)
    warnings = ([note] if note is not None else []) + result.ood_warnings()
    return PlanOutcome(r, result, traj, safety, warnings, drawn, burns,
                       time.perf_counter() - t0, t2 - t1)
