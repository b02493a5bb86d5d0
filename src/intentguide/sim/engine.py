"""Many closed-loop runs on a real engine: the runs are cut into batches, flown by the same
task function in this process, a local process pool or Dask (`data.backends`, as
`datagen`), and put back in index order. A run depends only on its own seed
(`seeds.run_seed(seed, i, SIM_RUN)`) and the plan, and the truth of a batch integrates each
run on its own, so the result is the same for any worker count or backend (tests/sim)."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

from ..data.backends import make_backend
from ..seeds import SIM_RUN, run_seed
from .flown import FlownPlan
from .loop import RunRecord, fly_batch
from .settings import SimSettings

BATCH_RUNS = 25
"""Runs per task at most: the truth of a batch is vectorised over its runs, and a batch
reuses its solvers per shape; smaller batches spread the work over the workers."""


@dataclass
class Simulation:
    """The runs of one simulation (index order) and what produced them."""

    flown: FlownPlan
    settings: SimSettings
    seed: int
    records: list[RunRecord]


def run_seeds(seed: int, runs: int) -> list[int]:
    """The seed of each run i of master seed `seed`."""
    return [run_seed(seed, i, SIM_RUN) for i in range(runs)]


def _batches(runs: int, workers: int) -> list[list[int]]:
    size = max(1, min(BATCH_RUNS, -(-runs // (4 * workers))))
    return [list(range(lo, min(runs, lo + size))) for lo in range(0, runs, size)]


def _task(flown: FlownPlan, settings: SimSettings, indices: list[int], seeds: list[int]
          ) -> list[RunRecord]:
    return fly_batch(flown, settings, indices, seeds)


def simulate(flown: FlownPlan, settings: SimSettings, runs: int, seed: int,
             workers: int = 1, backend: str = "local", address: str | None = None,
             seeds: list[int] | None = None,
             progress: Callable[[int, int], None] | None = None) -> Simulation:
    """Fly `runs` Monte Carlo runs of the plan (seeds: the runs' own seeds, default
    `run_seeds(seed, runs)`; one given seed replays that run). progress(done, total) after
    each batch."""
    all_seeds = seeds if seeds is not None else run_seeds(seed, runs)
    flown.prepare()   # once, here: every worker gets the same offsets
    batches = _batches(len(all_seeds), workers)
    tasks = [(flown, settings, b, [all_seeds[i] for i in b]) for b in batches]
    out: dict[int, RunRecord] = {}
    with make_backend(backend, workers, address) as engine:
        for recs in engine.run(_task, tasks):
            for r in recs:
                out[r.index] = r
            if progress is not None:
                progress(len(out), len(all_seeds))
    return Simulation(flown, settings, seed, [out[i] for i in sorted(out)])
