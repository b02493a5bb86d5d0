"""The typed training config of the waypoint model, saved next to its weights (config.json).

`ModelConfig` is what config.json holds: the file schema, the input encoding's version,
the network's shapes (checked against the weights on load) and the `TrainConfig` that
produced it. Defaults are the shipped models' settings: 100 epochs at most (cosine
decay over them), patience 10, batch 512, 1 thread; about 1.3 s per epoch on 45,000
training samples on one shared core, so 50,000 samples train in about 2-3 minutes.
"""

from __future__ import annotations

from typing import Final, Literal

from pydantic import BaseModel, ConfigDict, Field, model_validator

from ...schemas import Finite
from .encoding import ENCODING_VERSION, INPUT_DIM, K_MAX

MODEL_CONFIG_SCHEMA: Final = "intentguide.waypointer/1"
THREADS_NOTE = (
    "Measured on the 2-core CPU shared with other jobs (load average ~7), 50,000 synthetic "
    "samples, batch 512: 1 torch thread 1.3-1.9 s per epoch, 2 threads 7-42 s per epoch. "
    "The MLP is too small to gain from a second thread, and a thread competing with "
    "another process for a core stalls every step, so the default is 1 thread.")
Variant = Literal["weighted", "unweighted"]


class TrainConfig(BaseModel):
    """Everything a training run's result depends on (besides the dataset)."""

    model_config = ConfigDict(extra="forbid", frozen=True, allow_inf_nan=False)

    variant: Variant = Field("weighted", description="weighted: reward-weighted MLE "
                             "(supplement, Training); unweighted: plain MLE")
    seed: int = Field(0, ge=0, description="split permutation, initialisation, shuffling")
    val_fraction: Finite = Field(0.1, gt=0.0, lt=1.0)
    epochs: int = Field(100, ge=1, description="most epochs (early stopping ends sooner)")
    patience: int = Field(10, ge=1, description="epochs without a better validation loss "
                          "before stopping")
    min_delta: Finite = Field(1e-4, ge=0.0, description="improvement that counts")
    batch_size: int = Field(512, ge=2)
    lr: Finite = Field(2e-3, gt=0.0, description="AdamW peak learning rate")
    lr_min_fraction: Finite = Field(0.05, gt=0.0, le=1.0,
                                    description="cosine decay to lr * this over `epochs`")
    weight_decay: Finite = Field(1e-4, ge=0.0)
    hidden: int = Field(256, ge=1)
    layers: int = Field(3, ge=1)
    log_std_min: Finite = -5.0
    log_std_max: Finite = 2.0
    threads: int = Field(1, ge=1, description="torch.set_num_threads (see THREADS_NOTE)")
    max_time_s: Finite | None = Field(None, gt=0.0, description="wall-clock budget; "
                                      "None: none (a budget makes the result timing-dependent)")

    @model_validator(mode="after")
    def _std_bounds(self) -> TrainConfig:
        if not self.log_std_min < self.log_std_max:
            raise ValueError("log_std_min must be below log_std_max")
        return self


class ModelConfig(BaseModel):
    """config.json of a model directory."""

    model_config = ConfigDict(extra="forbid", frozen=True, populate_by_name=True)

    schema_: Literal["intentguide.waypointer/1"] = Field(MODEL_CONFIG_SCHEMA, alias="schema")
    encoding_version: str = ENCODING_VERSION
    input_dim: int = INPUT_DIM
    k_max: int = K_MAX
    train: TrainConfig
