"""Fixtures shared by the test folders (the CLI, the intent parser, ...): an in-process
CLI runner and checks of the bad-input rule. Hooks of the run: one math thread per test
process, and the units of work of `--dist loadfile` (a file, or a folder whose conftest
builds session fixtures) handed out to the xdist workers longest first."""

from __future__ import annotations

import json
import os
from collections.abc import Callable
from pathlib import Path
from typing import Any

import pytest
from typer.testing import CliRunner

from intentguide.cli import app
from intentguide.schemas import default_scenario, dump

THREAD_VARS = ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS",
               "INTENTGUIDE_SOLVE_THREADS")

# The order in which `make test` hands out its units of work (`--dist loadfile
# --no-loadscope-reorder`; `_unit_of`): longest first, so that no long unit starts last and
# keeps one worker busy alone at the end. A unit's duration is the sum of its files'; a
# file's is the sum of its tests' in the last run that ran it (pytest's cache); else its
# estimate here (the heaviest files of the default suite, seconds on the 2-core machine);
# else 0 (collection order, after the others).
DURATIONS_KEY = "intentguide/file_durations"
DEFAULT_MARKEXPR = "not slow and not browser"  # pyproject.toml's addopts
ESTIMATED_S = {
    "tests/pipeline/test_pipeline_cli.py": 27, "tests/serve/test_serve_api.py": 23,
    "tests/pipeline/test_decision.py": 22, "tests/learning/test_reasoning_propose.py": 20,
    "tests/scenario/test_scenario_sampling.py": 17, "tests/test_readme_commands.py": 16,
    "tests/learning/test_reasoning_model.py": 16, "tests/astro/test_truth_validation.py": 15,
    "tests/eval/test_eval_e2e_run.py": 13, "tests/data/test_data_cli.py": 13,
    "tests/cli/test_cli_hardening.py": 13, "tests/scp/test_scp_safety.py": 12,
    "tests/data/test_data_generate.py": 12, "tests/cli/test_cli_horizon.py": 12,
    "tests/test_pinned_outputs.py": 11, "tests/safety/test_truth_monte_carlo.py": 10,
    "tests/jobs/test_front_end_parity.py": 10, "tests/learning/test_waypoints_training.py": 9,
    "tests/safety/test_safety_report.py": 7, "tests/serve/test_serve_simulate.py": 6,
    "tests/learning/test_reasoning_lean.py": 6, "tests/cli/test_cli_solve.py": 6,
    "tests/astro/test_mean_osculating.py": 6, "tests/test_code_rules.py": 5}


def pytest_configure(config: pytest.Config) -> None:
    """`make test` runs two xdist workers on two cores: numpy's OpenBLAS and torch, each with
    a pool of one thread per core in every worker, would oversubscribe the cores and spin
    (the torch-heavy test files use about twice the CPU so). One thread each, set before
    numpy or torch is first imported (nothing above imports them; the workers of the code
    under test inherit the variables). The decision's solve threads likewise (one per
    process: the two workers already fill the two cores; tests/pipeline/test_decision.py
    runs two threads on purpose). A value already in the environment is kept."""
    for var in THREAD_VARS:
        os.environ.setdefault(var, "1")


# Folders whose conftest builds session fixtures (a console app with its worker process and
# a plan; a solved plan to fly): each is one unit of work for xdist, so that only one worker
# builds them.
SESSION_FOLDERS = ("tests/serve/", "tests/sim/")


def _file_of(nodeid: str) -> str:
    return nodeid.split("::", 1)[0]


def _unit_of(nodeid: str) -> str:
    """What one xdist worker runs whole: the test's file, or its folder in SESSION_FOLDERS."""
    f = _file_of(nodeid)
    return next((d for d in SESSION_FOLDERS if f.startswith(d)), f)


def pytest_collection_modifyitems(config: pytest.Config, items: list[pytest.Item]) -> None:
    """The units longest first; the tests of a unit in their own order."""
    cache = getattr(config, "cache", None)
    known: dict[str, float] = cache.get(DURATIONS_KEY, {}) if cache is not None else {}
    unit_s: dict[str, float] = {}
    for f in {_file_of(i.nodeid) for i in items}:
        unit_s[_unit_of(f)] = unit_s.get(_unit_of(f), 0.0) + known.get(
            f, ESTIMATED_S.get(f, 0.0))
    order = {u: k for k, u in enumerate(dict.fromkeys(_unit_of(i.nodeid) for i in items))}
    items.sort(key=lambda i: (-unit_s[_unit_of(i.nodeid)], order[_unit_of(i.nodeid)]))


@pytest.hookimpl(optionalhook=True)  # an xdist hook
def pytest_xdist_make_scheduler(config: pytest.Config, log: Any) -> Any:
    """`--dist loadfile` with the units of `_unit_of` (a SESSION_FOLDERS folder whole)."""
    if config.getvalue("dist") != "loadfile":
        return None
    from xdist.scheduler import LoadFileScheduling

    class UnitScheduling(LoadFileScheduling):
        def _split_scope(self, nodeid: str) -> str:
            return _unit_of(nodeid)

    return UnitScheduling(config, log)


_RUN_DURATIONS: dict[str, float] = {}


def pytest_runtest_logreport(report: pytest.TestReport) -> None:
    """Sum each file's setup, call and teardown times (the xdist controller sees every
    worker's reports)."""
    f = _file_of(report.nodeid)
    _RUN_DURATIONS[f] = _RUN_DURATIONS.get(f, 0.0) + report.duration


def pytest_sessionfinish(session: pytest.Session, exitstatus: int) -> None:
    """Record the files' durations for the next run's order: those of the files this run
    ran, the others kept. Only a run of the default suite's whole files records (not one
    with `-m slow`, `-k` or a test's node id)."""
    config = session.config
    cache = getattr(config, "cache", None)
    if (cache is None or hasattr(config, "workerinput") or not _RUN_DURATIONS
            or config.option.markexpr != DEFAULT_MARKEXPR or config.option.keyword
            or any("::" in a for a in config.args)):
        return
    known = cache.get(DURATIONS_KEY, {})
    cache.set(DURATIONS_KEY, {**known, **{k: round(v, 2) for k, v in _RUN_DURATIONS.items()}})


@pytest.fixture
def cli() -> Callable[..., Any]:
    """cli("verb", "--opt", value, ...) -> click Result (stdout and stderr apart)."""
    runner = CliRunner()

    def invoke(*args: Any) -> Any:
        return runner.invoke(app, [str(a) for a in args], catch_exceptions=False)

    return invoke


@pytest.fixture
def write_json(tmp_path: Path) -> Callable[[str, Any], Path]:
    """write_json(name, obj or raw text) -> path under tmp_path/in/."""

    def write(name: str, obj: Any) -> Path:
        p = tmp_path / "in" / name
        p.parent.mkdir(parents=True, exist_ok=True)
        p.write_text(obj if isinstance(obj, str) else json.dumps(obj))
        return p

    return write


@pytest.fixture
def scenario_dict() -> dict[str, Any]:
    return dump(default_scenario())


@pytest.fixture
def out_dir(tmp_path: Path) -> Path:
    d = tmp_path / "out"
    d.mkdir()
    return d


@pytest.fixture
def assert_bad_input() -> Callable[..., str]:
    """Exit code 2, exactly one line on stderr naming `field`, nothing on stdout and nothing
    (no output, no temporary file) in out_dir. Returns the line."""

    def check(result: Any, field: str, out_dir: Path) -> str:
        assert result.exit_code == 2, (result.exit_code, result.stdout, result.stderr)
        lines = result.stderr.splitlines()
        assert len(lines) == 1, result.stderr
        assert lines[0].startswith(f"error: {field}"), lines[0]
        assert result.stdout == ""
        assert list(out_dir.iterdir()) == [], list(out_dir.iterdir())
        return lines[0]

    return check
