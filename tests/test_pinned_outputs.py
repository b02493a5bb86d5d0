"""Pinned outputs: a small datagen run, reasoning rollouts (neural waypointer) and their
examples, a waypoint evaluation and an end-to-end evaluation give the content hashes and
numbers recorded in tests/fixtures/pinned_outputs.json, computed on the code before the
refactor of 880d6a3. A refactor that changes any number fails here.

Intended changes since: the decision stage made the neural reasoner's plan
reason the checked, measured reason and the registry's neural waypointer numpy; the e2e
per-case content hash changed with it, every e2e table number stayed the same (re-pinned);
the certifiable passive safety (tau = 0, process noise by drift time, the dense
check-and-tighten pass) moved fuel and rewards in the 8th-9th digit and every content hash,
statuses unchanged (re-pinned); the e2e table's strict and
tolerance readings ( the search / exhaustive rows, P's outcomes in the per-case file)
changed the e2e schema and content hash; every old cell is unchanged in the tolerance
reading (re-pinned, e2e entry only); the diverse proposal order of the decision stage
(every sequence covered, near-copies of a proposed t_f suppressed) changed the
neural+search row's choices only (re-pinned, e2e entry only); the reasoner retrained on
grid labels changed the neural rows' choices (re-pinned, e2e entry only); the
waypointer retrained on the paper's and the broad distribution changed the
neural waypointer's outputs: the rollouts (neural waypointer), waypoint-eval (neural
methods) and e2e entries were re-pinned; datagen (heuristic waypoints) and the examples
are unchanged; the reasoner retrained on 2,500 scenarios labelled through that waypointer
changed the neural rows' choices (re-pinned, e2e entry only); the neural waypointer's
inference moved to the numpy backend in float64 rounded to float32 for every caller (the
torch float32 forward gave other last bits on an AMD machine than on the Intel one the pins
were made on): rollout fuel moved in the 9th digit, the waypoint-eval rewards in the 9th,
the e2e table is unchanged; rollouts, waypoints_eval and the e2e content hash re-pinned;
datagen and the examples are unchanged. The domains scaled above r_koz = 40 m
change nothing here (every pinned case has r_koz <= 40 m). Prompt layout 2 (the examples'
user message states the chief's mean argument of latitude) changed the examples' shard
hashes; the reasoner retrained on it changed the neural rows' choices (re-pinned: examples
and e2e entries; datagen, rollouts and waypoints_eval unchanged); the reasoner retrained
by a fixed step count (6,841 steps, no time budget) changed the neural rows' choices
(re-pinned, e2e entry only).

Regenerate (only for an intended change of outputs, and say so in the commit):
`python tests/test_pinned_outputs.py > tests/fixtures/pinned_outputs.json`.
"""

from __future__ import annotations

import json
import math
import sys
import tempfile
from functools import partial
from pathlib import Path
from typing import Any

import pytest

FIXTURE = Path(__file__).parent / "fixtures" / "pinned_outputs.json"
DATAGEN = {"count": 4, "seed": 11, "shard_size": 2, "scp": {"max_iterations": 15}}
ROLLOUTS = {"scenarios": 2, "seed": 3, "shard_size": 1, "scp": {"max_iterations": 15}}
EXAMPLES_SEED = 5
WAYPOINTS = {"cases": 2, "seed": 777}
E2E = {"cases": 2, "seed": 8, "shard_size": 1}


def _round(v: Any) -> Any:
    """Floats to 12 significant digits, recursively (the values are deterministic; this only
    keeps the fixture readable)."""
    if isinstance(v, float):
        return v if not math.isfinite(v) else float(f"{v:.12g}")
    if isinstance(v, dict):
        return {k: _round(x) for k, x in v.items()}
    if isinstance(v, list | tuple):
        return [_round(x) for x in v]
    return v


def compute(tmp: Path) -> dict[str, Any]:
    from intentguide.data import DatagenConfig, generate_dataset, read_dataset
    from intentguide.data.reasoning import RolloutsConfig, generate_rollouts, read_rollouts
    from intentguide.eval.e2e import evaluate_e2e
    from intentguide.eval.waypoints import evaluate_waypoints
    from intentguide.learning.reasoning.examples import ExamplesConfig, derive_examples
    from intentguide.learning.waypoints import (
        load_neural_waypointer,
        shipped_model_dir,
        waypointer_sha256,
    )

    out: dict[str, Any] = {}
    rep = generate_dataset(tmp / "dg", DatagenConfig(**DATAGEN))
    t = read_dataset(tmp / "dg").to_pydict()
    out["datagen"] = {"content_hash": rep.manifest["content_hash"],
                      **{k: t[k] for k in ("status", "iterations", "reward", "fuel_mps")}}

    wdir = shipped_model_dir("waypointer-weighted")
    cfg = RolloutsConfig(**ROLLOUTS, waypointer="neural",
                         waypointer_sha256=waypointer_sha256(wdir))
    rr = generate_rollouts(tmp / "ro", cfg,
                           neural_waypointer=partial(load_neural_waypointer, str(wdir)))
    table, _ = read_rollouts(tmp / "ro")
    r = table.to_pydict()
    out["rollouts"] = {"content_hash": rr.manifest["content_hash"],
                       **{k: r[k] for k in ("cand_status", "cand_fuel_mps", "cand_tf_s")}}
    em = derive_examples(tmp / "ro", tmp / "ex", ExamplesConfig(seed=EXAMPLES_SEED))
    out["examples"] = {"shard_sha256": [e["sha256"] for e in em["shards"]],
                       "stats": em["stats"]}

    wr = evaluate_waypoints(out=tmp / "wp", **WAYPOINTS)
    out["waypoints_eval"] = {"methods": wr.summary}

    res = evaluate_e2e(out=tmp / "e2e", **E2E)
    out["e2e"] = {"content_hash": res["meta"]["content_hash"], "rows": res["rows"]}
    return _round(json.loads(json.dumps(out)))


@pytest.fixture(scope="module")
def computed(tmp_path_factory) -> dict[str, Any]:
    return compute(tmp_path_factory.mktemp("pinned"))


PINNED = json.loads(FIXTURE.read_text()) if FIXTURE.exists() else {}


@pytest.mark.parametrize("run", ["datagen", "rollouts", "examples", "waypoints_eval", "e2e"])
def test_outputs_match_the_pinned_values(computed, run):
    assert computed[run] == PINNED[run]


if __name__ == "__main__":
    with tempfile.TemporaryDirectory() as d:
        json.dump(compute(Path(d)), sys.stdout, indent=1, sort_keys=True)
        sys.stdout.write("\n")
