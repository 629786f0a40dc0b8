"""scripts/gam_resolution.py at a tiny scale: each (splines, bins) refit of a small sweep
is the fit `stoop analyze` makes at those settings, and its support check adds up."""

from __future__ import annotations

import importlib.util
from pathlib import Path

import pytest

from stoop.analysis import Settings, analyze_path
from stoop.config import load_scenario
from stoop.sweep import Sweep

ROOT = Path(__file__).resolve().parent.parent
OV = {"integration.t_max": 2.0, "integration.dt": 1e-3, "sampling.distance": [0.0, 60.0],
      "sampling.altitude": [0.0, 60.0]}


def _script():
    spec = importlib.util.spec_from_file_location(
        "gam_resolution", ROOT / "scripts" / "gam_resolution.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


@pytest.fixture(scope="module")
def results(tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("res")
    sc = load_scenario(ROOT / "configs" / "baseline-jinking.toml",
                       {"n": 200, "chunk": 100, "out": str(out), **OV})
    for _ in Sweep(sc, threads=1).run():
        pass
    return out


def test_each_resolution_is_the_fit_analyze_makes(results: Path) -> None:
    rows = _script().resolution_rows(results, [4, 5], [8])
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
