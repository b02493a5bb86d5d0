"""Datasets of SCP rollouts, the paper's (X, y, R): sharded Parquet plus a JSON manifest.

- `config`: the typed config (`DatagenConfig`) and the columns.
- `sample`: one sample from (seed, index): scenario, heuristic plan and waypoints, SCP.
- `store`: shard files, content hashes, statistics, the manifest.
- `backends`: local process pool or Dask distributed.
- `generate`: the resumable generator. `info`: reading a dataset back and checking it.
"""

from .config import (
    DATASET_SCHEMA,
    DETERMINISTIC_COLUMNS,
    NONDETERMINISTIC_COLUMNS,
    DatagenConfig,
)
from .generate import DatagenReport, generate_dataset
from .info import DatasetInfo, dataset_info, read_dataset
from .sample import generate_sample

__all__ = [
    "DATASET_SCHEMA", "DETERMINISTIC_COLUMNS", "NONDETERMINISTIC_COLUMNS", "DatagenConfig",
    "DatagenReport", "DatasetInfo", "dataset_info", "generate_dataset", "generate_sample",
    "read_dataset",
]
