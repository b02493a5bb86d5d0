"""Code rules checked on the source: library errors name fields, not CLI flags;
no catch-all exception handler that keeps going, except in the one case runner; no issue
numbers in the code, tests, benchmarks and docs."""

from __future__ import annotations

import ast
import functools
import re
from pathlib import Path

PKG = Path(__file__).resolve().parents[1] / "src" / "intentguide"
CASE_RUNNER = Path("data") / "case.py"
CLI_TOP = Path("cli") / "common.py"  # `guarded`: an internal error -> one line, exit 1
LANE = Path("jobs") / "background.py"  # `_serve`: the call's exception, sent to its caller


@functools.cache
def _trees() -> list[tuple[Path, ast.AST]]:
    """Every module of the package, parsed once per test run."""
    return [(p.relative_to(PKG), ast.parse(p.read_text(), str(p))) for p in PKG.rglob("*.py")]


def _input_error_fields() -> list[tuple[str, int, str]]:
    """(file, line, text) of each string literal in an InputError(...) call, or a `field`
    default, outside cli/."""
    out = []
    for path, tree in _trees():
        if path.parts[0] == "cli":
            continue
        for node in ast.walk(tree):
            strings: list[ast.AST] = []
            if (isinstance(node, ast.Call) and isinstance(node.func, ast.Name)
                    and node.func.id == "InputError"):
                strings = list(node.args)
            elif isinstance(node, ast.arguments):
                names = [a.arg for a in node.args + node.kwonlyargs]
                defaults = [None] * (len(node.args) - len(node.defaults)) + list(node.defaults)
                defaults += list(node.kw_defaults)
                strings = [d for n, d in zip(names, defaults, strict=True)
                           if d is not None and n in ("field", "field_name")]
            for s in strings:
                for c in ast.walk(s):
                    if isinstance(c, ast.Constant) and isinstance(c.value, str):
                        out.append((str(path), c.lineno, c.value))
    return out


def test_library_errors_name_fields_not_flags():
    """Lower layers speak domain names; cli/common.py maps them to flags in one place."""
    found = _input_error_fields()
    assert len(found) > 50  # the check sees the error sites
    flags = [f"{p}:{n}: {t!r}" for p, n, t in found if "--" in t]
    assert not flags, "InputError naming a --flag outside cli/:\n" + "\n".join(flags)


def _catch_all(handler: ast.ExceptHandler) -> bool:
    names = handler.type.elts if isinstance(handler.type, ast.Tuple) else [handler.type]
    return any(n is None or (isinstance(n, ast.Name) and n.id in ("Exception", "BaseException"))
               for n in names)


def test_no_catch_all_outside_the_case_runner():
    """A handler of Exception/BaseException/bare except must re-raise (clean-up), except
    the one in data/case.py, which records the case and feeds the error-rate guard, and
    the one at the top of every command (cli/common.py `guarded`), which ends the command
    with one line and exit code 1 (it raises; it never keeps going), and the one of the
    figures' second lane (jobs/background.py `_serve`), which sends a call's exception to
    the caller, where `result()` raises it (as concurrent.futures' workers do)."""
    found, runner, top, lane = [], 0, 0, 0
    for path, tree in _trees():
        for node in ast.walk(tree):
            if not isinstance(node, ast.ExceptHandler) or not _catch_all(node):
                continue
            if path == CASE_RUNNER:
                runner += 1
            elif path == CLI_TOP and node.body and isinstance(node.body[-1], ast.Raise):
                top += 1
            elif path == LANE and node.name is not None:
                lane += 1
            elif not (node.body and isinstance(node.body[-1], ast.Raise)
                      and node.body[-1].exc is None):
                found.append(f"{path}:{node.lineno}")
    assert runner == 1 and top == 1 and lane == 1
    assert not found, "catch-all handlers that keep going: " + ", ".join(found)


ROOT = PKG.parents[1]
ISSUE_REF = re.compile(r"\bissues?[-_ ]*(?:no\.? ?)?#?\d+", re.I)
TEXT_SUFFIXES = {".py", ".md", ".html", ".js", ".css", ".jinja", ".toml", ".txt", ".cfg"}


def _issue_references() -> list[str]:
    files = [ROOT / "README.md", ROOT / "CHANGELOG.md", ROOT / "Makefile"]
    for folder in ("src", "tests", "benchmarks", "docs"):
        files += [p for p in (ROOT / folder).rglob("*") if p.suffix in TEXT_SUFFIXES]
    out = []
    for p in files:
        for n, line in enumerate(p.read_text(errors="replace").splitlines(), 1):
            out += [f"{p.relative_to(ROOT)}:{n}: {m.group(0)!r}" for m in ISSUE_REF.finditer(line)]
    return out


def test_no_issue_numbers_in_code_or_docs():
    """Code, tests, benchmarks and docs say what a thing is or does, not which issue brought
    it: no "issue" followed by a number (the CHANGELOG included)."""
    for sample in ("(issue " + "12)", "the Issue-" + "13 note", "issues #" + "4"):
        assert ISSUE_REF.search(sample), sample  # the pattern sees the forms in use
    assert not ISSUE_REF.search("the issue's targets")
    found = _issue_references()
    assert not found, "issue numbers:\n" + "\n".join(found)
