"""The `neural` reasoner: the fine-tuned language model behind the pipeline's Reasoner
protocol, `.plan(scenario, intent) -> Plan(source="neural")`, admissible by construction
(`decode`), and the decision stage's Proposer (`.propose`, `propose`). Default model:
the shipped intentguide/assets/models/reasoner.

torch and transformers are imported when a model is loaded, not when this module is
imported, so naming it in the pipeline's registry costs nothing at import time.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Any

from ...decision.propose import OnFirst, Proposals, check_search
from ...intent.limits import Admit
from ...schemas import Plan, Scenario
from ..threads import torch_threads

DECODE_THREADS = 1
"""torch threads while decoding (restored afterwards). One token of a 4.5 M-parameter
model is a few small matrix products: a second thread does not pay, and when another
process holds a core two threads oversubscribe it."""


class NeuralReasoner:
    """Deterministic greedy constrained decoding of a trained reasoning model."""

    name = "neural"

    def __init__(self, model_dir: str | Path | None = None, threads: int = DECODE_THREADS,
                 runtime: str = "auto") -> None:
        from .decode import Decoder

        self.runtime = _runtime(model_dir, runtime)
        if self.runtime in ("numpy", "lean"):
            from .lean import load_lean_reasoner

            self.loaded = load_lean_reasoner(model_dir, "numpy" if self.runtime == "numpy"
                                             else "torch")
        else:
            from .model import load_reasoner

            self.loaded = load_reasoner(model_dir)
        self.model_dir = self.loaded.model_dir
        self.threads = threads
        self.decoder = Decoder.of(self.loaded)
        self.last: Any = None

    @property
    def card(self) -> dict[str, Any]:
        return self.loaded.card

    def _threads(self) -> Any:
        """Context: torch at `threads` threads (restored after); nothing for numpy."""
        import contextlib

        if self.runtime == "numpy":
            return contextlib.nullcontext()
        return torch_threads(self.threads)

    def plan(self, scenario: Scenario, intent: Sequence[str]) -> Plan:
        with self._threads():
            self.last = self.decoder.decode(scenario, list(intent))
        return self.last.plan()

    def propose(self, scenario: Scenario, intent: Sequence[str], k: int, *,
                on_first: OnFirst | None = None, admit: Admit | None = None
                ) -> Proposals:
        """The decision stage's proposals (`decision.propose.Proposer`): the top k
        admissible answers by the model's log-likelihood, rank 0 the greedy answer of
        `plan` (`propose.propose`, `on_first` and `admit` as there)."""
        from .propose import propose

        check_search(k)
        with self._threads():
            return propose(self.decoder, scenario, list(intent), k, on_first=on_first,
                           admit=admit)


RUNTIMES = ("auto", "numpy", "lean", "transformers")
"""Inference runtimes: `numpy` (`lean_numpy`, no torch) and `lean` (plain torch,
`lean_torch`) for a from-scratch model, `transformers` for any; `auto` picks numpy when
the model directory's config allows it."""


def _runtime(model_dir: str | Path | None, runtime: str) -> str:
    from ...errors import InputError
    from .model import read_train_config, shipped_model_dir

    if runtime not in RUNTIMES:
        raise InputError("runtime", f"unknown runtime {runtime!r} (expected one of "
                         f"{', '.join(RUNTIMES)})")
    if runtime != "auto":
        return runtime
    d = shipped_model_dir() if model_dir is None else Path(model_dir)
    if not (d / "train_config.json").is_file():
        return "transformers"  # its loader says what is missing
    cfg = read_train_config(d)
    return "numpy" if cfg.scratch and not cfg.lora else "transformers"


def neural_reasoner(seed: int = 0) -> NeuralReasoner:
    """Pipeline factory (ReasonerFactory): the shipped model; decoding is deterministic,
    so the run's seed is not used."""
    del seed
    return NeuralReasoner()

