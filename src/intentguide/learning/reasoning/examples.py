"""Supervision for the reasoning model, derived from the intent-free rollouts.

For each rollout row (one scenario, M candidates) and each of E intent orderings (all 24
permutations of the four metrics by default, or a seeded subset), the annotator picks a
candidate and writes a reason; the example is the rendered prompt (system and user
messages) and answer. A scenario whose candidates all failed gives no example (counted as
dropped). Nothing is solved again, so this is cheap and, with the rule annotator,
deterministic: example (scenario i, ordering j) uses the stream
[seed, i, j, seeds.EXAMPLE_REASON].

The split is by scenario, so the held-out examples come from scenarios never seen in
training: the stream [seed, i, seeds.EXAMPLE_SPLIT] draws u, test if u < test_fraction,
validation if u < test_fraction + val_fraction, else train.

Layout: examples shard k (DIR/examples/shard-k.parquet) is derived from rollouts shard k
and records its content hash; a rerun keeps the shards whose source is unchanged, and a
different examples config (or different rollouts) derives everything again.
"""

from __future__ import annotations

import itertools
from collections.abc import Callable, Iterable
from pathlib import Path
from typing import Any, Final, Literal

import pyarrow as pa
from pydantic import BaseModel, ConfigDict, Field

from ... import seeds
from ...data.provenance import code_version, utc_now
from ...data.reasoning import candidates_of, scenario_from_row
from ...data.shards import TableSpec, prepare_out_dir, read_sharded, verified_shards
from ...data.store import read_manifest, remove_temporaries, shard_name, write_manifest, write_shard
from ...errors import InputError
from ...seeds import stream_rng
from ...vocab import METRICS
from .annotate import P_SECOND, RuleAnnotator, rule_choice
from .prompt import PROMPT_VERSION, SYSTEM_PROMPT, answer_text, scenario_user_message

EXAMPLES_SCHEMA: Final = "intentguide.reasoning-examples/1"
INTENT_ORDERS: tuple[tuple[str, ...], ...] = tuple(itertools.permutations(METRICS))
SPLITS = ("train", "val", "test")


class ExamplesConfig(BaseModel):
    """What the derived examples depend on (besides the rollouts' content hash)."""

    model_config = ConfigDict(extra="forbid", frozen=True, populate_by_name=True)

    schema_: Literal["intentguide.reasoning-examples/1"] = Field(EXAMPLES_SCHEMA,
                                                                 alias="schema")
    seed: int = Field(ge=0)
    intents_per_scenario: int = Field(len(INTENT_ORDERS), ge=1, le=len(INTENT_ORDERS))
    annotator: Literal["rule", "openai"] = "rule"
    openai_base_url: str | None = None
    openai_model: str | None = None
    p_second: float = Field(P_SECOND, ge=0.0, le=1.0)
    selection: Literal["strict", "tolerance"] = Field(
        "tolerance", description="label rule (annotate.py): strict for the grid "
        "candidate set, tolerance for the paper's M = 4")
    prompt: int = Field(PROMPT_VERSION, ge=1, le=PROMPT_VERSION, description="prompt "
                        "layout (prompt.py): 1 the paper's lines, 2 adds the chief's u0")
    val_fraction: float = Field(0.05, ge=0.0, lt=1.0)
    test_fraction: float = Field(0.10, ge=0.0, lt=1.0)
    rollouts_content_hash: str | None = None

    def to_json(self) -> dict[str, Any]:
        return self.model_dump(mode="json", by_alias=True)


_F, _I, _S = pa.float64(), pa.int64(), pa.string()
EXAMPLE_FIELDS: tuple[tuple[str, pa.DataType], ...] = (
    ("index", _I), ("scenario_index", _I), ("intent_index", _I), ("intent", pa.list_(_S)),
    ("split", _S), ("mission", _S), ("domain", _S), ("chief_mean_anomaly_deg", _F),
    ("x0_roe_m", pa.list_(_F)), ("r_koz_m", _F), ("beta", _F), ("dt_s", _F),
    ("choice", _I), ("rule_choice", _I), ("b_seq", pa.list_(_S)), ("tf_s", _F),
    ("reason", _S), ("annotator", _S), ("system", _S), ("user", _S), ("answer", _S),
)
EXAMPLES_SPEC = TableSpec(
    pa.schema([pa.field(n, t) for n, t in EXAMPLE_FIELDS + (("requests", _I),)],
              metadata={"schema": EXAMPLES_SCHEMA}),
    tuple(n for n, _ in EXAMPLE_FIELDS))


def split_of(seed: int, scenario_index: int, val_fraction: float, test_fraction: float
             ) -> str:
    u = stream_rng(seed, scenario_index, seeds.EXAMPLE_SPLIT).random()
    return "test" if u < test_fraction else ("val" if u < test_fraction + val_fraction
                                             else "train")


def intent_indices(seed: int, scenario_index: int, per_scenario: int) -> list[int]:
    if per_scenario >= len(INTENT_ORDERS):
        return list(range(len(INTENT_ORDERS)))
    pick = stream_rng(seed, scenario_index, seeds.EXAMPLE_INTENT_SUBSET).choice(
        len(INTENT_ORDERS), per_scenario, replace=False)
    return sorted(int(j) for j in pick)


def make_annotator(config: ExamplesConfig) -> Any:
    if config.annotator == "rule":
        return RuleAnnotator(config.p_second, config.selection)
    from .openai_annotator import OpenAIAnnotator

    if not config.openai_base_url or not config.openai_model:
        raise InputError("annotator", "openai needs `openai_base_url` and `openai_model`")
    return OpenAIAnnotator(config.openai_base_url, config.openai_model,
                           fallback=RuleAnnotator(config.p_second, config.selection))


def derive_row(row: dict[str, Any], config: ExamplesConfig, annotator: Any
               ) -> tuple[list[dict[str, Any]], int]:
    """(examples of one rollout row, number of orderings dropped: no converged candidate)."""
    cands = candidates_of(row)
    i = int(row["index"])
    split = split_of(config.seed, i, config.val_fraction, config.test_fraction)
    out, dropped = [], 0
    sc = scenario_from_row(row)
    for j in intent_indices(config.seed, i, config.intents_per_scenario):
        intent = list(INTENT_ORDERS[j])
        rng = stream_rng(config.seed, i, j, seeds.EXAMPLE_REASON)
        ann = annotator.annotate(cands, intent, rng)
        if ann.choice is None:
            dropped += 1
            continue
        c = cands[ann.choice]
        user = scenario_user_message(sc, intent, config.prompt)
        out.append({
            "index": i * len(INTENT_ORDERS) + j, "scenario_index": i, "intent_index": j,
            "intent": intent, "split": split, "mission": row["mission"],
            "domain": row["domain"], "chief_mean_anomaly_deg": row["chief_mean_anomaly_deg"],
            "x0_roe_m": list(row["x0_roe_m"]), "r_koz_m": row["r_koz_m"],
            "beta": row["beta"], "dt_s": row["dt_s"], "choice": ann.choice,
            "rule_choice": rule_choice(cands, intent, config.selection), "b_seq": c["b_seq"],
            "tf_s": c["tf_s"], "reason": ann.reason, "annotator": ann.source,
            "system": SYSTEM_PROMPT, "user": user,
            "answer": answer_text(ann.reason, c["tf_s"], c["b_seq"]),
            "requests": ann.requests})
    return out, dropped


def _summary(table: pa.Table, dropped: int) -> dict[str, Any]:
    split = table.column("split").to_pylist()
    src = table.column("annotator").to_pylist()
    agree = sum(a == b for a, b in zip(table.column("choice").to_pylist(),
                                       table.column("rule_choice").to_pylist(), strict=True))
    return {"examples": table.num_rows, "dropped_no_converged": dropped,
            **{f"split_{s}": split.count(s) for s in SPLITS},
            "annotator_rule": src.count("rule"), "annotator_openai": src.count("openai"),
            "openai_fallbacks": src.count("rule-fallback"), "agrees_with_rule": agree,
            "requests": int(sum(table.column("requests").to_pylist()))}


def derive_examples(rollouts_dir: str | Path, out_dir: str | Path, config: ExamplesConfig,
                    *, force: bool = False, annotator: Any = None,
                    progress: Callable[[int, int], None] | None = None) -> dict[str, Any]:
    """Derive (or finish) the examples of a complete rollouts directory; the manifest."""
    from ...data.reasoning import ROLLOUTS_SPEC

    rdir, out = Path(rollouts_dir), Path(out_dir)
    rman = read_manifest(rdir, "data_dir") if rdir.is_dir() else None
    if rman is None or not rman.get("complete"):
        raise InputError("data_dir", f"{str(rdir)!r} holds no complete rollouts")
    config = config.model_copy(update={"rollouts_content_hash": rman["content_hash"]})
    cfg = config.to_json()
    prev = read_manifest(out, "out_dir") if out.is_dir() else None
    # derived data: a different config (or new rollouts) means deriving again, not an error
    old = prepare_out_dir(out, cfg, force or (prev is not None and prev.get("config") != cfg))
    out.mkdir(parents=True, exist_ok=True)
    remove_temporaries(out)
    sources = sorted(rman["shards"], key=lambda e: e["shard"])
    ranges = [range(e["start"] * len(INTENT_ORDERS), e["stop"] * len(INTENT_ORDERS))
              for e in sources]
    found = verified_shards(out, EXAMPLES_SPEC, ranges, old, exact_indices=False)
    kept = {k: e for k, (e, _) in found.items()
            if e.get("source_sha256") == sources[k]["sha256"]}
    ann = annotator if annotator is not None else make_annotator(config)
    entries = dict(kept)
    created = (old or {}).get("created") or utc_now()

    def manifest() -> dict[str, Any]:
        order = sorted(entries)
        stats: dict[str, Any] = {}
        for k in order:
            for key, v in entries[k]["summary"].items():
                stats[key] = stats.get(key, 0) + v
        m = {"schema": EXAMPLES_SCHEMA, "config": cfg, "code_version": code_version(),
             "created": created, "updated": utc_now(),
             "complete": len(order) == len(sources), "shards_total": len(sources),
             "shards_done": len(order), "rollouts": str(rdir),
             "rollouts_config": rman["config"], "shards": [entries[k] for k in order],
             "stats": stats}
        write_manifest(out, m)
        return m

    manifest()
    for k, src in enumerate(sources):
        if progress:
            progress(k, len(sources))
        if k in entries:
            continue
        rows = ROLLOUTS_SPEC.read(rdir / src["file"]).to_pylist()
        examples, dropped = [], 0
        for row in rows:
            ex, d = derive_row(row, config, ann)
            examples += ex
            dropped += d
        table = EXAMPLES_SPEC.table(examples)
        write_shard(out / shard_name(k), table)
        entries[k] = {"shard": k, "file": shard_name(k), "rows": table.num_rows,
                      "sha256": EXAMPLES_SPEC.content_hash(table),
                      "source_sha256": src["sha256"], "summary": _summary(table, dropped)}
        manifest()
    if progress:
        progress(len(sources), len(sources))
    return manifest()



def examples_dir(data_dir: str | Path) -> Path:
    """DIR/examples of a reasoning-data directory, or DIR itself if it is one."""
    d = Path(data_dir)
    m = read_manifest(d, "data_dir") if d.is_dir() else None
    if m is not None and m.get("schema") == EXAMPLES_SCHEMA:
        return d
    return d / "examples"


def read_examples(data_dir: str | Path, splits: Iterable[str] | None = None
                  ) -> tuple[list[dict[str, Any]], dict[str, Any]]:
    """(example rows, optionally only of `splits`, in index order; examples manifest)."""
    table, m = read_sharded(examples_dir(data_dir), EXAMPLES_SPEC, "data_dir")
    if m.get("schema") != EXAMPLES_SCHEMA:
        raise InputError("data_dir", f"expected a {EXAMPLES_SCHEMA} directory, got "
                         f"{m.get('schema')!r}")
    rows = table.to_pylist()
    if splits is not None:
        keep = set(splits)
        rows = [r for r in rows if r["split"] in keep]
    return rows, m
