"""Fixtures shared by the analysis tests: the cliff surface of issue 10, fitted both ways."""

from __future__ import annotations

import pytest

from stoop.analysis import Settings, analyze_path
from stoop.analysis.synthetic import CliffSurface, write_synthetic

CLIFF = CliffSurface()


@pytest.fixture(scope="session")
def cliff_fits(tmp_path_factory):
    """1e5 uniform strategies on `CliffSurface`, in the sweep's format, fitted on log and
    linear N (as the paper samples: only ~2.5 % of them fall in [1, 1.5))."""
    root = tmp_path_factory.mktemp("cliff")
    write_synthetic(root, 100_000, seed=1, surface=CLIFF)
    return {s: analyze_path(root, settings=Settings(N_scale=s)).scenarios[0]
            for s in ("log", "linear")}
