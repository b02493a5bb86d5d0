"""benchmarks/validate_dynamics.py rewrites docs/VALIDATION.md and keeps its hand-written
tail (from the "## Passive safety" heading on): the tail is found by the whole heading
line, so a longer heading that starts with the same words is not taken for it."""

from __future__ import annotations

from pathlib import Path

from benchmarks.validate_dynamics import SAFETY_SECTION, kept_sections

VALIDATION = Path(__file__).resolve().parents[1] / "docs" / "VALIDATION.md"


def test_the_kept_tail_of_the_real_page():
    text = VALIDATION.read_text()
    tail = kept_sections(text)
    assert tail.startswith(SAFETY_SECTION + "\n")
    assert "## Truth integrator" in tail
    # the script's own sections come before it and are not kept twice
    assert "## Free drift" not in tail and "## With impulses" not in tail


def test_a_longer_heading_is_not_the_section():
    text = "# V\n\n## Passive safety for a day\n\nnew text\n"
    assert kept_sections(text) == ""
    both = text + "\n## Passive safety\n\nkept\n"
    assert kept_sections(both) == "## Passive safety\n\nkept"
