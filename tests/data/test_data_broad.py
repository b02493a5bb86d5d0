"""A dataset of the broad distribution: its rows carry their chief and dt, it verifies
and resumes like any dataset, and the waypointer's loader rebuilds each row's scenario
with its own chief (a row rebuilt with the paper's chief would get another dt and fail its
n_steps check); the paper datasets' config and columns are those of before."""

from __future__ import annotations

import math

import pytest

from intentguide.astro.elements import KeplerElements
from intentguide.data import DatagenConfig, dataset_info, generate_dataset, read_dataset
from intentguide.data.config import BROAD_FIELDS, DETERMINISTIC_COLUMNS
from intentguide.learning.waypoints.dataset import _row_case, load_training_arrays
from intentguide.scenario.sampling import sample_scenario

BROAD = DatagenConfig(count=6, seed=4, shard_size=3, distribution="broad",
                      scp={"max_iterations": 15})
PAPER = DatagenConfig(count=4, seed=4, shard_size=2, scp={"max_iterations": 15})


@pytest.fixture(scope="module")
def dirs(tmp_path_factory):
    root = tmp_path_factory.mktemp("broad")
    generate_dataset(root / "b", BROAD)
    generate_dataset(root / "p", PAPER)
    return root / "b", root / "p"


def test_rows_carry_their_chief(dirs):
    b, _ = dirs
    rows = read_dataset(b).to_pylist()
    assert len(rows) == 6
    for r in rows:
        sc = sample_scenario(4, r["index"], distribution="broad")
        assert r["chief_a_m"] == sc.chief.a_m and r["chief_i_deg"] == sc.chief.i_deg
        assert r["chief_e"] == sc.chief.e and r["dt_s"] == sc.dt_s
        assert r["r_koz_m"] == sc.r_koz_m and r["x0_roe_m"] == sc.x0_roe_m
        assert r["n_steps"] == round(r["tf_s"] / r["dt_s"])
    assert len({r["chief_a_m"] for r in rows}) == 6
    info = dataset_info(b)
    assert info.ok and info.manifest["config"]["distribution"] == "broad"
    assert info.manifest["fixed"]["distribution"] == "broad"


def test_paper_config_and_columns_unchanged(dirs):
    _, p = dirs
    m = dataset_info(p).manifest
    assert "distribution" not in m["config"] and m["fixed"]["dt_s"] == 900.0
    cols = read_dataset(p).column_names
    assert not set(cols) & {n for n, _ in BROAD_FIELDS}
    assert tuple(c for c in cols if c in DETERMINISTIC_COLUMNS) == DETERMINISTIC_COLUMNS


def test_loader_uses_each_rows_chief(dirs):
    b, p = dirs
    rows = read_dataset(b).to_pylist()
    for r in rows:
        sc, plan = _row_case(r, {}, math.nan)
        assert sc.chief.a_m == r["chief_a_m"] and sc.dt_s == r["dt_s"]
        kep = KeplerElements.from_degrees(**sc.chief.model_dump())
        assert kep.period_s > 0 and plan.tf_s == r["tf_s"]
    a = load_training_arrays(b)
    conv = sum(r["status"] == "converged" for r in rows)
    assert len(a) == conv and a.skipped == {}
    both = load_training_arrays([p, b])
    assert len(both) == len(load_training_arrays(p)) + len(a)
    assert [q["dir"] for q in both.parts] == [str(p), str(b)]
    assert both.parts[1]["config"]["distribution"] == "broad"


def test_cli_broad_and_bad_distribution(tmp_path):
    from typer.testing import CliRunner

    from intentguide.cli import app

    out = tmp_path / "ds"
    res = CliRunner().invoke(app, ["datagen", "--count", "2", "--seed", "4", "--out",
                                   str(out), "--workers", "1", "--distribution", "broad",
                                   "--max-iterations", "15"])
    assert res.exit_code == 0, res.stderr
    assert dataset_info(out).manifest["config"]["distribution"] == "broad"
    bad = tmp_path / "bad"
    res = CliRunner().invoke(app, ["datagen", "--count", "2", "--out", str(bad),
                                   "--distribution", "wide"])
    assert res.exit_code == 2 and not bad.exists()
    assert res.stderr.strip().splitlines() == [res.stderr.strip()]
    assert res.stderr.startswith("error: --distribution") and "broad" in res.stderr
