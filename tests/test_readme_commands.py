"""Every command the README shows is run by a test, so a promise there cannot silently stop
being true: the commands of its `sh` blocks and the examples of its command table, in the
order a reader meets them, in one fresh working folder (the examples/ folder copied in).

The fast ones run in the default suite; the long jobs (the plans of the overrides and of a
day, datagen, training, the evaluations, the server) run in `make test-slow`, the
datasets, training budgets and evaluation sizes scaled down by SCALED (the same command
otherwise). `make test` is this suite and is not run from inside it; `make demo` and
`make console` run the commands the Makefile gives them. A server command whose port is
taken on the test machine runs on a free port instead."""

from __future__ import annotations

import re
import shlex
import shutil
import socket
import subprocess
import sys
import time
from pathlib import Path

import pytest
from typer.testing import CliRunner

from intentguide.cli import app

ROOT = Path(__file__).resolve().parents[1]
README = ROOT / "README.md"
MAKE = {"make demo": "intentguide plan --scenario default --out out/demo --force",
        "make console": "intentguide serve --host 127.0.0.1 --port 8765 --workers 2"}
NOT_RUN = {"make test"}  # this suite
FAST = ("describe", "sample", "propagate", "solve", "verify", "metrics", "plot", "export",
        "plan --scenario examples/tle_case.json")
SCALED = {"--count 1000": "--count 12", "--scenarios 50": "--scenarios 2",
          "--time-budget-min 5": "--time-budget-min 0.05", "--cases 500": "--cases 2",
          "--cases 200": "--cases 2"}


def readme_commands() -> list[str]:
    """The README's commands, in order: `sh` blocks (comments dropped, `.venv/bin/`
    removed, make targets replaced by their Makefile command) and the command table."""
    text = README.read_text()
    out = []
    for block in re.findall(r"```sh\n(.*?)```", text, re.S):
        for line in block.splitlines():
            cmd = line.split("#", 1)[0].strip().replace(".venv/bin/", "")
            if cmd and cmd not in NOT_RUN:
                out.append(MAKE.get(cmd, cmd))
    out += re.findall(r"\| `(intentguide [^`]+)` \|$", text, re.M)
    return out


def _fast(cmd: str) -> bool:
    verb = cmd.split()[1]
    return any(cmd.startswith(f"intentguide {f}") for f in FAST) and verb != "serve"


def test_the_makefile_runs_what_the_readme_says():
    text = (ROOT / "Makefile").read_text()
    assert "$(BIN)/intentguide plan --scenario default --out $(OUT) --force" in text
    assert "OUT ?= out/demo" in text
    assert "intentguide serve --host 127.0.0.1 --port $(PORT) --workers $(WORKERS)" in text
    assert re.search(r"^WORKERS \?= 2$", text, re.M) and "PORT ?= 8765" in text


def test_every_readme_command_is_covered():
    cmds = readme_commands()
    assert len(cmds) >= 20
    for cmd in cmds:
        assert cmd.startswith("intentguide "), cmd
        shlex.split(cmd)  # parses as a shell command line
    verbs = {c.split()[1] for c in cmds}
    assert {"plan", "export", "solve", "verify", "serve", "datagen", "evaluate"} <= verbs


def _run(cmd: str) -> None:
    for a, b in SCALED.items():
        cmd = cmd.replace(a, b)
    args = shlex.split(cmd)[1:]
    if args[0] == "serve":
        return _serve(args)
    res = CliRunner().invoke(app, args, catch_exceptions=False)
    assert res.exit_code == 0, (cmd, res.stdout[-2000:], res.stderr[-2000:])


def _serve(args: list[str]) -> None:
    """Start the server as the README says, ask for /api/health, stop it."""
    import httpx

    i = args.index("--port") + 1
    port = int(args[i])
    with socket.socket() as s:
        busy = s.connect_ex(("127.0.0.1", port)) == 0
    if busy:  # the README's port is taken here: the same command on a free port
        with socket.socket() as s:
            s.bind(("127.0.0.1", 0))
            port = s.getsockname()[1]
        args = [*args[:i], str(port), *args[i + 1:]]
    proc = subprocess.Popen([sys.executable, "-c", "from intentguide.cli import main; main()",
                             *args],
                            stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    try:
        deadline = time.monotonic() + 120
        while True:
            try:
                r = httpx.get(f"http://127.0.0.1:{port}/api/health", timeout=2)
                if r.json().get("ready"):
                    break
            except httpx.HTTPError:
                pass
            assert proc.poll() is None, proc.stderr.read().decode() if proc.stderr else ""
            assert time.monotonic() < deadline, "the server did not come up in 120 s"
            time.sleep(0.5)
    finally:
        proc.terminate()
        proc.wait(30)


@pytest.fixture
def workdir(tmp_path, monkeypatch):
    shutil.copytree(ROOT / "examples", tmp_path / "examples")
    monkeypatch.chdir(tmp_path)
    return tmp_path


def test_readme_fast_commands_run(workdir):
    """The fast commands in README order (the solve, verify, metrics and plot examples use
    the sample's files; the export the TLE plan's)."""
    cmds = [c for c in readme_commands() if _fast(c)]
    assert any(c.startswith("intentguide export") for c in cmds)
    for cmd in cmds:
        _run(cmd)
    assert (workdir / "out/tle/deputy.oem").read_text().startswith("CCSDS_OEM_VERS")


@pytest.mark.slow
def test_readme_long_commands_run(workdir):
    """Every other README command, in order, after the fast ones it depends on."""
    for cmd in readme_commands():
        _run(cmd)
    assert (workdir / "out/day/trajectory.json").exists()
