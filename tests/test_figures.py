"""The figures the docs state about results agree with fresh runs at their stated precision
(issue 19 item 2; uvms_fmu/app/figures.py, docs/figures.md).

``uvms docs --check --figures`` as a test: every claim of ``figures.CLAIMS`` (a number in a
sentence or table cell, found by the text around it), every generated figure block and the
table of docs/validation.md (written by ``uvms report``) are regenerated from fresh runs (the
five thesis scenarios at 60 s and 10 ms, both parameter sets, with their monolithic references;
the figures need the whole 60 s) and must agree within one unit of the last digit the doc
states (a bound: not above it). About 70 s of CPU on the project's 2-core machine (measured
2026-12-21, 113 s wall at a load average of 5, the session's FMU build included).

The rule itself is checked first on numbers worked by hand.
"""

from __future__ import annotations

import pytest

from uvms_fmu.app import figures


@pytest.mark.parametrize(
    "stated,unit",
    [("1.55e-5", 1e-7), ("0.0660", 1e-4), ("713.7", 0.1), ("2", 1.0), ("0.8e-8", 1e-9), ("-0.27", 0.01)],
)
def test_unit_of_the_last_digit(stated, unit):
    assert figures.unit(stated) == pytest.approx(unit, rel=1e-12)


def test_agreement_at_the_stated_precision():
    assert figures.agrees("1.55e-5", 1.5489e-5) and figures.agrees("1.55e-5", 1.5599e-5)
    assert not figures.agrees("1.55e-5", 1.5711e-5)  # 2.1 units off
    assert figures.agrees("2.5", 2.59) and not figures.agrees("2.5", 2.785)  # the stale yaw of issue 19
    assert figures.agrees("5e-7", 4.62e-7, "<=") and not figures.agrees("5e-7", 5.1e-7, "<=")
    assert figures.agrees("1.2e-17", 3e-16)  # both round-off (below figures.ROUND_OFF)
    assert not figures.agrees("1.2e-17", 1e-9)


def test_formatted_keeps_the_style_of_the_doc():
    assert figures.formatted(1.54899e-5, "1.55e-5") == "1.55e-5"
    assert figures.formatted(0.0659553, "0.066") == "0.066"
    assert figures.formatted(2.78523, "2.5") == "2.8"


def test_compare_texts_number_by_number():
    assert figures.compare_texts("| a | 0.081 | 713.7 |", "| a | 0.0809 | 713.69 |") == []
    assert figures.compare_texts("| a | 0.081 | 713.7 |", "| a | 0.081 | 717.2 |") == ["713.7 now 717.2"]
    assert figures.compare_texts("| a | 1 |", "| b | 1 |") != []


def test_every_claim_is_stated_in_its_page():
    """Cheap: each claim's text is found (a reworded sentence must move its claim along)."""
    for c in figures.CLAIMS:
        assert c.find((figures.REPO / c.page).read_text(encoding="utf-8")), (c.page, c.text)


def test_figures_agree_with_fresh_runs(uvms_fmus):
    problems = figures.check(figures.Runs(fmu_dir=uvms_fmus))
    assert problems == [], "\n".join(problems) + "\n(regenerate: uvms docs --figures; uvms report)"


def test_inventory_classes_on_a_page_worked_by_hand(tmp_path):
    """The classifier of docs/figures.md on a page whose figures are classed by hand: a
    reference, a date and a version are not results (patterns); a block under a not-results
    comment is not, only its named figure where it says ``only``; a section under a measured
    comment is dated; the rest is untied. Cheap (text analysis)."""
    page = tmp_path / "docs" / "x.md"
    page.parent.mkdir()
    page.write_text(
        "# X\n\n"
        "Eq. 8.1 gives 731 N m (2026-12-21, FMI 3.0).\n\n"
        "<!-- not results: the scenario's stop time and step -->\n"
        "It runs 60 s at 10 ms.\n\n"
        "<!-- not results: the stop time; only: 60 s -->\n"
        "Over 60 s the yaw drifts to 2.785 rad.\n\n"
        "## Measured\n\n"
        "<!-- measured: abc1234 2026-12-21, command: uvms run x.toml -->\n"
        "It took 3.2 s.\n\n"
        "## After\n\n"
        "Then 0.5 m.\n",
        encoding="utf-8",
    )
    got = [(fig, cls) for _, fig, cls in figures.classified("docs/x.md", tmp_path)]
    assert got == [
        ("731 N m", "untied"),
        ("60 s", "not a result"),
        ("10 ms", "not a result"),
        ("60 s", "not a result"),
        ("2.785 rad", "untied"),
        ("3.2 s", "dated"),
        ("0.5 m", "untied"),
    ]


def test_no_untied_result_figure():
    """Every result figure of the README and docs/ is generated, checked or dated, or declared
    not a result by the rule of docs/figures.md (issue 19 item 2): a new figure stated without
    its tie fails here, naming page, line and figure. Text analysis, under a second."""
    left = figures.untied()
    assert left == [], "untied result figures (docs/figures.md says how to tie one):\n" + "\n".join(left)
