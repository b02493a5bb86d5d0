"""A model directory: model.safetensors, config.json, model_card.json (no pickle).

`save_model` writes the three files atomically (temporary file + rename). `load_model`
checks them in this order and raises InputError with one line naming the bad file:
missing file, unreadable or invalid JSON, config not of schema intentguide.waypointer/1,
encoding version or input size different from this code's, safetensors header or
payload errors, tensor names or shapes different from the config's network.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

import torch
from pydantic import ValidationError
from safetensors import SafetensorError
from safetensors.torch import load as st_load
from safetensors.torch import save as st_save

from ...errors import InputError
from ...schemas import error_line, write_bytes_atomic, write_json_atomic
from .config import ModelConfig
from .encoding import ENCODING_VERSION, INPUT_DIM, K_MAX
from .model import WaypointMLP
from .numpy_model import read_model_json

WEIGHTS = "model.safetensors"
CONFIG = "config.json"
CARD = "model_card.json"


@dataclass
class LoadedModel:
    model: WaypointMLP
    config: ModelConfig
    card: dict[str, Any]
    model_dir: Path


def build_model(config: ModelConfig) -> WaypointMLP:
    t = config.train
    return WaypointMLP(t.hidden, t.layers, t.log_std_min, t.log_std_max,
                       input_dim=config.input_dim, k_max=config.k_max)


def save_model(model_dir: str | Path, model: WaypointMLP, config: ModelConfig,
               card: dict[str, Any]) -> Path:
    d = Path(model_dir)
    if d.exists() and not d.is_dir():
        raise InputError("out_dir", f"{str(d)!r} is a file, expected a directory")
    tensors = {k: v.detach().contiguous().cpu() for k, v in model.state_dict().items()}
    meta = {"schema": config.schema_, "encoding_version": config.encoding_version}
    write_bytes_atomic(d / WEIGHTS, st_save(tensors, metadata=meta))
    write_json_atomic(d / CONFIG, config.model_dump(mode="json", by_alias=True))
    write_json_atomic(d / CARD, card)
    return d


def read_config(model_dir: str | Path) -> ModelConfig:
    p = Path(model_dir) / CONFIG
    data = read_model_json(p)
    try:
        cfg = ModelConfig.model_validate(data)
    except ValidationError as err:
        e = error_line("config", err)
        raise InputError(str(p), f"is not a waypoint-model config ({e})") from None
    if cfg.encoding_version != ENCODING_VERSION:
        raise InputError(str(p), f"encoding version {cfg.encoding_version!r} does not match "
                         f"this code's {ENCODING_VERSION!r}; retrain the model")
    if cfg.input_dim != INPUT_DIM or cfg.k_max != K_MAX:
        raise InputError(str(p), f"input_dim {cfg.input_dim} / k_max {cfg.k_max} differ from "
                         f"the encoding's {INPUT_DIM} / {K_MAX}")
    return cfg


def _read_weights(p: Path) -> dict[str, torch.Tensor]:
    if not p.is_file():
        raise InputError(str(p), "is missing (a model directory holds model.safetensors, "
                         "config.json and model_card.json)")
    try:
        return st_load(p.read_bytes())
    except OSError as exc:
        raise InputError(str(p), f"cannot be read ({exc.strerror})") from None
    except (SafetensorError, ValueError, RuntimeError) as exc:
        msg = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
        raise InputError(str(p), f"is not a valid safetensors file ({msg})") from None


def load_model(model_dir: str | Path) -> LoadedModel:
    """The model of a directory, in eval mode (module docstring for the checks)."""
    d = Path(model_dir)
    if not d.is_dir():
        raise InputError(str(d), "is not a model directory (expected model.safetensors, "
                         "config.json and model_card.json)")
    cfg = read_config(d)
    card = read_model_json(d / CARD)
    if not isinstance(card, dict):
        raise InputError(str(d / CARD), "is not a JSON object")
    wp = d / WEIGHTS
    tensors = _read_weights(wp)
    model = build_model(cfg)
    want = {k: tuple(v.shape) for k, v in model.state_dict().items()}
    got = {k: tuple(v.shape) for k, v in tensors.items()}
    if set(want) != set(got):
        missing = sorted(set(want) - set(got))
        extra = sorted(set(got) - set(want))
        raise InputError(str(wp), f"tensors do not match config.json's network (missing: "
                         f"{', '.join(missing) or '-'}; unexpected: {', '.join(extra) or '-'})")
    for k, shape in want.items():
        if got[k] != shape:
            raise InputError(str(wp), f"tensor {k!r} has shape {list(got[k])}, config.json's "
                             f"network expects {list(shape)}")
        if not torch.isfinite(tensors[k]).all():
            raise InputError(str(wp), f"tensor {k!r} holds non-finite values")
    model.load_state_dict({k: v.float() for k, v in tensors.items()})
    model.eval()
    return LoadedModel(model, cfg, card, d)
