"""stoop.paper: one rule for "difference from the paper" (nearest end of the range)."""

from __future__ import annotations

import math

import pytest

from stoop.paper import difference_text, paper_difference, paper_range, relative_difference


def test_paper_range() -> None:
    assert paper_range("1–6") == (1.0, 6.0) and paper_range("28.4-29") == (28.4, 29.0)
    assert paper_range("5.6") == (5.6, 5.6) and paper_range(">105") == (105.0, math.inf)
    assert paper_range("—") is None


@pytest.mark.parametrize(
    "v, lo, hi, d, rel",
    [(3.0, 1.0, 6.0, 0.0, 0.0), (7.0, 1.0, 6.0, 1.0, 1 / 6), (0.5, 1.0, 6.0, -0.5, -0.5),
     (26.34, 28.4, 29.0, 26.34 - 28.4, (26.34 - 28.4) / 28.4), (200.0, 105.0, math.inf, 0, 0)],
)
def test_difference_is_from_the_nearest_end(v, lo, hi, d, rel) -> None:
    assert paper_difference(v, lo, hi) == pytest.approx(d)
    assert relative_difference(v, lo, hi) == pytest.approx(rel)


def test_difference_text() -> None:
    assert difference_text(3.0, 1.0, 6.0) == "inside"
    assert difference_text(7.0, 5.6, 5.6) == "+1.4"
    assert difference_text(26.34, 28.4, 29.0, relative=True) == "-7.3 %"  # not the midpoint's -8.2
    assert difference_text(None, 1.0, 2.0) == "—" and difference_text(math.nan, 1, 2) == "—"


def test_envelope_command_and_report_use_the_rule() -> None:
    from typer.testing import CliRunner

    from stoop.cli import app

    r = CliRunner().invoke(app, ["envelope", "--species", "falcon"], env={"COLUMNS": "200"})
    assert r.exit_code == 0, r.output
    assert "-7.3 %" in r.output  # level top speed 26.34 vs 28.4–29, as in REPORT.md
