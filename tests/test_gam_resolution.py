"""scripts/gam_resolution.py at a tiny scale: each (splines, bins) refit of a small sweep
is the fit `stoop analyze` makes at those settings, and its support check adds up."""

from __future__ import annotations

from pathlib import Path

import pytest

from stoop.analysis import Settings, analyze_path
from tests.conftest import load_script


def test_each_resolution_is_the_fit_analyze_makes(small_jinking: Path) -> None:
    results = small_jinking
    rows = load_script("gam_resolution").resolution_rows(results, [4, 5], [8])
    assert [(r["splines"], r["bins"]) for r in rows] == [(4, 8), (5, 8)]
    for r in rows:
        assert r["n_rows"] == 200
        (direct,) = analyze_path(results, None, Settings(bins=r["bins"],
                                                         n_splines=r["splines"])).scenarios
        assert r["optimum"]["N"] == direct.optimum.N
        assert r["optimum"]["p"] == direct.optimum.p
        s = r["support"]
        assert 0 <= s["catches"] <= s["rows"]
        if s["rows"]:
            assert s["rate"] == pytest.approx(s["catches"] / s["rows"])
        assert r["optimum"]["p_lo"] <= r["optimum"]["p"] <= r["optimum"]["p_hi"]
