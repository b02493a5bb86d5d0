"""run.json (intentguide.run/1): the record of one `plan` run, enough to reproduce it
(argv, scenario, intent, seed, the stages and overrides used, status, files written)."""

from __future__ import annotations

import hashlib
import platform
from collections.abc import Mapping, Sequence
from importlib import metadata
from pathlib import Path
from typing import Any

from ..gitinfo import code_version, git_describe, utc_now  # not ..data: no pyarrow
from ..schemas import Plan, Waypoints
from .run import PipelineResult

RUN_SCHEMA = "intentguide.run/1"
PACKAGES = ("numpy", "scipy", "clarabel", "cvxpy", "torch", "transformers", "pydantic")
"""Libraries whose versions run.json records (read from the installed metadata: nothing
is imported, torch included)."""
_HASH_CHUNK = 1 << 20


def package_versions(names: Sequence[str] = PACKAGES) -> dict[str, str | None]:
    """{name: installed version or None} from importlib.metadata."""
    out: dict[str, str | None] = {}
    for n in names:
        try:
            out[n] = metadata.version(n)
        except metadata.PackageNotFoundError:
            out[n] = None
    return out


def environment() -> dict[str, Any]:
    """The interpreter, the git state of the checkout ("unknown" outside git) and the
    library versions."""
    return {"python": platform.python_version(), "git": git_describe(),
            "packages": package_versions()}


def file_sha256(path: Path) -> str:
    """sha256 of a file's bytes, hex."""
    h = hashlib.sha256()
    with open(path, "rb") as fh:
        while chunk := fh.read(_HASH_CHUNK):
            h.update(chunk)
    return h.hexdigest()


def model_hashes(models: Mapping[str, Path | None]) -> dict[str, dict[str, Any] | None]:
    """{stage: {"path", "files": {name: sha256}}} of each model folder (or file) used;
    None for a stage without a model (heuristic, operator)."""
    out: dict[str, dict[str, Any] | None] = {}
    for stage, p in models.items():
        if p is None:
            out[stage] = None
            continue
        files = sorted(q for q in p.rglob("*") if q.is_file()) if p.is_dir() else [p]
        out[stage] = {"path": str(p), "files": {
            str(q.relative_to(p) if p.is_dir() else q.name): file_sha256(q) for q in files}}
    return out


def run_record(*, argv: Sequence[str], scenario: str, intent: Sequence[str], seed: int,
               reasoner: str, waypointer: str, plan_override: Plan | None,
               plan_from_behaviors: bool, plan_file: Path | None,
               waypoints_override: Waypoints | None, waypoints_file: Path | None,
               result: PipelineResult, files: Mapping[str, Path], search: int = 1,
               workers: int = 1, drift_orbits: float | None = None, mc: int | None = None,
               models: Mapping[str, Path | None] | None = None) -> dict[str, Any]:
    """The run.json dict; an overridden stage is named "operator". `decision` records the
    decision stage: the chosen candidate (operator-facing and under the paper's observation
    formula), the model's own sentence, how many answers were scored, and its timings;
    `out_of_distribution` the scenario features outside a used learned stage's training
    range (`learning.distribution`)."""
    overridden = plan_override is not None or waypoints_override is not None
    d = result.decision
    return {
        "schema": RUN_SCHEMA, "created": utc_now(), "code_version": code_version(),
        "argv": list(argv), "scenario": scenario, "intent": list(intent), "seed": seed,
        "search": 1 if overridden else search, "workers": workers,
        "drift_orbits": drift_orbits, "monte_carlo_draws": mc,
        "environment": environment(), "models": model_hashes(models or {}),
        "decision": {"chosen": d.chosen, "chosen_paper_observation": d.chosen_paper,
                     "rationale": d.rationale, "answers_scored": d.answers,
                     "timings_s": d.timings_s},
        "stages": {"reasoner": "operator" if plan_override is not None else reasoner,
                   "waypointer": "operator" if waypoints_override is not None else waypointer,
                   "solver": "scp"},
        "overrides": {"behaviors": (list(plan_override.b_seq)
                                    if plan_from_behaviors and plan_override else None),
                      "plan": str(plan_file) if plan_file is not None else None,
                      "waypoints": str(waypoints_file) if waypoints_file is not None else None},
        "status": result.status,
        "out_of_distribution": [o.to_dict() for o in result.ood],
        "verification_passed": (result.verification.passed
                                if result.verification is not None else None),
        "files": {k: p.name for k, p in files.items()}}
