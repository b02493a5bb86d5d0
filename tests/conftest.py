"""Fixtures shared by the test folders (the CLI, the intent parser, ...): an in-process
CLI runner and checks of the bad-input rule; one math thread per test process."""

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

THREAD_VARS = ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS")


def pytest_configure(config: pytest.Config) -> None:
    """`make test` runs two xdist workers on two cores: numpy's OpenBLAS and torch, each with
    a pool of one thread per core in every worker, would oversubscribe the cores and spin
    (the learning tests took twice the CPU). One thread each, set before numpy or torch is
    first imported (nothing above imports them; the workers of the code under test inherit
    the variables). A value already in the environment is kept."""
    for var in THREAD_VARS:
        os.environ.setdefault(var, "1")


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
