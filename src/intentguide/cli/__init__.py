"""Command line: `intentguide <verb>`. Each verb lives in the module named after it (a
group of related verbs in one module: `data` = datagen + dataset-info, `reasoning` =
reasoning-data + train-reasoner + evaluate reasoner) and registers itself on the one typer
app when imported; the imports below are that registration, explicit, so a missing module
fails loudly instead of silently dropping its verbs. Errors are one line
naming the flag, exit 2; `common.FLAGS` maps library field names to flags)."""

from __future__ import annotations

from . import (  # noqa: F401  (importing a verb module registers its verbs)
    data,
    describe,
    dynamics,
    e2e,
    evaluate,
    export,
    generalisation,
    intent,
    metrics,
    pipeline,
    plot,
    reasoning,
    sample,
    serve,
    simulate,
    solve,
    verify,
    waypoints,
)
from .common import app, main

__all__ = ["app", "main"]
