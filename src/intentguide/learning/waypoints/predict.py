"""The `neural` waypointer: deterministic mean predictions of a trained waypoint model.

`NeuralWaypointer(model_dir=None)` loads a model directory (default: the shipped
`intentguide/assets/models/waypointer-weighted`, found with importlib.resources) and
implements the pipeline's Waypointer protocol: `.waypoints(scenario, plan) -> Waypoints`
with source "neural". Every waypoint lies in its target domain by construction and the
durations lie in their windows and sum to N (`encoding.decode`).

Inference runs on the numpy backend by default (`numpy_model`: float64 arithmetic rounded
to float32, the same waypoints on every CPU; torch's float32 kernels are not: the pinned
rollouts moved in the 9th digit between an Intel and an AMD machine). `backend="torch"`
keeps the training model's forward (torch imported when the model is loaded).
"""

from __future__ import annotations

from functools import lru_cache
from importlib import resources
from pathlib import Path
from typing import Any

import numpy as np

from ...errors import InputError
from ...schemas import Plan, Scenario, Waypoints
from ..threads import torch_threads
from .encoding import decode, encode_inputs, plan_slots

SHIPPED_MODELS = ("waypointer-weighted", "waypointer-unweighted")
DEFAULT_MODEL = "waypointer-weighted"


def shipped_model_dir(name: str = DEFAULT_MODEL) -> Path:
    """Directory of a model shipped in the package (intentguide/assets/models/NAME)."""
    if name not in SHIPPED_MODELS:
        raise InputError("model", f"unknown shipped model {name!r} (expected one of "
                         f"{', '.join(SHIPPED_MODELS)})")
    return Path(str(resources.files("intentguide") / "assets" / "models" / name))


class NeuralWaypointer:
    """Waypoints from the learned model's mean prediction (module docstring)."""

    name = "neural"

    def __init__(self, model_dir: str | Path | None = None, threads: int | None = None,
                 backend: str = "numpy") -> None:
        d = shipped_model_dir() if model_dir is None else Path(model_dir)
        if backend not in ("torch", "numpy"):
            raise InputError("backend", f"unknown backend {backend!r} (torch, numpy)")
        self.backend = backend
        if backend == "numpy":  # the same mean prediction without torch (`numpy_model`)
            from .numpy_model import load_numpy_model

            self.loaded: Any = load_numpy_model(d)
        else:
            from .artefacts import load_model

            self.loaded = load_model(d)
        self.model_dir = d
        self.threads = threads

    @property
    def card(self) -> dict[str, Any]:
        return self.loaded.card

    def predict_raw(self, x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(mean (B, K_MAX, 3), sign logits (B, K_MAX)) for inputs X (B, INPUT_DIM)."""
        if self.backend == "numpy":
            return self.loaded.model.forward(x)
        import torch

        with torch_threads(self.threads), torch.no_grad():
            out = self.loaded.model(torch.from_numpy(np.asarray(x, np.float32)))
        return out.mean.numpy().astype(float), out.sign_logit.numpy().astype(float)

    def waypoints(self, scenario: Scenario, plan: Plan) -> Waypoints:
        slots = plan_slots(scenario, plan)  # InputError for an inadmissible plan
        mean, sign = self.predict_raw(encode_inputs(scenario, plan, slots)[None, :])
        return decode(slots, mean[0], sign[0], scenario.dt_s)


@lru_cache(maxsize=4)
def load_neural_waypointer(model_dir: str | None = None) -> NeuralWaypointer:
    """The learned waypointer of model_dir (None: the shipped default), loaded once per
    process (a picklable `functools.partial` of this is what the rollout workers call)."""
    return NeuralWaypointer(model_dir)


def waypointer_sha256(model_dir: str | Path | None) -> str:
    """sha256 over the (name, content) of the files of the neural waypointer's directory
    (InputError if it cannot be loaded)."""
    from ...data.store import directory_sha256

    return directory_sha256(Path(load_neural_waypointer(
        None if model_dir is None else str(model_dir)).model_dir))


def neural_waypointer(seed: int = 0) -> NeuralWaypointer:
    """Pipeline factory (WaypointerFactory): the shipped default model on the numpy
    backend (no torch import). The prediction is deterministic, so the run's seed is not
    used."""
    del seed
    return NeuralWaypointer(backend="numpy")

