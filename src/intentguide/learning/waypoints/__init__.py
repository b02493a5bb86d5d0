"""Learned waypoint generator (paper, "Waypoint generation model"; supplement "Training").

- `encoding`: the input X and output y encodings (documented there), decoding to
  Waypoints that lie in their target domains by construction.
- `durations`: integer durations in their windows summing exactly to N.
- `model`: the conditional Gaussian MLP, its NLL and the reward-weighted loss.
- `dataset`: training arrays from a rollout dataset (Parquet shards + manifest).
- `config`: the typed TrainConfig / ModelConfig saved as config.json.
- `artefacts`: model.safetensors + config.json + model_card.json, checked on load.
- `train`: seeded training with early stopping (`train_waypointer`).
- `predict`: `NeuralWaypointer`, the pipeline's `neural` waypointer, and `register`.

Importing this package does not import torch; `model`, `artefacts` and `train` do.
"""

from .durations import project_durations
from .encoding import ENCODING_VERSION, INPUT_DIM, K_MAX, decode, encode_inputs, plan_slots
from .predict import NeuralWaypointer, neural_waypointer, register, shipped_model_dir

__all__ = [
    "ENCODING_VERSION", "INPUT_DIM", "K_MAX", "NeuralWaypointer", "decode", "encode_inputs",
    "neural_waypointer", "plan_slots", "project_durations", "register", "shipped_model_dir",
]
