"""On-disk layout of a dataset: Parquet shards, their content hashes, statistics, manifest.

DIR/shard-{k:05d}.parquet holds indices [k S, min((k+1) S, count)) in index order and is
written whole (temporary file + rename) once all its rows are done. DIR/manifest.json is
rewritten the same way after every shard, so an interruption keeps what is finished.

A shard's `sha256` is taken over a canonical JSON of its deterministic columns (sorted
keys, no spaces, floats as Python's shortest round-trip repr, non-finite floats as the
strings "nan"/"inf"/"-inf"), not over the Parquet bytes: two runs that computed the same
samples have the same hashes whatever the Parquet writer or the timings.
"""

from __future__ import annotations

import hashlib
import io
import json
import math
from collections.abc import Iterable, Sequence
from pathlib import Path
from typing import Any

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq

from ..errors import InputError
from ..schemas import read_json, write_bytes_atomic, write_json_atomic
from ..vocab import STATUSES
from .config import arrow_schema, deterministic_columns

MANIFEST = "manifest.json"
SHARD_GLOB = "shard-*.parquet"


def shard_name(k: int) -> str:
    return f"shard-{k:05d}.parquet"


# --- shards --------------------------------------------------------------------------
def rows_to_table(rows: Sequence[dict[str, Any]], distribution: str = "paper") -> pa.Table:
    """Rows (any order) as a table in index order with the dataset's Arrow schema."""
    ordered = sorted(rows, key=lambda r: r["index"])
    return pa.Table.from_pylist(ordered, schema=arrow_schema(distribution))


def write_shard(path: Path, table: pa.Table) -> None:
    buf = io.BytesIO()
    pq.write_table(table, buf, compression="zstd")
    write_bytes_atomic(path, buf.getvalue())


def read_shard(path: Path, distribution: str = "paper") -> pa.Table:
    return pq.read_table(path, schema=arrow_schema(distribution))


def _canonical(v: Any) -> Any:
    if isinstance(v, float):
        return v if math.isfinite(v) else ("nan" if math.isnan(v) else
                                           ("inf" if v > 0 else "-inf"))
    if isinstance(v, list):
        return [_canonical(x) for x in v]
    return v


def content_hash(table: pa.Table, distribution: str = "paper") -> str:
    """sha256 of the canonical JSON of the dataset's deterministic columns (module
    docstring)."""
    return columns_hash(table, deterministic_columns(distribution))


def columns_hash(table: pa.Table, columns: Sequence[str]) -> str:
    """sha256 of the canonical JSON of `columns` of table: the one content hash of every
    sharded table (datagen, rollouts, examples, evaluations)."""
    cols = table.select(list(columns)).to_pydict()
    canon = {k: [_canonical(v) for v in vals] for k, vals in cols.items()}
    text = json.dumps(canon, sort_keys=True, separators=(",", ":"), allow_nan=False)
    return hashlib.sha256(text.encode()).hexdigest()


def combined_hash(shard_hashes: Iterable[str]) -> str:
    """Content hash of a dataset: sha256 over its shards' hashes in shard order."""
    return hashlib.sha256("\n".join(shard_hashes).encode()).hexdigest()


def directory_sha256(d: Path) -> str:
    """sha256 over the (name, content) of the files directly in directory d, by name: the
    identity of a model directory."""
    h = hashlib.sha256()
    for p in sorted(d.iterdir()):
        if p.is_file():
            h.update(p.name.encode() + b"\0" + p.read_bytes())
    return h.hexdigest()


# --- statistics ----------------------------------------------------------------------
def shard_summary(table: pa.Table) -> dict[str, Any]:
    """Per-shard inputs of the statistics: status counts and converged rewards."""
    status = table.column("status").to_pylist()
    rew = table.column("reward").to_pylist()
    return {"status": {s: status.count(s) for s in STATUSES},
            "rewards": [r for s, r in zip(status, rew, strict=True)
                        if s == "converged" and r is not None]}


def dataset_stats(summaries: Sequence[dict[str, Any]]) -> dict[str, Any]:
    """Counts by status and reward statistics over converged rows (population std),
    from per-shard summaries in shard order."""
    counts = {s: sum(x["status"][s] for x in summaries) for s in STATUSES}
    r = np.array([v for x in summaries for v in x["rewards"]], dtype=float)
    rstats: dict[str, Any]
    if r.size:
        rstats = {"count": int(r.size), "mean": float(r.mean()), "std": float(r.std()),
                  "min": float(r.min()), "max": float(r.max())}
    else:
        rstats = {"count": 0, "mean": None, "std": None, "min": None, "max": None}
    return {"rows": sum(counts.values()), "status": counts,
            "converged_fraction": (counts["converged"] / sum(counts.values())
                                   if sum(counts.values()) else None),
            "reward": rstats}


def stats_match(a: dict[str, Any], b: dict[str, Any], rel: float = 1e-9) -> list[str]:
    """Names of the statistics that differ between a and b (empty list: they match)."""
    bad = []
    if a.get("rows") != b.get("rows"):
        bad.append("rows")
    for s in STATUSES:
        if a.get("status", {}).get(s) != b.get("status", {}).get(s):
            bad.append(f"status.{s}")
    ra, rb = a.get("reward", {}), b.get("reward", {})
    for k in ("count", "mean", "std", "min", "max"):
        x, y = ra.get(k), rb.get(k)
        if x is None or y is None:
            if x is not y:
                bad.append(f"reward.{k}")
        elif not math.isclose(x, y, rel_tol=rel, abs_tol=1e-12):
            bad.append(f"reward.{k}")
    return bad


# --- manifest ------------------------------------------------------------------------
def read_manifest(out_dir: Path, field: str = "out_dir") -> dict[str, Any] | None:
    """The manifest of out_dir, None if there is none; InputError if it is unreadable."""
    p = out_dir / MANIFEST
    if not p.exists():
        return None
    data = read_json(p, field)
    if not isinstance(data, dict) or "config" not in data or "shards" not in data:
        raise InputError(field, f"{str(p)!r} is not an intentguide dataset manifest")
    return data


def write_manifest(out_dir: Path, manifest: dict[str, Any]) -> None:
    write_json_atomic(out_dir / MANIFEST, manifest)


def remove_temporaries(out_dir: Path) -> list[Path]:
    """Delete temporary files a killed writer left (`.shard-*.tmp`, `.manifest.json.*.tmp`)."""
    gone = []
    for p in list(out_dir.glob(".shard-*.tmp")) + list(out_dir.glob(f".{MANIFEST}.*.tmp")):
        p.unlink(missing_ok=True)
        gone.append(p)
    return gone
