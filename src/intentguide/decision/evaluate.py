"""Evaluate: each proposal through a case evaluator, into the stage's one candidate type.

A case evaluator is a picklable callable (scenario, plan) -> typed outcome (`Outcome`:
status, metrics, diagnosis, max_violation; the pipeline's `pipeline.stages.StageEvaluator`
returns the SCP stage's `metrics.trajectory.MeasuredSolution`, the evaluations the case
runner's `data.case.CaseResult`). `DecisionEngine` runs it in this process for one worker
(serially, or on `threads` threads), else in a process pool whose workers build the
evaluator's stages (loaded models, solver settings) once and keep them for every later case;
the outcomes come back pickled.

Threads: a case's solve spends most of its time in the conic solver (Clarabel) and in
numpy's larger kernels, which release the interpreter lock, so eight cases on two threads
take about 0.55 of their serial time on two cores (docs/BENCHMARKS.md, "plan wall time").
Each case reads only its own arguments and the evaluator's loaded (read-only) stages, so
every outcome is the serial one, bit for bit (tests/pipeline/test_decision.py).
`solve_threads()` is the pipeline's choice: min(2, the cores this process may use),
INTENTGUIDE_SOLVE_THREADS in the environment overriding it.

`Candidate` is an evaluated proposal: the proposal, the outcome (its solve status), the
metrics (None unless it converged: an iterate's numbers are no results) and the limit
verdicts (the measured limits of the operator's intent it misses, `intent.limits.misses`).
"""

from __future__ import annotations

import math
import multiprocessing
import os
import sys
from collections.abc import Callable, Mapping, Sequence
from concurrent.futures import Executor, Future, ProcessPoolExecutor, ThreadPoolExecutor
from dataclasses import dataclass
from typing import Any, Generic, Protocol, TypeVar

from ..errors import InputError
from ..intent.limits import Miss, misses
from ..intent.model import Intent
from ..schemas import Plan, Scenario
from .propose import Proposal


class Outcome(Protocol):
    """A typed solve outcome (module docstring)."""

    @property
    def status(self) -> str: ...

    @property
    def metrics(self) -> Mapping[str, Any] | None: ...

    @property
    def diagnosis(self) -> str: ...

    @property
    def max_violation(self) -> float: ...


OutcomeT = TypeVar("OutcomeT", bound=Outcome)
"""The evaluator's outcome type (`MeasuredSolution` for the pipeline's stages)."""

CaseEvaluator = Callable[[Scenario, Plan], OutcomeT]
"""(scenario with intent, admissible plan) -> its typed outcome (module docstring)."""


@dataclass(frozen=True)
class Solved:
    """An outcome given by its numbers (a candidates.json entry, a table row)."""

    status: str
    metrics: Mapping[str, Any] | None
    diagnosis: str = ""
    max_violation: float = math.inf


@dataclass(frozen=True)
class Candidate(Generic[OutcomeT]):
    """An evaluated proposal (module docstring)."""

    proposal: Proposal
    outcome: OutcomeT
    misses: tuple[Miss, ...] = ()

    @property
    def plan(self) -> Plan:
        return self.proposal.plan

    @property
    def rank(self) -> int:
        return self.proposal.rank

    @property
    def status(self) -> str:
        return str(self.outcome.status)

    @property
    def metrics(self) -> Mapping[str, Any] | None:
        """The outcome's metrics when it converged, else None."""
        return self.outcome.metrics if self.outcome.status == "converged" else None

    @property
    def converged(self) -> bool:
        """Converged with metrics (the rule's candidates, `select`)."""
        return self.metrics is not None

    @property
    def meets_limits(self) -> bool:
        """Converged and within every measured limit of the intent."""
        return self.converged and not self.misses

    @property
    def diagnosis(self) -> str:
        """Why it is no plan: the solver's diagnosis (else its status); "" converged."""
        if self.outcome.status == "converged":
            return ""
        return str(self.outcome.diagnosis or self.outcome.status)

    @property
    def max_violation(self) -> float:
        """The solver's final constraint violation; missing or non-finite: inf."""
        v = self.outcome.max_violation
        return float(v) if isinstance(v, (int, float)) and math.isfinite(v) else math.inf

    def record(self) -> dict[str, Any]:
        """The candidates.json entry (interfaces.md, "Candidates JSON"): no metrics unless
        it converged; the diagnosis, else the limits it misses."""
        p = self.proposal
        return {"b_seq": list(p.plan.b_seq), "tf_s": p.plan.tf_s, "rank": p.rank,
                "score": p.score, "status": self.status,
                "metrics": self.metrics,
                "diagnosis": self.diagnosis or ("misses " + "; ".join(
                    x.text() for x in self.misses) if self.misses else "")}


def candidates(proposals: Sequence[Proposal], outcomes: Sequence[OutcomeT],
               wanted: Intent | None = None, r_koz_m: float = 0.0
               ) -> list[Candidate[OutcomeT]]:
    """The evaluated candidates of proposals and their outcomes, in proposal order, with
    the verdicts on the measured limits of `wanted` (the operator's intent; None: none)."""
    out = []
    for p, o in zip(proposals, outcomes, strict=True):
        c = Candidate(p, o)
        if wanted is not None and c.metrics is not None:
            c = Candidate(p, o, tuple(misses(wanted, c.metrics, r_koz_m)))
        out.append(c)
    return out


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


THREADS_ENV = "INTENTGUIDE_SOLVE_THREADS"
MAX_SOLVE_THREADS = 2
"""Threads of one process's decision (module docstring): more than two gained nothing on
the 2-core reference machine."""


def solve_threads(processes: int = 1) -> int:
    """The threads a one-process decision solves its proposals on (module docstring):
    INTENTGUIDE_SOLVE_THREADS when set to a positive integer, else min(2, the cores this
    process may run on, shared by `processes` such processes: the console's workers)."""
    env = os.environ.get(THREADS_ENV, "").strip()
    if env.isdigit() and int(env) >= 1:
        return int(env)
    cores = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count()
    return max(1, min(MAX_SOLVE_THREADS, (cores or 1) // max(1, int(processes))))


def trim_heap() -> bool:
    """Give the C heap's free memory back to the system (glibc's malloc_trim; False where
    there is none). The solve threads' malloc arenas keep what the two solves freed
    resident: a day's plan with --missed-burn-safe then peaked at 499 MB (in the truth
    drifts after the decision), 408 MB with the heap trimmed when the threads end
    (docs/BENCHMARKS.md)."""
    if not sys.platform.startswith("linux"):
        return False
    try:
        import ctypes

        libc = ctypes.CDLL("libc.so.6")
        return bool(libc.malloc_trim(0))
    except (OSError, AttributeError):
        return False


class DecisionEngine(Generic[OutcomeT]):
    """Evaluates plans with one case evaluator: in this process (workers = 1), serially or
    on `threads` threads (module docstring), or in a process pool of `workers` processes
    started once (spawn) and reused by every call. A context manager: `close` shuts the
    pool down."""

    def __init__(self, evaluator: CaseEvaluator[OutcomeT], workers: int = 1,
                 threads: int = 1) -> None:
        if isinstance(workers, bool) or not isinstance(workers, int) or workers < 1:
            raise InputError("workers", f"must be a positive integer (got {workers!r})")
        if isinstance(threads, bool) or not isinstance(threads, int) or threads < 1:
            raise InputError("threads", f"must be a positive integer (got {threads!r})")
        self.evaluator = evaluator
        self.workers = workers
        self._pool: Executor | None = None
        self._threaded = workers == 1 and threads > 1
        # a thread calls the shared evaluator; a process its own copy (`_init_worker`)
        self._case: Callable[[Scenario, Plan], Any] = (evaluator if self._threaded
                                                       else _run_case)
        if self._threaded:
            self._pool = ThreadPoolExecutor(threads, thread_name_prefix="intentguide-solve")
        elif workers > 1:
            self._pool = ProcessPoolExecutor(
                workers, mp_context=multiprocessing.get_context("spawn"),
                initializer=_init_worker, initargs=(evaluator,))
            for f in [self._pool.submit(_ready) for _ in range(workers)]:
                f.result()  # start (and build) every worker now, not inside a decision

    @property
    def parallel(self) -> bool:
        """Whether cases run in a pool (workers > 1, or threads > 1)."""
        return self._pool is not None

    def _submit(self, scenario: Scenario, plan: Plan) -> Future[OutcomeT]:
        assert self._pool is not None
        return self._pool.submit(self._case, scenario, plan)

    def submit(self, scenario: Scenario, plan: Plan) -> Future[OutcomeT]:
        """Start one case in the pool now (`evaluate(..., started=...)` collects it);
        parallel engines only."""
        if self._pool is None:
            raise RuntimeError("submit needs a pool (workers > 1 or threads > 1)")
        return self._submit(scenario, plan)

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
        futures = {**started, **{i: self._submit(scenario, plans[i]) for i in order}}
        return [futures[i].result() for i in range(len(plans))]

    def close(self) -> None:
        if self._pool is not None:
            self._pool.shutdown(wait=True, cancel_futures=True)
            self._pool = None
            if self._threaded:
                trim_heap()

    def __enter__(self) -> DecisionEngine[OutcomeT]:
        return self

    def __exit__(self, *exc: Any) -> None:
        self.close()
