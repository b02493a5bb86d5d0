"""Dataset generation: determinism across worker counts and backends, resume after an
interruption, config checks, kept failures, manifest statistics vs the shards."""

from __future__ import annotations

import json
import math

import numpy as np
import pyarrow.parquet as pq
import pytest

from intentguide.data import (
    DETERMINISTIC_COLUMNS,
    DatagenConfig,
    dataset_info,
    generate_dataset,
    generate_sample,
    read_dataset,
)
from intentguide.data.store import shard_name
from intentguide.errors import InputError
from intentguide.vocab import STATUSES

# 5 samples in shards of 2: shards of 2, 2 and 1 rows. A low iteration limit keeps each
# solve short (the content is still a deterministic function of the config).
CONFIG = DatagenConfig(count=5, seed=11, shard_size=2, scp={"max_iterations": 15})


def _det(out) -> list[dict]:
    return read_dataset(out, columns=list(DETERMINISTIC_COLUMNS)).to_pylist()


@pytest.fixture(scope="module")
def reference(tmp_path_factory):
    """The uninterrupted in-process run (local backend, 1 worker)."""
    out = tmp_path_factory.mktemp("ref") / "ds"
    rep = generate_dataset(out, CONFIG)
    assert rep.complete and rep.new_samples == 5 and rep.new_shards == [0, 1, 2]
    return out, rep.manifest


def test_layout_and_manifest(reference):
    out, m = reference
    assert sorted(p.name for p in out.iterdir()) == [
        "manifest.json", shard_name(0), shard_name(1), shard_name(2)]
    assert m["schema"] == "intentguide.dataset/1"
    assert m["config"] == CONFIG.to_json() and m["config"]["scp"]["max_iterations"] == 15
    assert [e["rows"] for e in m["shards"]] == [2, 2, 1]
    assert [(e["start"], e["stop"]) for e in m["shards"]] == [(0, 2), (2, 4), (4, 5)]
    assert m["complete"] and len(m["content_hash"]) == 64
    assert m["code_version"].startswith("intentguide ")
    assert sum(m["stats"]["status"].values()) == 5
    table = read_dataset(out)
    assert table.column("index").to_pylist() == list(range(5))
    assert set(table.column("status").to_pylist()) <= set(STATUSES)
    row = table.slice(3, 1).to_pylist()[0]
    assert len(row["x0_roe_m"]) == 6 and len(row["intent"]) == 4
    assert len(row["wp_roe_m"]) == 6 * len(row["b_seq"]) == 6 * len(row["wp_steps"])
    assert sum(row["wp_steps"]) == row["n_steps"] == round(row["tf_s"] / 900.0)
    assert row["wall_s"] > 0


def test_manifest_statistics_match_the_shards(reference):
    out, m = reference
    info = dataset_info(out)
    assert info.ok and info.complete and info.content_hash == m["content_hash"]
    # independently of the library's own summary code
    status, rew = [], []
    for e in m["shards"]:
        t = pq.read_table(out / e["file"])
        status += t.column("status").to_pylist()
        rew += [r for s, r in zip(t.column("status").to_pylist(),
                                  t.column("reward").to_pylist(), strict=True)
                if s == "converged"]
    assert m["stats"]["status"] == {s: status.count(s) for s in STATUSES}
    r = np.array(rew)
    st = m["stats"]["reward"]
    assert st["count"] == r.size
    for key, val in (("mean", r.mean()), ("std", r.std()), ("min", r.min()),
                     ("max", r.max())):
        assert math.isclose(st[key], val, rel_tol=1e-12)


def test_dataset_info_detects_a_tampered_manifest(reference, tmp_path):
    import shutil

    out = tmp_path / "copy"
    shutil.copytree(reference[0], out)
    m = json.loads((out / "manifest.json").read_text())
    m["stats"]["status"]["converged"] += 1
    (out / "manifest.json").write_text(json.dumps(m))
    info = dataset_info(out)
    assert not info.ok and "status.converged" in info.stat_mismatches


@pytest.mark.parametrize(("backend", "workers"), [("local", 2), ("dask", 2)])
def test_same_dataset_for_any_workers_and_backend(reference, tmp_path, backend, workers):
    out = tmp_path / "ds"
    rep = generate_dataset(out, CONFIG, backend=backend, workers=workers)
    ref_out, ref_m = reference
    assert rep.manifest["content_hash"] == ref_m["content_hash"]
    assert [e["sha256"] for e in rep.manifest["shards"]] == [
        e["sha256"] for e in ref_m["shards"]]
    assert rep.manifest["stats"] == ref_m["stats"]
    assert _det(out) == _det(ref_out)
    assert rep.manifest["runs"][-1]["backend"] == backend


def test_interrupted_run_resumes_to_the_same_dataset(reference, tmp_path):
    out = tmp_path / "ds"

    def stop(k):
        raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        generate_dataset(out, CONFIG, on_shard=stop)
    m = json.loads((out / "manifest.json").read_text())
    assert m["shards_done"] == 1 and not m["complete"] and m["content_hash"] is None
    assert m["runs"][-1]["interrupted"]
    assert sorted(p.name for p in out.glob("shard-*")) == [shard_name(0)]
    assert dataset_info(out).ok  # a partial dataset is consistent too
    first = (out / shard_name(0)).stat().st_mtime_ns

    rep = generate_dataset(out, CONFIG, workers=2)
    assert rep.kept_shards == [0] and rep.new_shards == [1, 2] and rep.new_samples == 3
    assert (out / shard_name(0)).stat().st_mtime_ns == first  # kept, not rewritten
    assert rep.manifest["content_hash"] == reference[1]["content_hash"]
    assert _det(out) == _det(reference[0])
    assert len(rep.manifest["runs"]) == 2

    again = generate_dataset(out, CONFIG)  # nothing left to do
    assert again.new_samples == 0 and again.kept_shards == [0, 1, 2]


def test_damaged_or_unlisted_shards_are_redone(reference, tmp_path):
    import shutil

    out = tmp_path / "ds"
    shutil.copytree(reference[0], out)
    t = pq.read_table(out / shard_name(1))
    pq.write_table(t.slice(0, 1), out / shard_name(1))  # a row lost
    (out / shard_name(2)).unlink()
    (out / ".shard-00002.parquet.x.tmp").write_bytes(b"partial")  # a killed writer's file
    rep = generate_dataset(out, CONFIG)
    assert rep.kept_shards == [0] and sorted(rep.new_shards) == [1, 2]
    assert rep.manifest["content_hash"] == reference[1]["content_hash"]
    assert not list(out.glob(".*.tmp"))


def test_a_different_config_is_refused_unless_forced(reference, tmp_path):
    import shutil

    out = tmp_path / "ds"
    shutil.copytree(reference[0], out)
    other = DatagenConfig(count=5, seed=12, shard_size=2, scp={"max_iterations": 15})
    with pytest.raises(InputError) as exc:
        generate_dataset(out, other)
    assert str(exc.value).startswith("out_dir: ")
    assert "holds a dataset with a different config (seed); use a new directory or `force`" in (
        str(exc.value))
    small = DatagenConfig(count=3, seed=12, shard_size=5, scp={"max_iterations": 15})
    rep = generate_dataset(out, small, force=True)
    assert rep.complete and sorted(p.name for p in out.glob("shard-*")) == [shard_name(0)]
    assert rep.manifest["config"]["seed"] == 12


def test_backend_and_config_errors(tmp_path):
    with pytest.raises(InputError, match=r"^backend: ray is not supported in this build; "
                                         r"use `backend` dask"):
        generate_dataset(tmp_path / "a", CONFIG, backend="ray")
    with pytest.raises(InputError, match=r"^address: is only used with `backend` dask"):
        generate_dataset(tmp_path / "a", CONFIG, address="tcp://127.0.0.1:1")
    with pytest.raises(InputError, match=r"^workers: must be a positive integer"):
        generate_dataset(tmp_path / "a", CONFIG, workers=0)
    assert not (tmp_path / "a").exists()
    f = tmp_path / "file"
    f.write_text("x")
    with pytest.raises(InputError, match=r"is a file, expected a directory"):
        generate_dataset(f, CONFIG)
    with pytest.raises(ValueError, match="unknown SCP setting"):
        DatagenConfig(count=1, seed=0, scp={"max_iters": 3})


def test_sample_depends_only_on_seed_and_index():
    a = generate_sample(11, 7, CONFIG)
    b = generate_sample(11, 7, CONFIG)
    assert {k: a[k] for k in DETERMINISTIC_COLUMNS} == {k: b[k] for k in DETERMINISTIC_COLUMNS}
    assert generate_sample(11, 8, CONFIG)["x0_roe_m"] != a["x0_roe_m"]


def test_failed_solves_are_kept_with_their_status():
    cfg = DatagenConfig(count=1, seed=11, scp={"max_iterations": 1, "weight": 1e-3})
    rows = [generate_sample(11, i, cfg) for i in range(6)]
    failed = [r for r in rows if r["status"] != "converged"]
    assert failed, [r["status"] for r in rows]
    for r in failed:
        assert r["status"] in STATUSES and r["fuel_mps"] is not None and r["iterations"] >= 0


def test_dask_cluster_given_by_address(reference, tmp_path):
    """--address: a running scheduler (here a local one on 127.0.0.1 with 2 workers)."""
    from distributed import LocalCluster

    with LocalCluster(n_workers=2, threads_per_worker=1, processes=True, host="127.0.0.1",
                      dashboard_address=None) as cluster:
        rep = generate_dataset(tmp_path / "ds", CONFIG, backend="dask",
                               address=cluster.scheduler_address)
    assert rep.manifest["content_hash"] == reference[1]["content_hash"]
    assert rep.manifest["runs"][-1]["address"] == cluster.scheduler_address


def test_shards_finished_out_of_order_give_the_same_dataset(reference, tmp_path, monkeypatch):
    """Workers finish tasks in any order (the CI flake of a 2-worker resume): results
    arriving last-first give the same content, and the report lists shards by index."""
    from intentguide.data import backends

    def reversed_run(self, fn, tasks):
        yield from reversed([fn(*t) for t in tasks])

    monkeypatch.setattr(backends.LocalBackend, "run", reversed_run)
    rep = generate_dataset(tmp_path / "ds", CONFIG)
    assert rep.complete and rep.new_shards == [0, 1, 2]
    assert rep.manifest["content_hash"] == reference[1]["content_hash"]
    assert _det(tmp_path / "ds") == _det(reference[0])
