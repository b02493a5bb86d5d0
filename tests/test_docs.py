"""The project's own documentation is true: the code blocks of docs/API.md run, the JSON
examples of docs/FORMATS.md are valid files that fit together, the tables of
docs/CONCEPTS.md match the code's domains and behaviours, and the links resolve."""

from __future__ import annotations

import json
import re
from pathlib import Path

import pytest

from intentguide.scenario.admissibility import check_waypoints
from intentguide.scenario.behaviors import BEHAVIOR_EDGES
from intentguide.scenario.domains import DOMAIN_BOXES
from intentguide.schemas import Plan, Scenario, Waypoints, default_scenario, dump, parse_model

DOCS = Path(__file__).resolve().parents[1] / "docs"
README = DOCS.parent / "README.md"


def _blocks(page: str, lang: str) -> list[str]:
    return re.findall(rf"```{lang}\n(.*?)```", (DOCS / page).read_text(), re.S)


@pytest.mark.parametrize("k", range(3))
def test_api_examples_run(k, tmp_path, capsys):
    blocks = _blocks("API.md", "python")
    assert len(blocks) == 3
    if k == 0:
        assert len(blocks[0].strip().splitlines()) == 5  # "plan a scenario in five lines"
    exec(compile(blocks[k], f"docs/API.md block {k}", "exec"), {"OUT": tmp_path})
    printed = capsys.readouterr().out.split()
    assert printed[0] == "converged"
    if k == 1:  # the plan job: converged and verified, its fuel printed
        assert printed[1] == "True" and float(printed[2]) > 0
    if k == 2:
        assert printed[1] == "True"  # the independent verification passed
        assert (tmp_path / "trajectory.png").read_bytes()[:4] == b"\x89PNG"
        traj = json.loads((tmp_path / "trajectory.json").read_text())
        assert traj["status"] == "converged"


def test_format_examples_are_valid_files():
    scen, plan, wps = (json.loads(b) for b in _blocks("FORMATS.md", "json")[:3])
    sc = parse_model(scen, Scenario, "scenario", strict=True)
    assert dump(sc) == dump(default_scenario())
    pl = parse_model(plan, Plan, "plan", strict=True)
    w = parse_model(wps, Waypoints, "waypoints", strict=True)
    check_waypoints(sc, pl, w)  # the three examples fit together


def test_concepts_tables_match_the_code():
    text = (DOCS / "CONCEPTS.md").read_text()
    for name, box in DOMAIN_BOXES.items():
        lo, hi = box.dlambda_m
        row = re.search(rf"^\| {name} \| (.*?) \| (.*?) \|", text, re.M)
        assert row, name
        assert row.group(1) == f"{lo:g} to {hi:g}"
        vlo, vhi = box.ei_m
        want = f"{vlo:g} to {vhi:g}" + (f", or {-vhi:g} to {-vlo:g}" if box.safe else "")
        assert row.group(2) == want, name
    for b, edges in BEHAVIOR_EDGES.items():
        if b == "station_keeping":
            continue
        row = re.search(rf"^\| `{b}` \| (.*?) \|$", text, re.M)
        assert row, b
        assert row.group(1) == ", ".join(f"{s} -> {d}" for s, d in edges), b


@pytest.mark.parametrize("page", ["CONCEPTS.md", "FORMATS.md", "API.md"])
def test_links_resolve(page):
    for target in re.findall(r"\]\(([^)#]+)(?:#[^)]*)?\)", (DOCS / page).read_text()):
        assert (DOCS / target).exists(), (page, target)


def test_no_citation_of_files_users_do_not_have():
    for p in [README, *(DOCS / page for page in ("CONCEPTS.md", "FORMATS.md", "API.md"))]:
        text = p.read_text()
        for name in ("interfaces.md", "dynamics.md", "learning.md", ".tex"):
            assert name not in text, (p.name, name)


def _slug(heading: str) -> str:
    """The anchor GitHub gives a markdown heading."""
    text = re.sub(r"[^\w\- ]", "", heading.strip().lower())
    return text.replace(" ", "-")


@pytest.mark.parametrize("page", ["RESULTS.md", "BENCHMARKS.md"])
def test_results_pages_open_with_a_table_of_headline_numbers(page):
    """The first section is one table of the current numbers; each row gives its command
    and links to a section of the same page."""
    text = (DOCS / page).read_text()
    anchors = {_slug(h) for h in re.findall(r"^#{2,4} (.+)$", text, re.M)}
    first = re.search(r"^## (.+)$", text, re.M)
    assert first and first.group(1) == "Headline numbers", page
    body = text[first.end():text.index("\n## ", first.end())]
    rows = [r for r in body.splitlines() if r.startswith("| ") and not r.startswith("| number")]
    assert len(rows) >= 5, page
    for row in rows:
        cells = [c.strip() for c in row.strip("|").split("|")]
        assert len(cells) == 4, row
        assert cells[2].startswith("`"), row  # the command
        link = re.fullmatch(r"\[[^\]]+\]\(#([^)]+)\)", cells[3])
        assert link, row
        assert link.group(1) in anchors, (page, link.group(1))


def test_slug_matches_githubs_anchors():
    assert _slug("Search K (`benchmarks/search_k.py`)") == "search-k-benchmarkssearch_kpy"
    assert _slug('End-to-end evaluation (paper Table "rages_e2e")') == \
        "end-to-end-evaluation-paper-table-rages_e2e"
