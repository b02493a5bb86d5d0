"""Resource limits of one request, the same for the command line and the console's API
(docs/FORMATS.md, "Limits"): each bounds the CPU time or memory a single command or
request can ask for. A value beyond its limit is bad input naming the flag or key."""

from __future__ import annotations

DEFAULT_SEARCH = 8
"""`plan --search` / `search` K unless one is given: the decision stage evaluates K
proposals (docs/BENCHMARKS.md, "Decision latency"); 1 is the paper's single answer."""
MAX_SEARCH = 16
"""Largest `plan --search` / `search` K: the decision stage evaluates K plans (K = 8: 0.74 s
median over 50 scenarios; docs/BENCHMARKS.md, "Decision latency")."""
MAX_MC = 5000
"""Largest Monte Carlo draws per burn of `plan --mc`, `verify --mc` and the API's `mc`
(bounds the safety report's CPU time and memory)."""
MAX_SAMPLES_PER_STEP = 100
"""Largest `export --samples-per-step` / `samples_per_step` (bounds the truth
propagation's output: 100 states per 900 s step)."""
MAX_WORKERS = 64
"""Largest `--workers` of every command (processes started at once)."""
MAX_SIM_RUNS = 100_000
"""Largest `simulate --runs` (each run re-solves its plan about ten times: 100,000 runs are
about a CPU-day; the per-run table stays below 100 MB)."""
MAX_SIM_RUNS_API = 200
"""Largest `runs` of the console's `/api/simulate` (one request in one worker: about two
CPU-minutes for the default plan)."""
