"""Verb `intent`: what the parser understood of an operator's words (docs/CONCEPTS.md,
"Intent in words"): "understood as:" slot by slot, or with --json the
`intentguide.intent/1` object on stdout. An abstention is one line on stderr naming what
could not be placed or what is out of scope, exit 2, nothing on stdout."""

from __future__ import annotations

import json

import typer

from .common import command


@command("intent")
def intent_cmd(
    text: str = typer.Argument(..., help="the intent in words, e.g. \"safety first, then "
                               "fuel; at most 3 cm/s; done within 12 hours\""),
    as_json: bool = typer.Option(False, "--json", help="print the intent file's JSON object "
                                 "instead of the slots"),
    scenario: str = typer.Option("default", "--scenario", help="scenario JSON file, or "
                                 "'default': its chief period converts orbits, its dt_s "
                                 "observation times"),
) -> None:
    """Parse an intent in words, offline and deterministically, into the intent file
    (intentguide.intent/1); abstain (exit 2) instead of guessing."""
    from ..intent import parse_for
    from ..scenario.inputs import load_scenario

    parsed = parse_for(text, load_scenario(scenario))
    if as_json:
        print(json.dumps(parsed.intent.to_json()))
        return
    print("understood as:")
    for line in parsed.understood:
        print(f"  {line}")
