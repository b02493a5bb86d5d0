"""The waypoint MLP's mean prediction in numpy, for inference without torch (the `plan`
CLI's `neural` waypointer; torch's import alone is about 1.1 s of a run).

`load_numpy_model(dir)` reads the same model directory as `artefacts.load_model`, with
its checks (config schema, encoding version and sizes, tensor names and shapes of the
config's network, finite values; one InputError line naming the file), and returns a
`NumpyMLP` whose `forward(x)` gives (mean (B, K_MAX, TARGET_DIM), sign logit (B, K_MAX))
of `model.WaypointMLP` (Linear + SiLU hidden layers, a linear head) within float32
tolerance (tests/learning/test_waypoints_numpy.py), the same on every CPU (`forward`).
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from pydantic import ValidationError

from ...errors import InputError
from ...schemas import error_line
from .config import ModelConfig
from .encoding import ENCODING_VERSION, INPUT_DIM, K_MAX, TARGET_DIM

OUT_PER_SLOT = 2 * TARGET_DIM + 1  # mean, log-std, sign logit (model.OUT_PER_SLOT)
WEIGHTS, CONFIG, CARD = "model.safetensors", "config.json", "model_card.json"


def read_model_json(p: Path) -> Any:
    """A JSON file of a model directory (config.json, model_card.json); InputError naming
    the file when it is missing, unreadable or not JSON."""
    if not p.is_file():
        raise InputError(str(p), "is missing (a model directory holds model.safetensors, "
                         "config.json and model_card.json)")
    try:
        return json.loads(p.read_text())
    except (OSError, UnicodeDecodeError) as exc:
        raise InputError(str(p), f"cannot be read ({exc})") from None
    except ValueError as exc:
        raise InputError(str(p), f"is not valid JSON ({exc})") from None


@dataclass
class NumpyMLP:
    layers: list[tuple[np.ndarray, np.ndarray]]   # (W^T, b) of each hidden layer
    head: tuple[np.ndarray, np.ndarray]
    k_max: int

    def forward(self, x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Float64 arithmetic on the float32 weights, the outputs rounded to float32: the
        BLAS kernels and the vectorised exp that numpy picks differ by CPU and differ in
        the last bits; a float32 forward passed those bits on to the waypoints (measured: a
        pinned rollout's fuel moved in the 9th digit between an Intel and an AMD machine),
        the rounding of a float64 result to float32 absorbs them."""
        h = np.asarray(x, np.float32).astype(np.float64)
        for wt, b in self.layers:
            h = h @ wt + b
            h = h / (1.0 + np.exp(-h))  # SiLU
        out = (h @ self.head[0] + self.head[1]).astype(np.float32).reshape(
            -1, self.k_max, OUT_PER_SLOT)
        return out[..., :TARGET_DIM].astype(float), out[..., -1].astype(float)


@dataclass
class LoadedNumpyModel:
    model: NumpyMLP
    config: ModelConfig
    card: dict[str, Any]
    model_dir: Path


def load_numpy_model(model_dir: str | Path) -> LoadedNumpyModel:
    """The model of a directory (module docstring)."""
    from safetensors import SafetensorError
    from safetensors.numpy import load_file

    d = Path(model_dir)
    if not d.is_dir():
        raise InputError(str(d), "is not a model directory (expected model.safetensors, "
                         "config.json and model_card.json)")
    try:
        cfg = ModelConfig.model_validate(read_model_json(d / CONFIG))
    except ValidationError as err:
        e = error_line("config", err)
        raise InputError(str(d / CONFIG), f"is not a waypoint-model config ({e})") from None
    if cfg.encoding_version != ENCODING_VERSION or cfg.input_dim != INPUT_DIM \
            or cfg.k_max != K_MAX:
        raise InputError(str(d / CONFIG), f"encoding {cfg.encoding_version!r} / input_dim "
                         f"{cfg.input_dim} / k_max {cfg.k_max} differ from this code's "
                         f"{ENCODING_VERSION!r} / {INPUT_DIM} / {K_MAX}; retrain the model")
    card = read_model_json(d / CARD)
    if not isinstance(card, dict):
        raise InputError(str(d / CARD), "is not a JSON object")
    wp = d / WEIGHTS
    if not wp.is_file():
        raise InputError(str(wp), "is missing")
    try:
        t = load_file(str(wp))
    except (OSError, SafetensorError, ValueError) as exc:
        raise InputError(str(wp), f"is not a valid safetensors file ({exc})") from None
    hidden, n = cfg.train.hidden, cfg.train.layers
    want: dict[str, tuple[int, ...]] = {}
    dim = cfg.input_dim
    for i in range(n):
        want[f"body.{2 * i}.weight"], want[f"body.{2 * i}.bias"] = (hidden, dim), (hidden,)
        dim = hidden
    want["head.weight"], want["head.bias"] = (cfg.k_max * OUT_PER_SLOT, dim), \
        (cfg.k_max * OUT_PER_SLOT,)
    got = {k: tuple(v.shape) for k, v in t.items()}
    if got != want:
        raise InputError(str(wp), f"tensors do not match config.json's network (expected "
                         f"{want}, got {got})")
    for k, v in t.items():
        if not np.isfinite(v).all():
            raise InputError(str(wp), f"tensor {k!r} holds non-finite values")
    def held(a: np.ndarray) -> np.ndarray:  # float32 values held as float64 (`forward`)
        return np.ascontiguousarray(a.astype(np.float32), np.float64)

    layers = [(held(t[f"body.{2 * i}.weight"].T), held(t[f"body.{2 * i}.bias"]))
              for i in range(n)]
    head = (held(t["head.weight"].T), held(t["head.bias"]))
    return LoadedNumpyModel(NumpyMLP(layers, head, cfg.k_max), cfg, card, d)
