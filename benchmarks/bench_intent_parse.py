"""The intent parser on its gold set (docs/RESULTS.md, "Intent parser"): exact-file
match, slot precision / recall / F1, abstention precision / recall and the parse time per
text, on each part of the gold set (`intent.score.GOLD_PARTS`: heldout9, the clean held-out part by
another author, scored once; heldout8 to heldout2, by other authors, each scored once clean
and read and tuned on since; heldout, the first held-out part; dev to dev8, the
development parts), with the default
scenario's chief period and dt (the units of orbits and of observation times).

    python -m benchmarks.bench_intent_parse --record
    python -m benchmarks.bench_intent_parse --part dev --failures
"""

from __future__ import annotations

import argparse
from pathlib import Path

from benchmarks._record import machine, record, today
from intentguide.intent import parse_for
from intentguide.intent.resolve import scenario_units
from intentguide.intent.score import GOLD_PARTS, load_gold, score
from intentguide.schemas import default_scenario

GOLD = Path(__file__).resolve().parents[1] / "tests" / "fixtures" / "intent_gold"
RESULTS = Path(__file__).resolve().parents[1] / "docs" / "RESULTS.md"
PARTS = GOLD_PARTS


def run(part: str):  # type: ignore[no-untyped-def]
    sc = default_scenario()
    items = load_gold(GOLD / f"{part}.jsonl", scenario_units(sc)[0])
    return score(items, lambda text: parse_for(text, sc).intent)


def table(scores: dict[str, object]) -> str:
    rows = ["| part | texts | answerable / must abstain | exact file | slot P | slot R | "
            "slot F1 | abstain P | abstain R | median ms | p95 ms |",
            "|---|---|---|---|---|---|---|---|---|---|---|"]
    for part, s in scores.items():
        rows.append(f"| {part} | {s.items} | {s.answerable} / {s.must_abstain} | "  # type: ignore[attr-defined]
                    f"{100 * s.exact:.1f} % | {s.slot_precision:.3f} | {s.slot_recall:.3f} | "  # type: ignore[attr-defined]
                    f"{s.slot_f1:.3f} | {s.abstain_precision:.3f} | {s.abstain_recall:.3f} | "  # type: ignore[attr-defined]
                    f"{s.median_ms:.2f} | {s.p95_ms:.2f} |")  # type: ignore[attr-defined]
    return "\n".join(rows)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--part", choices=(*PARTS, "all"), default="all")
    ap.add_argument("--failures", action="store_true", help="print every miss")
    ap.add_argument("--record", action="store_true", help="write the table into RESULTS.md")
    args = ap.parse_args()
    parts = PARTS if args.part == "all" else (args.part,)
    scores = {p: run(p) for p in parts}
    text = table(scores)
    print(text)
    if args.failures:
        for p, s in scores.items():
            for f in s.failures:
                print(f"[{p}] {f}")
    if args.record:
        record("intent-parse", f"{text}\n\nMeasured {today()} on this shared 2-core machine "
               f"({machine()}) with `python -m benchmarks.bench_intent_parse --record`.",
               RESULTS)


if __name__ == "__main__":
    main()
