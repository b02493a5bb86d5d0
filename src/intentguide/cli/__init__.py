"""Command line: `intentguide <verb>`. Each verb lives in the module named after it (a
group of related verbs in one module: `data` = datagen + dataset-info, `reasoning` =
reasoning-data + train-reasoner + evaluate reasoner) and registers itself on the one typer
app when imported. Errors are one line naming the flag, exit 2; `common.FLAGS` maps library
field names to flags).

Registration is lazy and explicit: `VERBS` names the modules of every verb, `main` imports
only the modules of the verb on its command line (a `plan` loads neither the dataset nor
the training verbs; `--version` loads none), and `app` (the typer app with every verb, for
`--help`, tests and embedding) imports all of `MODULES`, in that order, the order of the
help's verb list. A module named here that is missing fails loudly at that import instead
of silently dropping its verbs; tests/cli/test_cli_lazy.py checks that the table and the
modules' registrations agree."""

from __future__ import annotations

import importlib
import sys
from collections.abc import Sequence
from typing import Any

MODULES: tuple[str, ...] = (
    "data", "describe", "dynamics", "e2e", "evaluate", "export", "generalisation", "intent",
    "metrics", "pipeline", "plot", "reasoning", "sample", "serve", "simulate", "solve",
    "verify", "waypoints")
"""Every verb module, in the order of the help's verb list."""

_EVALUATE = ("evaluate", "e2e", "generalisation", "reasoning", "waypoints")
VERBS: dict[str, tuple[str, ...]] = {
    "datagen": ("data",), "dataset-info": ("data",), "describe": ("describe",),
    "propagate": ("dynamics",), "evaluate": _EVALUATE, "export": ("export",),
    "intent": ("intent",), "metrics": ("metrics",), "plan": ("pipeline",),
    "plot": ("plot",), "reasoning-data": ("reasoning",), "train-reasoner": ("reasoning",),
    "sample": ("sample",), "serve": ("serve",), "simulate": ("simulate",),
    "solve": ("solve",), "verify": ("verify",), "train-waypointer": ("waypoints",),
}
"""Top-level verb -> the modules that register it (a group: with its sub-verbs)."""


def load_verbs(modules: Sequence[str] = MODULES) -> None:
    """Import (and so register) the given verb modules of this package."""
    for name in modules:
        importlib.import_module(f"{__name__}.{name}")


def modules_for(args: Sequence[str]) -> tuple[str, ...]:
    """The verb modules a command line needs: its verb's (the first argument that is not
    an option: the root takes only flags), none for `--version` alone, and every module
    otherwise (the help, an unknown verb: click lists or suggests the verbs)."""
    verb = next((a for a in args if not a.startswith("-")), None)
    if verb in VERBS:
        return VERBS[verb]
    if verb is None and "--version" in args and "--help" not in args:
        return ()
    return MODULES


BLAS_THREADS_ENV = "OPENBLAS_NUM_THREADS"
"""numpy's BLAS (OpenBLAS) threads: the command line sets 1 unless the environment says
otherwise, before numpy is loaded. Its matrices are small (the reasoner's 256-wide layers,
6-state transition matrices); its parallelism is the decision's solve threads, the figure
process and the worker pools, and a second BLAS thread spinning beside them cost a `plan`
0.25 s of wall and 1 s of CPU on the 2-core reference machine (docs/BENCHMARKS.md)."""


def main(argv: list[str] | None = None) -> None:
    """Console-script entry point (`common.main`) with only the verb's modules loaded
    (numpy's BLAS on one thread unless the environment sets it: `BLAS_THREADS_ENV`)."""
    import os

    if "numpy" not in sys.modules:  # read once, when OpenBLAS loads
        os.environ.setdefault(BLAS_THREADS_ENV, "1")
    from .common import main as run

    args = list(sys.argv[1:] if argv is None else argv)
    load_verbs(modules_for(args))
    run(args)


def __getattr__(name: str) -> Any:
    """`app`: the typer app with every verb registered (loads all of `MODULES`)."""
    if name == "app":
        from .common import app

        load_verbs()
        return app
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


__all__ = ["MODULES", "VERBS", "app", "load_verbs", "main", "modules_for"]
