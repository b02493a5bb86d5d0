"""Every random stream of intentguide, in one place.

A stream is a numpy `SeedSequence` of integer words: the user's seed, usually the case
index, then a stream id below (and sometimes more indices). Generators are fresh per use,
so a value depends only on its words, never on what ran before. The ids keep the values
they had when each artefact was first produced: changing one changes datasets, shipped
models' splits and every pinned content hash. Some words coincide on purpose or by
history; they are listed so a new stream does not reuse one by accident.

Words (module: what is drawn):
- [seed, i] (scenario.sampling: scenario i)
- [seed, i, SAMPLE_HEURISTIC] (data.sample and `sample --heuristics`: heuristic plan and
  waypoints of sample i)
- [seed, i, EVAL_PLAN], [seed, i, EVAL_HEURISTIC_WAYPOINTS] (eval.waypoints: the case's
  plan; its heuristic waypoints)
- [seed, i, CANDIDATES], [seed, i, CANDIDATE_WAYPOINTS, k] (data.reasoning: the M
  candidate decisions; heuristic waypoints of candidate k)
- [seed, i, E2E_RANDOM_PICK] (eval.e2e: the random reference's pick)
- [seed, i, j, EXAMPLE_REASON], [seed, i, EXAMPLE_SPLIT], [seed, i, EXAMPLE_INTENT_SUBSET]
  (learning.reasoning.examples: annotation of ordering j; split; subset of orderings)
- [seed, REASONER_STAGE], [seed, WAYPOINTER_STAGE] (pipeline.stages: heuristic stages)
- [seed, WAYPOINTER_VAL_SPLIT] (learning.waypoints.train: the validation split)
- [seed, i, SIM_RUN] (sim.engine: the seed of closed-loop run i, `run_seed`; every draw of
  the run comes from default_rng(that seed))

EVAL_PLAN equals SAMPLE_HEURISTIC (the evaluation's plan is drawn as datagen's; the
evaluation refuses the training dataset's seed, so the cases differ).
"""

from __future__ import annotations

import numpy as np

SAMPLE_HEURISTIC = 1
EVAL_PLAN = 1
EVAL_HEURISTIC_WAYPOINTS = 2
CANDIDATES = 3
CANDIDATE_WAYPOINTS = 4
E2E_RANDOM_PICK = 5
EXAMPLE_REASON = 5
EXAMPLE_SPLIT = 6
EXAMPLE_INTENT_SUBSET = 7
REASONER_STAGE = 1
WAYPOINTER_STAGE = 2
WAYPOINTER_VAL_SPLIT = 90_10
SIM_RUN = 11

E2E_STAGE_SEED_STRIDE = 1_000_003
"""e2e: heuristic stages of case i of seed run with seed * stride + i (a prime stride, so
no two (seed, i) of a run share a stage seed)."""


def stream_rng(*words: int) -> np.random.Generator:
    """A fresh generator of the stream with these SeedSequence words."""
    return np.random.default_rng(np.random.SeedSequence([int(w) for w in words]))


def run_seed(seed: int, index: int, stream: int) -> int:
    """A 63-bit integer seed of item `index` of a run of master `seed` (words [seed, index,
    stream]): one number that reproduces the item on its own."""
    state = np.random.SeedSequence([int(seed), int(index), int(stream)]).generate_state(
        1, dtype=np.uint64)
    return int(state[0] >> np.uint64(1))
