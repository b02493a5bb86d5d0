"""The `evaluate` verb group: `intentguide evaluate <table> ...`, one sub-verb per paper
table. Sub-verbs register with `@evaluate_command("name")` (same error rule as `command`)."""

from __future__ import annotations

from collections.abc import Callable
from typing import Any, TypeVar

import typer

from .common import app, guarded

F = TypeVar("F", bound=Callable[..., Any])

evaluate_app = typer.Typer(no_args_is_help=True,
                           help="Reproduce the paper's evaluation tables (statistics over "
                                "independently sampled test cases).")
app.add_typer(evaluate_app, name="evaluate")


def evaluate_command(*args: Any, **kwargs: Any) -> Callable[[F], F]:
    """`@evaluate_command("name")` = evaluate_app.command with the one-line error rule."""

    def deco(fn: F) -> F:
        evaluate_app.command(*args, **kwargs)(guarded(fn))
        return fn

    return deco
