"""Reading a dataset back: the manifest, each shard checked, statistics recomputed."""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import pyarrow as pa

from ..errors import InputError
from .config import manifest_distribution
from .store import (
    combined_hash,
    content_hash,
    dataset_stats,
    read_manifest,
    read_shard,
    shard_summary,
    stats_match,
)


@dataclass
class DatasetInfo:
    """What `dataset-info` reports. `ok`: every listed shard verifies and the recomputed
    statistics and content hash equal the manifest's."""

    out_dir: Path
    manifest: dict[str, Any]
    recomputed: dict[str, Any]
    shard_problems: list[str] = field(default_factory=list)
    stat_mismatches: list[str] = field(default_factory=list)
    content_hash: str | None = None

    @property
    def complete(self) -> bool:
        return bool(self.manifest.get("complete"))

    @property
    def ok(self) -> bool:
        return not self.shard_problems and not self.stat_mismatches


def dataset_info(out_dir: str | Path) -> DatasetInfo:
    """Check a dataset directory against its manifest (InputError `DIR` if there is none)."""
    d = Path(out_dir)
    if not d.is_dir():
        raise InputError("DIR", f"{str(d)!r} is not a directory")
    manifest = read_manifest(d, "DIR")
    if manifest is None:
        raise InputError("DIR", f"{str(d)!r} holds no manifest.json (not a dataset)")
    dist = manifest_distribution(manifest)
    problems: list[str] = []
    summaries, hashes = [], []
    for entry in sorted(manifest["shards"], key=lambda e: e.get("shard", 0)):
        name = entry.get("file", "?")
        try:
            table = read_shard(d / name, dist)
        except (OSError, pa.ArrowException) as exc:
            problems.append(f"{name}: unreadable ({type(exc).__name__})")
            continue
        h = content_hash(table, dist)
        if table.num_rows != entry.get("rows"):
            problems.append(f"{name}: {table.num_rows} rows, manifest says {entry.get('rows')}")
        if h != entry.get("sha256"):
            problems.append(f"{name}: content hash differs from the manifest")
        summaries.append(shard_summary(table))
        hashes.append(h)
    recomputed = dataset_stats(summaries)
    mism = stats_match(manifest.get("stats", {}), recomputed)
    chash = combined_hash(hashes) if manifest.get("complete") else None
    if manifest.get("complete") and chash != manifest.get("content_hash"):
        mism.append("content_hash")
    return DatasetInfo(d, manifest, recomputed, problems, mism, chash)


def read_dataset(out_dir: str | Path, columns: list[str] | None = None,
                 require_complete: bool = True) -> pa.Table:
    """All finished shards of a dataset as one table in index order."""
    d = Path(out_dir)
    manifest = read_manifest(d, "DIR")
    if manifest is None:
        raise InputError("DIR", f"{str(d)!r} holds no manifest.json (not a dataset)")
    if require_complete and not manifest.get("complete"):
        raise InputError("DIR", f"{str(d)!r} is incomplete ({manifest.get('shards_done')} of "
                         f"{manifest.get('shards_total')} shards); rerun datagen to finish it")
    entries = sorted(manifest["shards"], key=lambda e: e["shard"])
    dist = manifest_distribution(manifest)
    tables = [read_shard(d / e["file"], dist) for e in entries]
    table = pa.concat_tables(tables) if tables else None
    if table is None:
        raise InputError("DIR", f"{str(d)!r} holds no finished shard")
    return table.select(columns) if columns else table
