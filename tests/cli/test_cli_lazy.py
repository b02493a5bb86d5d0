"""Lazy verb registration (`intentguide.cli`): the table of verbs and their modules agrees
with what the modules register, a command line loads only its verb's modules (`--version`
none), and a verb run with only its modules loaded behaves as in the full app."""

from __future__ import annotations

import json
import os
import subprocess
import sys

import pytest
import typer
from typer.testing import CliRunner

from intentguide.cli import MODULES, VERBS, app, modules_for

# run in a fresh process: which verb modules a command line loads, and its exit code
_PROBE = """
import json, sys
from intentguide.cli import main
try:
    main(sys.argv[1:])
except SystemExit as exc:
    code = exc.code
loaded = sorted(m.rsplit('.', 1)[1] for m in sys.modules
                if m.startswith('intentguide.cli.') and m != 'intentguide.cli.common')
print(json.dumps({'code': code, 'loaded': loaded}), file=sys.stderr)
"""


def _probe(*args: str) -> tuple[dict, str]:
    p = subprocess.run([sys.executable, "-c", _PROBE, *args], capture_output=True, text=True,
                       check=False, env={**os.environ, "COLUMNS": "80"}, timeout=120)
    return json.loads(p.stderr.strip().splitlines()[-1]), p.stdout


def _words(text: str) -> str:
    """The help without white space (a terminal and the runner wrap lines differently)."""
    return "".join(text.split())


def test_table_matches_the_registered_verbs() -> None:
    group = typer.main.get_command(app)
    assert list(group.commands) == list(_full_order())  # type: ignore[attr-defined]
    assert set(VERBS) == set(group.commands)  # type: ignore[attr-defined]
    assert {m for ms in VERBS.values() for m in ms} == set(MODULES)
    sub = group.commands["evaluate"].commands  # type: ignore[attr-defined]
    assert set(sub) == {"e2e", "generalisation", "reasoner", "waypoints"}


def _full_order() -> list[str]:
    """The verbs in the order of the help (typer keeps registration order, groups last)."""
    names = [c.name for c in app.registered_commands]
    return [*names, *(g.name for g in app.registered_groups)]


def test_modules_for_a_command_line() -> None:
    assert modules_for(["plan", "--scenario", "default"]) == ("pipeline",)
    assert modules_for(["evaluate", "e2e", "--help"])[0] == "evaluate"
    assert modules_for(["--version"]) == ()
    assert modules_for([]) == MODULES
    assert modules_for(["--help"]) == MODULES
    assert modules_for(["plna"]) == MODULES  # unknown: click suggests from every verb


def test_a_verb_loads_only_its_modules() -> None:
    info, out = _probe("--version")
    assert (info["code"], info["loaded"]) == (0, [])
    assert out.startswith("intentguide ")
    info, out = _probe("plan", "--help")
    assert (info["code"], info["loaded"]) == (0, ["pipeline"])
    full = CliRunner().invoke(app, ["plan", "--help"], env={"COLUMNS": "80"})
    assert _words(out.replace("Usage: -c plan", "Usage: root plan")) == _words(full.stdout)


@pytest.mark.slow
@pytest.mark.parametrize("verb", sorted(VERBS))
def test_every_verb_alone_has_the_full_apps_help(verb: str) -> None:
    info, out = _probe(verb, "--help")
    assert info["code"] == 0
    # a module with an `evaluate` sub-verb loads the group's module with it
    assert set(VERBS[verb]) <= set(info["loaded"]) <= set(VERBS[verb]) | {"evaluate"}
    full = subprocess.run([sys.executable, "-c", _FULL, verb, "--help"], capture_output=True,
                          text=True, check=False, env={**os.environ, "COLUMNS": "80"},
                          timeout=120)
    assert (full.returncode, out) == (0, full.stdout)


_FULL = """
from intentguide.cli import app  # every verb
from intentguide.cli.common import main
main()
"""


_PLAN_PROBE = """
import json, os, sys
os.environ.pop('OPENBLAS_NUM_THREADS', None)
from intentguide.cli import main
try:
    main(sys.argv[1:])
except SystemExit as exc:
    code = exc.code
heavy = sorted({m.split('.')[0] for m in sys.modules if m.split('.')[0] in
                ('scipy', 'torch', 'transformers', 'matplotlib', 'cvxpy', 'jinja2')}
               | {m for m in sys.modules if m == 'intentguide.intent.parse'})
print(json.dumps({'code': code, 'heavy': heavy,
                  'blas': os.environ.get('OPENBLAS_NUM_THREADS')}), file=sys.stderr)
"""


def test_a_plan_loads_none_of_the_heavy_libraries(tmp_path) -> None:
    """A whole default plan (decision, verification, safety report with its Monte Carlo;
    the figures are drawn in a forked process) imports neither scipy, torch, the figure
    library, jinja2 (the shipped chat template is rendered without it) nor the parser of
    words in the main process, and runs numpy's BLAS on one
    thread: the import costs `plan` does not pay (docs/BENCHMARKS.md, "plan wall time")."""
    out = tmp_path / "run"
    p = subprocess.run([sys.executable, "-c", _PLAN_PROBE, "plan", "--scenario", "default",
                        "--out", str(out), "--search", "2"], capture_output=True, text=True,
                       check=False, timeout=300)
    info = json.loads(p.stderr.strip().splitlines()[-1])
    assert info["code"] in (0, None), p.stderr
    assert info["heavy"] == []
    assert info["blas"] == "1"
    assert (out / "trajectory.png").is_file() and (out / "safety.json").is_file()


def test_the_intent_packages_lazy_names_all_resolve() -> None:
    import intentguide.intent as pkg

    assert set(pkg.__all__) == set(pkg._WHERE)
    for name in pkg.__all__:
        assert getattr(pkg, name) is not None
    with pytest.raises(AttributeError):
        pkg.no_such_name  # noqa: B018
