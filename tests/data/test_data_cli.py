"""`intentguide datagen` and `dataset-info` as a user runs them, including a real kill of
the generator process and a rerun of the same command."""

from __future__ import annotations

import json
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
from typer.testing import CliRunner

from intentguide.cli import app
from intentguide.data import DETERMINISTIC_COLUMNS, DatagenConfig, generate_dataset, read_dataset

EXE = Path(sys.executable).with_name("intentguide")


def _cli(*args):
    return CliRunner().invoke(app, [str(a) for a in args], catch_exceptions=False)


def test_datagen_then_dataset_info(tmp_path):
    out = tmp_path / "ds"
    res = _cli("datagen", "--count", 4, "--seed", 2, "--shard-size", 3, "--workers", 1,
               "--max-iterations", 10, "--out", out)
    assert res.exit_code == 0, res.stderr
    assert "datagen: 2/2 shards, 4 samples (4 new, 0 shards kept)" in res.stdout
    assert "samples/s" in res.stdout
    res = _cli("dataset-info", out)
    assert res.exit_code == 0, res.stdout
    assert "OK: shards and statistics match the manifest" in res.stdout
    assert "recomputed from shards" in res.stdout
    # a rerun of the same command keeps everything
    res = _cli("datagen", "--count", 4, "--seed", 2, "--shard-size", 3, "--workers", 1,
               "--max-iterations", 10, "--out", out)
    assert res.exit_code == 0 and "(0 new, 2 shards kept)" in res.stdout
    # a different config is refused with one line and nothing changed
    before = (out / "manifest.json").read_text()
    res = _cli("datagen", "--count", 5, "--seed", 2, "--shard-size", 3, "--workers", 1,
               "--max-iterations", 10, "--out", out)
    assert res.exit_code == 2 and res.stderr.count("\n") == 1
    assert res.stderr.startswith("error: --out: ") and "different config (count)" in res.stderr
    assert (out / "manifest.json").read_text() == before
    # tampered statistics: exit 1
    m = json.loads(before)
    m["stats"]["reward"]["mean"] = 0.0
    (out / "manifest.json").write_text(json.dumps(m))
    res = _cli("dataset-info", out)
    assert res.exit_code == 1 and "mismatch: reward.mean" in res.stdout


@pytest.mark.parametrize(("args", "field"), [
    (["--count", "0"], "--count"),
    (["--count", "3", "--backend", "ray"], "--backend"),
    (["--count", "3", "--backend", "spark"], "--backend"),
    (["--count", "3", "--address", "tcp://127.0.0.1:1"], "--address"),
    (["--count", "3", "--workers", "0"], "--workers"),
    (["--count", "3", "--shard-size", "0"], "--shard-size"),
    (["--count", "3", "--mission", "docking"], "--mission"),
])
def test_datagen_bad_input(tmp_path, args, field):
    out = tmp_path / "ds"
    res = _cli("datagen", "--out", out, *args)
    assert res.exit_code == 2, res.stdout
    assert res.stderr.count("\n") == 1 and res.stderr.startswith(f"error: {field}:")
    assert not out.exists()


def test_dataset_info_bad_input(tmp_path):
    res = _cli("dataset-info", tmp_path)
    assert res.exit_code == 2 and res.stderr.startswith("error: DIR: ")
    assert "no manifest.json" in res.stderr


def test_killed_generator_resumes_to_the_same_dataset(tmp_path):
    """SIGKILL the real process after its first shard, rerun the same command, compare
    with an uninterrupted run."""
    count, shard, seed, iters = 16, 4, 5, 10
    out = tmp_path / "killed"
    cmd = [str(EXE), "datagen", "--count", str(count), "--seed", str(seed), "--shard-size",
           str(shard), "--workers", "1", "--max-iterations", str(iters), "--out", str(out)]
    proc = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    done_at_kill = None
    try:
        deadline = time.monotonic() + 60
        while time.monotonic() < deadline and proc.poll() is None:
            try:
                m = json.loads((out / "manifest.json").read_text())
            except (OSError, ValueError):
                m = {}
            if m.get("shards_done", 0) >= 1:
                proc.send_signal(signal.SIGKILL)
                done_at_kill = m["shards_done"]
                break
            time.sleep(0.01)
    finally:
        if proc.poll() is None:
            proc.kill()
        proc.wait(timeout=30)
    assert done_at_kill is not None and done_at_kill < count // shard, "not killed mid-way"
    m = json.loads((out / "manifest.json").read_text())
    assert not m["complete"]

    res = subprocess.run(cmd, capture_output=True, text=True, timeout=120)
    assert res.returncode == 0, res.stderr
    assert f"{m['shards_done']} shards kept" in res.stdout
    resumed = json.loads((out / "manifest.json").read_text())
    assert resumed["complete"] and len(resumed["runs"]) == 2

    ref = generate_dataset(tmp_path / "ref", DatagenConfig(
        count=count, seed=seed, shard_size=shard, scp={"max_iterations": iters}))
    assert resumed["content_hash"] == ref.manifest["content_hash"]
    assert resumed["stats"] == ref.manifest["stats"]
    cols = list(DETERMINISTIC_COLUMNS)
    assert read_dataset(out, cols).to_pylist() == read_dataset(tmp_path / "ref", cols).to_pylist()
