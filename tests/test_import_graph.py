"""The import graph of src/intentguide points one way (style.md): no module imports a
module of a higher layer, and there is no import cycle between modules."""

from __future__ import annotations

import ast
import functools
from pathlib import Path

import pytest

PKG = Path(__file__).resolve().parents[1] / "src" / "intentguide"
# Lowest first (style.md). errors, vocab, seeds, gitinfo (the code version) and limits (the
# resource limits of the front ends) are the base;
# schemas (the file formats) check against astro's constants; intent (what the operator
# asked for) reads the scenario model; plotting draws trajectories and their metrics; the
# decision stage (propose, evaluate, select, explain) sits below learning, whose neural
# reasoner implements its Proposer protocol, and below pipeline, which composes it; sim
# flies plans in closed loop (the SCP, the truth, data's backends); jobs are the use cases
# every front end calls (plan, solve); export writes the interchange formats; serve (the
# console's API) and the CLI are front ends, the CLI on top (it starts the server).
LAYERS: tuple[tuple[str, ...], ...] = (
    ("errors", "vocab", "seeds", "gitinfo", "limits"), ("astro",), ("schemas",), ("scenario",),
    ("intent",), ("safety",), ("scp",), ("metrics",), ("plotting",),
    ("data",), ("decision",), ("learning",), ("pipeline",), ("eval",), ("sim",), ("jobs",),
    ("export",), ("serve",), ("cli",),
)
RANK = {name: i for i, names in enumerate(LAYERS) for name in names}


def _module(path: Path) -> str:
    parts = path.relative_to(PKG.parent).with_suffix("").parts
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def _imports(path: Path, module: str) -> set[str]:
    """Absolute names of the intentguide modules `path` imports (anywhere in the file)."""
    is_pkg = path.name == "__init__.py"
    base = module.split(".") if is_pkg else module.split(".")[:-1]
    out: set[str] = set()
    for node in ast.walk(ast.parse(path.read_text(), str(path))):
        if isinstance(node, ast.Import):
            out |= {a.name for a in node.names if a.name.split(".")[0] == "intentguide"}
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                root = base[:len(base) - node.level + 1]
                name = ".".join(root + ([node.module] if node.module else []))
            else:
                name = node.module or ""
            if name.split(".")[0] != "intentguide":
                continue
            out.add(name)
            out |= {f"{name}.{a.name}" for a in node.names}
    return out


FILES = {_module(p): p for p in PKG.rglob("*.py")}


@functools.cache
def graph() -> dict[str, set[str]]:
    """module -> the intentguide modules it imports (parsed once, when a test asks: not
    while every worker collects)."""
    return {mod: {m for m in _imports(path, mod) if m in FILES and m != mod}
            for mod, path in FILES.items()}


def _layer(module: str) -> str:
    parts = module.split(".")
    return parts[1] if len(parts) > 1 else "intentguide"




def test_every_package_has_a_layer():
    assert {_layer(m) for m in FILES} - {"intentguide"} <= set(RANK)


@pytest.mark.parametrize("module", sorted(FILES))
def test_no_import_from_a_higher_layer(module):
    if _layer(module) == "intentguide":
        return
    up = sorted(m for m in graph()[module]
                if _layer(m) != "intentguide" and RANK[_layer(m)] > RANK[_layer(module)])
    assert not up, f"{module} imports higher layers: {up}"


def test_no_import_cycle():
    state: dict[str, int] = {}
    stack: list[str] = []

    def visit(m: str) -> None:
        state[m] = 1
        stack.append(m)
        for n in sorted(graph()[m]):
            if state.get(n) == 1:
                raise AssertionError("import cycle: " + " -> ".join(
                    stack[stack.index(n):] + [n]))
            if n not in state:
                visit(n)
        stack.pop()
        state[m] = 2

    for m in sorted(FILES):
        if m not in state:
            visit(m)

