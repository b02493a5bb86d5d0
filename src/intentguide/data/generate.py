"""Dataset generation: resumable, sharded, identical for any backend and worker count.

`generate_dataset(out_dir, config, ...)` is the dataset's spec on the sharded engine
(`shards.generate_shards`):
1. Reads out_dir/manifest.json if any. A different config is an InputError (`out_dir`)
   unless force=True, which deletes the dataset's own files (shards, manifest) first.
2. Keeps every shard the manifest lists whose file exists, reads back and has the listed
   row count and content hash; every other shard (missing, unlisted, damaged) is redone.
3. Runs the missing samples on the backend, one task per `chunk_size` consecutive
   indices of one shard, and writes each shard as soon as all its rows are back, then the
   manifest. Sample i depends only on (config.seed, i), so the result does not depend on
   which samples were kept, on the backend or on the number of workers.
An interruption (Ctrl-C, a kill) loses at most the shards in progress; rerunning the same
call finishes the rest. Timings are the only columns that differ between runs.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

from .config import (
    DATASET_SCHEMA,
    DatagenConfig,
    arrow_schema,
    deterministic_columns,
    fixed_parameters,
)
from .sample import run_chunk
from .shards import ShardedReport, ShardFn, TableSpec, generate_shards
from .store import dataset_stats, shard_summary

ProgressFn = Callable[[int, int], None]
"""progress(done_samples, total_samples), called at the start and after each task."""

def dataset_spec(distribution: str = "paper") -> TableSpec:
    """The columns of a dataset of `distribution` (broad: with its per-row chief); the
    deterministic ones are hashed (`store.content_hash`)."""
    return TableSpec(arrow_schema(distribution), deterministic_columns(distribution))


@dataclass
class DatagenReport(ShardedReport):
    """A dataset run (`data.shards.ShardedReport`) with its config; the items are samples."""

    config: DatagenConfig | None = None

    @property
    def new_samples(self) -> int:
        return self.new_items

    @property
    def samples_per_s(self) -> float:
        return self.new_items / self.wall_s if self.wall_s > 0 else float("nan")


def generate_dataset(out_dir: str | Path, config: DatagenConfig, *, backend: str = "local",
                     workers: int = 1, address: str | None = None, force: bool = False,
                     progress: ProgressFn | None = None, on_shard: ShardFn | None = None,
                     chunk_size: int = 1) -> DatagenReport:
    """Generate (or finish) the dataset of `config` in out_dir (module docstring).
    KeyboardInterrupt propagates after the backend is shut down; finished shards stay."""
    cfg = config.to_json()
    rep = generate_shards(
        out_dir, schema_name=DATASET_SCHEMA, config_json=cfg, count=config.count,
        shard_size=config.shard_size, spec=dataset_spec(config.distribution), task_fn=run_chunk,
        task_args=lambda idx: (config.seed, idx, cfg), summarize=shard_summary,
        backend=backend, workers=workers, address=address, force=force,
        chunk_size=chunk_size, progress=progress, on_shard=on_shard,
        extra={"fixed": fixed_parameters(config.distribution)}, stats=dataset_stats,
        summaries_in_entries=False, items="samples")
    return DatagenReport(rep.out_dir, rep.manifest, rep.kept_shards, rep.new_shards,
                         rep.new_items, rep.wall_s, config)
