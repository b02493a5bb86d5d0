"""The sharded, resumable run engine: a `TableSpec` (Arrow schema with an integer `index`
column, and the columns that are a deterministic function of the config) plus a task
function give `generate_shards`, which verifies the kept shards (row count, indices,
content hash), runs the rest on a backend (`backends`: local pool or Dask), writes each
shard whole and atomically and then the manifest, and checks the rows with the case
runner's error-rate guard. `read_sharded` reads a complete run back. Used by the reasoning
datasets (`generate`: the datagen spec), the reasoning rollouts and examples and the
end-to-end evaluation; the waypoint evaluation runs its cases on the same `backends`.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import pyarrow as pa
import pyarrow.parquet as pq

from ..errors import InputError
from .backends import make_backend
from .case import ErrorRateGuard
from .provenance import code_version, utc_now
from .store import (
    MANIFEST,
    SHARD_GLOB,
    columns_hash,
    combined_hash,
    read_manifest,
    remove_temporaries,
    shard_name,
    write_manifest,
    write_shard,
)


@dataclass(frozen=True)
class TableSpec:
    """An Arrow schema with an integer `index` column and the names of the columns that
    are a deterministic function of the config (hashed); the others are timings."""

    schema: pa.Schema
    deterministic: tuple[str, ...]

    def table(self, rows: Sequence[dict[str, Any]]) -> pa.Table:
        return pa.Table.from_pylist(sorted(rows, key=lambda r: r["index"]), schema=self.schema)

    def read(self, path: Path) -> pa.Table:
        return pq.read_table(path, schema=self.schema)

    def content_hash(self, table: pa.Table) -> str:
        """sha256 of the canonical JSON of the deterministic columns (`store.columns_hash`)."""
        return columns_hash(table, self.deterministic)


@dataclass
class ShardedReport:
    out_dir: Path
    manifest: dict[str, Any]
    kept_shards: list[int] = field(default_factory=list)
    new_shards: list[int] = field(default_factory=list)
    new_items: int = 0
    wall_s: float = 0.0

    @property
    def complete(self) -> bool:
        return bool(self.manifest.get("complete"))


def _shard_ranges(count: int, shard_size: int) -> list[range]:
    return [range(a, min(a + shard_size, count)) for a in range(0, count, shard_size)]


def config_diff(old: dict[str, Any], new: dict[str, Any]) -> list[str]:
    """The (dotted) keys whose values differ between two configs."""
    out = []
    for k in sorted(set(old) | set(new)):
        if isinstance(old.get(k), dict) and isinstance(new.get(k), dict):
            out += [f"{k}.{s}" for s in config_diff(old[k], new[k])]
        elif old.get(k) != new.get(k):
            out.append(k)
    return out


def prepare_out_dir(out_dir: Path, config_json: dict[str, Any], force: bool,
                    field_name: str = "out_dir", count_key: str | None = None
                    ) -> dict[str, Any] | None:
    """The old manifest of out_dir if its config equals config_json, or differs from it
    only in the top-level `count_key` (a dataset grown or cut: every row depends only on
    the config without the count and on its index, so the kept shards stay valid; a shard
    whose range the new count changes is redone by `verified_shards`); None for a new or
    forced directory (force deletes shards and manifest); InputError otherwise."""
    if out_dir.exists() and not out_dir.is_dir():
        raise InputError(field_name, f"{str(out_dir)!r} is a file, expected a directory")
    if not out_dir.exists():
        return None
    try:
        old = read_manifest(out_dir, field_name)
    except InputError:
        if not force:
            raise
        old = None
    if force:
        for p in out_dir.glob(SHARD_GLOB):
            p.unlink()
        (out_dir / MANIFEST).unlink(missing_ok=True)
        remove_temporaries(out_dir)
        return None
    if old is not None and old.get("config") != config_json:
        diff = config_diff(old.get("config") or {}, config_json)
        if count_key is not None and diff == [count_key]:
            return old
        raise InputError(field_name, f"{str(out_dir)!r} holds a dataset with a different "
                         f"config ({', '.join(diff)}); use a new directory or `force`")
    return old


def verified_shards(out_dir: Path, spec: TableSpec, ranges: Sequence[range],
                    old: dict[str, Any] | None, exact_indices: bool = True
                    ) -> dict[int, tuple[dict[str, Any], pa.Table]]:
    """{k: (manifest entry, table)} of the listed shards whose file reads back with the
    listed content hash and with exactly the indices of ranges[k] (exact_indices) or only
    indices inside it (tables whose shards hold a subset of their range)."""
    kept: dict[int, tuple[dict[str, Any], pa.Table]] = {}
    for entry in (old or {}).get("shards", []):
        k = int(entry.get("shard", -1))
        if not 0 <= k < len(ranges) or entry.get("file") != shard_name(k):
            continue
        try:
            table = spec.read(out_dir / shard_name(k))
        except (OSError, pa.ArrowException):
            continue
        idx = table.column("index").to_pylist()
        if not (idx == list(ranges[k]) if exact_indices else all(i in ranges[k] for i in idx)):
            continue
        if spec.content_hash(table) != entry.get("sha256"):
            continue
        kept[k] = (entry, table)
    return kept


ShardFn = Callable[[int], None]
"""on_shard(k), called after shard k and the manifest are written."""


def summed(summaries: Sequence[dict[str, Any]]) -> dict[str, Any]:
    """The default run statistics: the shards' summaries added key by key."""
    stats: dict[str, Any] = {}
    for summary in summaries:
        for key, v in summary.items():
            stats[key] = stats.get(key, 0) + v
    return stats


def generate_shards(out_dir: str | Path, *, schema_name: str, config_json: dict[str, Any],
                    count: int, shard_size: int, spec: TableSpec,
                    task_fn: Callable[..., list[dict[str, Any]]],
                    task_args: Callable[[list[int]], tuple[Any, ...]],
                    summarize: Callable[[pa.Table], dict[str, Any]],
                    backend: str = "local", workers: int = 1, address: str | None = None,
                    force: bool = False, chunk_size: int = 1,
                    progress: Callable[[int, int], None] | None = None,
                    on_shard: ShardFn | None = None,
                    extra: dict[str, Any] | None = None,
                    stats: Callable[[Sequence[dict[str, Any]]], dict[str, Any]] = summed,
                    summaries_in_entries: bool = True, items: str = "items",
                    count_key: str | None = None) -> ShardedReport:
    """Resumable sharded generation of `count` rows (index 0..count-1) into out_dir.

    task_fn(*task_args(indices)) returns the rows of `indices` (chunks of chunk_size of one
    shard); it runs on the backend. summarize(table) gives a shard's statistics (kept in
    its manifest entry if summaries_in_entries), stats(summaries in shard order) the run's.
    The manifest (schema_name) holds the config, `extra`, the shard entries, the
    statistics and, once complete, the combined content hash; each run is logged with its
    new_<items> count (and, when it changed the count, its `count` from `grown_from`).
    count_key names the config key that holds `count`: a directory whose config differs
    only in it is grown (or cut) in place, its shards kept (`prepare_out_dir`).
    KeyboardInterrupt propagates after the backend is shut down;
    finished shards stay."""
    be = make_backend(backend, workers, address)
    if chunk_size < 1:
        raise ValueError("chunk_size must be at least 1")
    out = Path(out_dir)
    old = prepare_out_dir(out, config_json, force, count_key=count_key)
    out.mkdir(parents=True, exist_ok=True)
    remove_temporaries(out)
    ranges = _shard_ranges(count, shard_size)
    for entry in (old or {}).get("shards", []):  # a cut count: its shards past the end go
        if int(entry.get("shard", -1)) >= len(ranges):
            (out / shard_name(int(entry["shard"]))).unlink(missing_ok=True)
    kept = verified_shards(out, spec, ranges, old)
    entries: dict[int, dict[str, Any]] = {
        k: e if "summary" in e else {**e, "summary": summarize(t)} for k, (e, t) in kept.items()}
    run = {"started": utc_now(), "backend": backend, "workers": workers, "address": address,
           "code_version": code_version(), "kept_shards": len(kept)}
    if old is not None and old.get("count") not in (None, count):
        run.update({"grown_from": old.get("count"), "count": count})
    runs = list((old or {}).get("runs", [])) + [run]
    created = (old or {}).get("created") or utc_now()

    def manifest() -> dict[str, Any]:
        order = sorted(entries)
        complete = len(order) == len(ranges)
        shards = [entries[k] if summaries_in_entries else
                  {key: v for key, v in entries[k].items() if key != "summary"}
                  for k in order]
        m = {"schema": schema_name, "config": config_json, **(extra or {}),
             "code_version": code_version(),
             "created": created, "updated": utc_now(), "complete": complete, "count": count,
             "shards_total": len(ranges), "shards_done": len(order),
             "columns": {"deterministic": list(spec.deterministic),
                         "nondeterministic": [n for n in spec.schema.names
                                              if n not in spec.deterministic]},
             "shards": shards, "stats": stats([entries[k]["summary"] for k in order]),
             "content_hash": (combined_hash(entries[k]["sha256"] for k in order)
                              if complete else None),
             "runs": runs}
        write_manifest(out, m)
        return m

    todo = [k for k in range(len(ranges)) if k not in kept]
    report = ShardedReport(out, manifest(), kept_shards=sorted(kept))
    done = count - sum(len(ranges[k]) for k in todo)
    if progress:
        progress(done, count)
    pending: dict[int, list[dict[str, Any]]] = {k: [] for k in todo}
    tasks = [task_args(list(ranges[k])[a:a + chunk_size]) for k in todo
             for a in range(0, len(ranges[k]), chunk_size)]
    guard = ErrorRateGuard(f"{schema_name} {out}")
    t0 = time.perf_counter()
    try:
        if tasks:
            with be:
                run["workers"] = getattr(be, "slots", workers)
                for rows in be.run(task_fn, tasks):
                    guard.add(rows)
                    k = rows[0]["index"] // shard_size
                    pending[k].extend(rows)
                    done += len(rows)
                    report.new_items += len(rows)
                    if progress:
                        progress(done, count)
                    if len(pending[k]) == len(ranges[k]):
                        table = spec.table(pending.pop(k))
                        write_shard(out / shard_name(k), table)
                        entries[k] = {"shard": k, "file": shard_name(k),
                                      "start": ranges[k].start, "stop": ranges[k].stop,
                                      "rows": table.num_rows,
                                      "sha256": spec.content_hash(table),
                                      "code_version": code_version(),
                                      "summary": summarize(table)}
                        report.new_shards.append(k)
                        manifest()
                        if on_shard:
                            on_shard(k)
    finally:
        report.new_shards.sort()  # workers finish shards in any order; report them by index
        report.wall_s = time.perf_counter() - t0
        run.update({"finished": utc_now(), f"new_{items}": report.new_items,
                    "new_shards": len(report.new_shards), "wall_s": round(report.wall_s, 3),
                    "interrupted": bool(pending)})
        report.manifest = manifest()
    return report


def read_sharded(out_dir: str | Path, spec: TableSpec, field_name: str = "data_dir",
                 require_complete: bool = True) -> tuple[pa.Table, dict[str, Any]]:
    """(all shards in index order, manifest) of a generated directory."""
    d = Path(out_dir)
    m = read_manifest(d, field_name) if d.is_dir() else None
    if m is None:
        raise InputError(field_name, f"{str(d)!r} holds no manifest.json")
    if require_complete and not m.get("complete"):
        raise InputError(field_name, f"{str(d)!r} is incomplete ({m.get('shards_done')} of "
                         f"{m.get('shards_total')} shards); rerun the command to finish it")
    try:
        tables = [spec.read(d / e["file"]) for e in sorted(m["shards"],
                                                             key=lambda e: e["shard"])]
    except (OSError, pa.ArrowException) as exc:
        raise InputError(field_name, f"cannot read a shard of {str(d)!r} ({exc})") from None
    if not tables:
        raise InputError(field_name, f"{str(d)!r} holds no finished shard")
    return pa.concat_tables(tables), m
