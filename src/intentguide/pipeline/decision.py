"""The decision stage: propose K plans, evaluate each through the waypointer and the SCP,
choose the strict lexicographic best for the intent, explain the choice.

1. Propose (`proposals`): the neural reasoner's top K admissible answers by the model's
   log-likelihood (`learning.reasoning.propose`); the heuristic reasoner's first K
   distinct random admissible plans from its one seeded stream (`heuristic_proposals`);
   any other reasoner its single plan (K = 1). Rank 0 is always the reasoner's `plan`,
   so K = 1 is exactly the paper's single-answer pipeline.
2. Evaluate (`DecisionEngine`): each proposal through a case evaluator, a picklable
   callable (scenario, plan) -> typed outcome (`selection.Outcome`; `StageEvaluator`: the
   registered waypointer, the checks of `prepare`, the SCP stage, whose
   `metrics.trajectory.MeasuredSolution` is the solve with its metrics), serially for one
   worker, else in a process pool whose workers build the evaluator's stages (loaded
   models, solver settings) once and keep them for every later case; the outcomes come
   back pickled.
3. Select (`selection.strict_best`): the strict lexicographic best of the converged
   proposals, observation in the operator reading (zero observation steps is the worst
   observation); the paper-formula choice is reported beside it. None converged: no
   choice, the best attempt (smallest constraint violation) and its diagnosis.
4. Explain (`explain`): the reason, recomputable from the candidates' metrics.
"""

from __future__ import annotations

import inspect
import multiprocessing
import sys
import time
from collections.abc import Callable, Sequence
from concurrent.futures import Future, ProcessPoolExecutor
from dataclasses import dataclass, field
from typing import Any, Generic, TypeVar

from ..errors import InputError
from ..intent.limits import Admit, Pruning, allowed_answers, broken_rules, with_mission
from ..intent.model import Intent
from ..learning.reasoning.propose import Proposal
from ..metrics.trajectory import MeasuredSolution
from ..schemas import CANDIDATES_SCHEMA, Candidates, Plan, Scenario
from ..seeds import REASONER_STAGE
from .explain import explain
from .limits import LimitReport, select_within
from .overrides import check_plan_override, check_waypoints_override
from .selection import Outcome, best_attempt, strict_best, strict_order
from .stages import HeuristicReasoner, Solver, Waypointer, stage_rng

OutcomeT = TypeVar("OutcomeT", bound=Outcome)
"""The evaluator's outcome type (`MeasuredSolution` for the pipeline's stages)."""

CaseEvaluator = Callable[[Scenario, Plan], OutcomeT]
"""(scenario with intent, admissible plan) -> its typed outcome (status, metrics,
diagnosis, max_violation; the pipeline's: a `MeasuredSolution`)."""

HEURISTIC_DRAWS_PER_PROPOSAL = 20
"""Draws of the heuristic stream tried per wanted proposal before it stops looking for
distinct plans (a scenario may have fewer distinct admissible answers than K)."""


# --- propose -------------------------------------------------------------------------------
def heuristic_proposals(reasoner: HeuristicReasoner, scenario: Scenario, k: int,
                        admit: Admit | None = None) -> list[Proposal]:
    """The first k distinct plans of the heuristic reasoner's seeded stream: proposal 0 is
    `reasoner.plan` (the same generator state), the next ones continue the stream. With
    an intent's answer filter `admit`: k distinct answers it allows, drawn uniformly from
    them by the same seeded stream."""
    from ..scenario.heuristics import heuristic_plan

    if admit is not None:
        return _admitted_heuristic(reasoner, scenario, k, admit)

    first = reasoner.plan(scenario, list(scenario.intent or []))
    rng = stage_rng(reasoner.seed, REASONER_STAGE)
    heuristic_plan(scenario, rng)  # the draw of `first`: the stream continues after it
    out = [Proposal(first, 0, None)]
    seen = {(tuple(first.b_seq), first.tf_s)}
    for _ in range(k * HEURISTIC_DRAWS_PER_PROPOSAL):
        if len(out) == k:
            break
        p = heuristic_plan(scenario, rng)
        key = (tuple(p.b_seq), p.tf_s)
        if key not in seen:  # the reason text depends on the start domain and mission only
            seen.add(key)
            out.append(Proposal(p.model_copy(update={"reasoning": first.reasoning}),
                                len(out), None))
    return out


def _admitted_heuristic(reasoner: HeuristicReasoner, scenario: Scenario, k: int,
                        admit: Admit) -> list[Proposal]:
    from ..scenario.admissibility import start_sequences
    from ..scenario.context import ScenarioContext

    start, specs = start_sequences(scenario)
    ctx = ScenarioContext.of(scenario)
    allowed = [(s, n) for s in specs for n in range(ctx.n_range(s)[0], ctx.n_range(s)[1] + 1)
               if admit(s, n)]
    rng = stage_rng(reasoner.seed, REASONER_STAGE)
    what = "any mission" if scenario.mission is None else f"the {scenario.mission} mission"
    out = []
    for r, j in enumerate(rng.permutation(len(allowed))[:k]):
        spec, n = allowed[int(j)]
        out.append(Proposal(Plan.model_validate({
            "schema": "intentguide.plan/1", "tf_s": n * ctx.dt_s, "b_seq": list(spec.b_seq),
            "reasoning": (f"Random admissible behaviour sequence from domain {start!r} for "
                          f"{what} within the intent's rules (heuristic baseline)."),
            "source": "heuristic"}), r, None))
    return out


@dataclass
class Proposed:
    proposals: list[Proposal]
    answers: int | None = None      # admissible answers scored (neural)
    propose_s: float = 0.0


def proposals(reasoner: Any, scenario: Scenario, intent: Sequence[str], k: int,
              on_first: Callable[[Plan], None] | None = None,
              admit: Admit | None = None) -> Proposed:
    """K ranked proposals of a reasoner (module docstring, 1.). `on_first(plan)`: called
    with proposal 0 (exactly the plan it returns at rank 0) before the others are ranked,
    by a reasoner whose `propose` takes it (the neural one: its greedy answer is decoded
    before the admissible set is scored). `admit`: an intent's answer filter
    (`intent.limits.AnswerFilter`); the reasoners propose only answers it allows."""
    if isinstance(k, bool) or not isinstance(k, int) or k < 1:
        raise InputError("search", f"must be a positive integer (got {k!r})")
    t0 = time.perf_counter()
    if hasattr(reasoner, "propose"):
        params = inspect.signature(reasoner.propose).parameters
        extra: dict[str, Any] = ({"on_first": on_first} if on_first is not None
                                 and "on_first" in params else {})
        if admit is not None:
            if "admit" not in params:
                raise InputError("intent", f"reasoner {getattr(reasoner, 'name', '?')!r} "
                                 "cannot restrict its answers to the intent's rules")
            extra["admit"] = admit
        got = reasoner.propose(scenario, list(intent), k, **extra)
        return Proposed(list(got.proposals), got.answers, time.perf_counter() - t0)
    if isinstance(reasoner, HeuristicReasoner):
        ps = heuristic_proposals(reasoner, scenario, k, admit)
        return Proposed(ps, None, time.perf_counter() - t0)
    if k != 1:
        raise InputError("search", f"reasoner {getattr(reasoner, 'name', '?')!r} proposes "
                         "one plan: use `search` 1")
    if admit is not None:
        raise InputError("intent", f"reasoner {getattr(reasoner, 'name', '?')!r} cannot "
                         "restrict its answer to the intent's rules")
    return Proposed([Proposal(reasoner.plan(scenario, list(intent)), 0, None)], None,
                    time.perf_counter() - t0)


# --- evaluate ------------------------------------------------------------------------------
class StageEvaluator:
    """Case evaluator of pipeline stages: `waypointer.waypoints`, the waypoint checks of
    `prepare`, `solver.solve`. Picklable when its stages are (the shipped ones are): a
    pool worker receives it once, with its loaded model, and keeps it."""

    def __init__(self, waypointer: Waypointer, solver: Solver) -> None:
        self.waypointer = waypointer
        self.solver = solver

    def __call__(self, scenario: Scenario, plan: Plan) -> MeasuredSolution:
        wps = self.waypointer.waypoints(scenario, plan)
        check_waypoints_override(scenario, plan, wps)
        return self.solver.solve(scenario, wps, plan)


_worker_evaluator: list[CaseEvaluator[Any]] = []
"""The evaluator of this pool worker process (set once by `_init_worker`, one per process)."""


def _init_worker(evaluator: CaseEvaluator[Any]) -> None:
    if "torch" in sys.modules:
        sys.modules["torch"].set_num_threads(1)
    _worker_evaluator.append(evaluator)


def _run_case(scenario: Scenario, plan: Plan) -> Any:
    return _worker_evaluator[-1](scenario, plan)


def _ready() -> bool:
    return bool(_worker_evaluator)


class DecisionEngine(Generic[OutcomeT]):
    """Evaluates plans with one case evaluator, serially (workers = 1) or in a process
    pool of `workers` processes started once (spawn) and reused by every call. A context
    manager: `close` shuts the pool down."""

    def __init__(self, evaluator: CaseEvaluator[OutcomeT], workers: int = 1) -> None:
        if isinstance(workers, bool) or not isinstance(workers, int) or workers < 1:
            raise InputError("workers", f"must be a positive integer (got {workers!r})")
        self.evaluator = evaluator
        self.workers = workers
        self._pool: ProcessPoolExecutor | None = None
        if workers > 1:
            self._pool = ProcessPoolExecutor(
                workers, mp_context=multiprocessing.get_context("spawn"),
                initializer=_init_worker, initargs=(evaluator,))
            for f in [self._pool.submit(_ready) for _ in range(workers)]:
                f.result()  # start (and build) every worker now, not inside a decision

    @property
    def parallel(self) -> bool:
        """Whether cases run in the worker pool (workers > 1)."""
        return self._pool is not None

    def submit(self, scenario: Scenario, plan: Plan) -> Future[OutcomeT]:
        """Start one case in the pool now (`evaluate(..., started=...)` collects it);
        parallel engines only."""
        if self._pool is None:
            raise RuntimeError("submit needs a worker pool (workers > 1)")
        return self._pool.submit(_run_case, scenario, plan)

    def evaluate(self, scenario: Scenario, plans: Sequence[Plan],
                 started: dict[int, Future[OutcomeT]] | None = None) -> list[OutcomeT]:
        """The outcomes of `plans`, in order; `started`: cases already submitted (index ->
        future of `submit` for the same plan)."""
        started = dict(started or {})
        if self._pool is None or (len(plans) <= 1 and not started):
            return [self.evaluator(scenario, p) for p in plans]
        # longest first (t_f: the problem's size), so the last case to start is a short one
        order = sorted((i for i in range(len(plans)) if i not in started),
                       key=lambda i: (-plans[i].tf_s, i))
        futures = {**started, **{i: self._pool.submit(_run_case, scenario, plans[i])
                                 for i in order}}
        return [futures[i].result() for i in range(len(plans))]

    def close(self) -> None:
        if self._pool is not None:
            self._pool.shutdown(wait=True, cancel_futures=True)
            self._pool = None

    def __enter__(self) -> DecisionEngine[OutcomeT]:
        return self

    def __exit__(self, *exc: Any) -> None:
        self.close()


# --- select + explain ----------------------------------------------------------------------
@dataclass
class Decision(Generic[OutcomeT]):
    """The decision for one scenario and intent (module docstring); `trajectories`: the
    proposals' typed outcomes (the evaluator's, `MeasuredSolution` in the pipeline)."""

    intent: list[str]
    proposals: list[Proposal]
    trajectories: list[OutcomeT]
    chosen: int | None            # operator reading; None: none converged
    chosen_paper: int | None      # the paper's R_o formula
    attempt: int                  # chosen, else the best attempt
    reason: str
    answers: int | None = None
    timings_s: dict[str, float] = field(default_factory=dict)
    limits: LimitReport | None = None   # an intent with limits or tie bands

    @property
    def satisfied(self) -> bool:
        """False when converged plans were evaluated but none meets every limit."""
        return self.limits is None or self.limits.satisfied

    @property
    def status(self) -> str:
        return str(self.trajectories[self.attempt].status)

    @property
    def diagnosis(self) -> str:
        return _diagnosis(self.trajectories[self.attempt])

    @property
    def trajectory(self) -> OutcomeT:
        """The outcome of the chosen plan (else of the best attempt)."""
        return self.trajectories[self.attempt]

    @property
    def plan(self) -> Plan:
        """The chosen plan (else the best attempt's), its reasoning the checked reason."""
        return self.proposals[self.attempt].plan.model_copy(update={"reasoning": self.reason})

    @property
    def rationale(self) -> str:
        """The proposer's own sentence for the chosen plan."""
        return self.proposals[self.attempt].plan.reasoning

    def candidates(self) -> list[dict[str, Any]]:
        """The candidates.json entries, in proposal-rank order; a candidate that did not
        converge has no metrics (its iterate's numbers are no results)."""
        miss = self.limits.misses if self.limits is not None else {}
        return [{"b_seq": list(p.plan.b_seq), "tf_s": p.plan.tf_s, "rank": p.rank,
                 "score": p.score, "status": t.status,
                 "metrics": t.metrics if t.status == "converged" else None,
                 "diagnosis": (_diagnosis(t) or ("misses " + "; ".join(
                     x.text() for x in miss[i]) if miss.get(i) else ""))}
                for i, (p, t) in enumerate(zip(self.proposals, self.trajectories,
                                               strict=True))]

    def display_order(self) -> list[int]:
        """Indices of the candidates for a table (the CLI's and the console's): the chosen
        first, then the converged in the strict lexicographic order of the intent (ties at
        float noise decided by the next metric, `selection.strict_order`; under limits,
        those that meet them first), then the non-converged by rank."""
        cands = self.candidates()
        order = strict_order(cands, self.intent)
        if self.limits is not None:  # the plans that meet every limit first
            order = ([i for i in order if not self.limits.misses.get(i)]
                     + [i for i in order if self.limits.misses.get(i)])
        if self.chosen in order:
            order = [self.chosen] + [i for i in order if i != self.chosen]
        return order + [i for i in range(len(cands)) if i not in order]

    def candidates_json(self) -> Candidates:
        return Candidates.model_validate({"schema": CANDIDATES_SCHEMA, "intent": self.intent,
                                          "chosen": self.chosen,
                                          "candidates": self.candidates()})


def _diagnosis(outcome: Outcome) -> str:
    if outcome.status == "converged":
        return ""
    return str(outcome.diagnosis or outcome.status)


def select(proposals_: Sequence[Proposal], trajectories: Sequence[Outcome],
           intent: Sequence[str]) -> tuple[int | None, int | None, int, str]:
    """(chosen, chosen_paper, attempt, reason) of evaluated proposals (module docstring)."""
    cands = list(trajectories)
    chosen = strict_best(cands, intent, "operator")
    paper = strict_best(cands, intent, "paper")
    return _decided(proposals_, cands, chosen, paper, intent)


def select_for(proposals_: Sequence[Proposal], trajectories: Sequence[Outcome],
               order: Sequence[str], wanted: Intent | None, r_koz_m: float,
               pruning: Pruning | None = None
               ) -> tuple[int | None, int | None, int, str, LimitReport | None]:
    """`select` under an intent's limits and tie bands (`limits.select_within`); a plain
    metric order (`Intent.is_plain`) selects exactly as `select`. No converged plan meets
    every limit: chosen None, the attempt the closest plan."""
    if wanted is None or (wanted.is_plain() and pruning is None):
        return (*select(proposals_, trajectories, order), None)
    cands = list(trajectories)
    got = select_within(cands, order, wanted, r_koz_m, pruning,
                        [p.rank for p in proposals_])
    paper = strict_best(cands, order, "paper")
    if got is None:
        return (*_decided(proposals_, cands, None, paper, order), None)
    chosen, reason, report = got
    if not report.satisfied:
        return None, paper, chosen, reason, report
    return chosen, paper, chosen, reason, report


def _decided(proposals_: Sequence[Proposal], cands: list[Outcome], chosen: int | None,
             paper: int | None, intent: Sequence[str]
             ) -> tuple[int | None, int | None, int, str]:
    if chosen is None:
        attempt = best_attempt(cands)
        assert attempt is not None
        reason = (f"None of the {len(cands)} evaluated plans converged; the best attempt "
                  f"(rank {proposals_[attempt].rank}) ended {cands[attempt].status}: "
                  f"{_diagnosis(cands[attempt])}")
        return None, paper, attempt, reason
    return chosen, paper, chosen, explain(cands, chosen, intent)


def single_decision(plan: Plan, trajectory: OutcomeT, intent: Sequence[str],
                    wanted: Intent | None = None, r_koz_m: float = 0.0
                    ) -> Decision[OutcomeT]:
    """The Decision of one plan evaluated elsewhere (an operator's plan or waypoints);
    `wanted`: the intent whose measured limits it must meet."""
    prop = [Proposal(plan, 0, None)]
    chosen, paper, attempt, reason, lim = select_for(prop, [trajectory], intent, wanted,
                                                     r_koz_m)
    return Decision(list(intent), prop, [trajectory], chosen, paper, attempt, reason,
                    limits=lim)


def check_plan_rules(scenario: Scenario, plan: Plan, wanted: Intent) -> None:
    """InputError naming the first of the intent's rules (known before solving) that an
    operator's plan breaks (`intent.limits.broken_rules`)."""
    from ..scenario.admissibility import check_plan

    spec = check_plan(scenario, plan)
    broken = broken_rules(wanted, spec, round(plan.tf_s / scenario.dt_s), scenario.dt_s)
    if broken:
        raise InputError(f"intent.{broken[0]}", "the given plan breaks it "
                         f"({', '.join(plan.b_seq)}, t_f {plan.tf_s:g} s)")


def decide(scenario: Scenario, intent: Sequence[str], reasoner: Any,
           engine: DecisionEngine[OutcomeT], k: int, wanted: Intent | None = None
           ) -> Decision[OutcomeT]:
    """Propose k, evaluate, select, explain (module docstring); the scenario's intent is
    set to `intent`. Non-convergence is a status of the Decision, not an error. `wanted`:
    the operator's intent file: its mission replaces the scenario's, its rules known
    before solving prune the proposals (InputError naming the rule when no admissible
    answer is left), its measured limits and tie bands act in the selection."""
    intent = list(intent)
    admit: Admit | None = None
    pruning: Pruning | None = None
    if wanted is not None:
        scenario = with_mission(scenario, wanted)
        if wanted.restricts_plans():
            admit, pruning = allowed_answers(scenario, wanted)
    scenario = scenario.model_copy(update={"intent": intent})
    started: dict[int, Future[OutcomeT]] = {}

    def first(plan: Plan) -> None:  # proposal 0 runs in a worker while the rest are ranked
        check_plan_override(scenario, plan)
        started[0] = engine.submit(scenario, plan)

    try:
        got = proposals(reasoner, scenario, intent, k,
                        on_first=first if engine.parallel and k > 1 else None, admit=admit)
        for p in got.proposals:  # admissible by construction for the shipped reasoners
            check_plan_override(scenario, p.plan)
    except BaseException:
        for f in started.values():
            f.cancel()
        raise
    t1 = time.perf_counter()
    trajs = engine.evaluate(scenario, [p.plan for p in got.proposals], started)
    t2 = time.perf_counter()
    chosen, paper, attempt, reason, lim = select_for(got.proposals, trajs, intent, wanted,
                                                     scenario.r_koz_m, pruning)
    t3 = time.perf_counter()
    return Decision(intent, got.proposals, trajs, chosen, paper, attempt, reason, got.answers,
                    {"propose_s": got.propose_s, "evaluate_s": t2 - t1, "select_s": t3 - t2,
                     "total_s": got.propose_s + (t3 - t1)}, lim)
