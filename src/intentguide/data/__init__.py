"""Datasets of SCP rollouts, the paper's (X, y, R): sharded Parquet plus a JSON manifest.

- `case`: the one case runner, `solve_case(scenario, plan, waypointer, settings)` ->
  `CaseResult`, and the error-rate guard every run applies to its rows.
- `config`: the typed config (`DatagenConfig`) and the columns.
- `sample`: one sample from (seed, index): scenario, heuristic plan and waypoints, SCP.
- `store`: shard files, content hashes, statistics, the manifest.
- `backends`: local process pool or Dask distributed.
- `generate`: the dataset as a spec on `shards`. `info`: reading a dataset back and
  checking it.
- `shards`: the generic sharded, resumable engine (`TableSpec` + `generate_shards`,
  `read_sharded`) over `backends`, with one content hash (`store.columns_hash`).
- `reasoning`: the reasoning rollouts (M candidates per scenario) on `shards`; the neural
  waypointer is passed in (data/ never imports learning/).
- `cases`: the sample case files of `intentguide sample`.
"""

from .config import DATASET_SCHEMA, DETERMINISTIC_COLUMNS, NONDETERMINISTIC_COLUMNS, DatagenConfig
from .generate import DatagenReport, generate_dataset
from .info import DatasetInfo, dataset_info, read_dataset
from .sample import generate_sample

__all__ = [
    "DATASET_SCHEMA", "DETERMINISTIC_COLUMNS", "NONDETERMINISTIC_COLUMNS", "DatagenConfig",
    "DatagenReport", "DatasetInfo", "dataset_info", "generate_dataset", "generate_sample",
    "read_dataset",
]
