"""The optimum on the edge of a sampled range is flagged, an interior one is not."""

from __future__ import annotations

import numpy as np

from stoop.analysis.optima import edge_warnings

RANGES = [(1.0, 20.0), (-200.0, 1500.0), (0.0, 800.0)]


def test_interior_optimum_gives_no_warning() -> None:
    assert edge_warnings("s", np.array([2.8, 1000.0, 641.0]), RANGES) == []


def test_optimum_on_edges_is_named_per_axis() -> None:
    w = edge_warnings("s", np.array([1.0, 1269.0, 0.0]), RANGES)
    assert len(w) == 2
    assert "N = 1 is on the lower edge of the sampled range [1, 20]" in w[0]
    assert "distance = 0 is on the lower edge" in w[1]
    w = edge_warnings("s", np.array([5.0, 1499.0, 400.0]), RANGES)
    assert len(w) == 1 and "altitude = 1499 is on the upper edge" in w[0]


def test_degenerate_axis_is_not_an_edge() -> None:
    """A fixed axis (e.g. the 112 m/s horizontal attack's altitude) is never 'on its edge'."""
    assert edge_warnings("s", np.array([3.0, 0.0, 300.0]), [(1, 20), (0, 0), (0, 800)]) == []
