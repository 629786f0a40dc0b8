"""One rule for "on the edge": the analysis' warning and the report's notes agree."""

from __future__ import annotations

from types import SimpleNamespace

import pytest

from stoop.analysis.optima import EDGE, edge_side, edge_warnings
from stoop.reproduce.markdown import on_edge


def _fit(N: float, altitude: float, distance: float):
    ranges = [(1.0, 20.0), (-200.0, 1500.0), (0.0, 800.0)]
    return SimpleNamespace(optimum=SimpleNamespace(N=N, altitude=altitude, distance=distance),
                           fit={"ranges": ranges})


@pytest.mark.parametrize("frac", [0.0, 0.5 * EDGE, 0.99 * EDGE, 1.01 * EDGE, 0.02, 0.03, 0.2])
def test_report_and_analysis_flag_the_same_optima(frac: float) -> None:
    alt = 1500.0 - frac * 1700.0
    r = _fit(5.0, alt, 400.0)
    warned = any("altitude" in w for w in edge_warnings("s", [5.0, alt, 400.0], r.fit["ranges"]))
    assert on_edge(r, 1) == (edge_side(alt, -200.0, 1500.0) is not None) == warned
    assert on_edge(r, 1) == (frac <= EDGE)


def test_fixed_axis_has_no_edge() -> None:
    assert edge_side(5.0, 5.0, 5.0) is None
