"""stoop.analysis.regret: the reference optimum is `stoop analyze`'s, and the regret is
zero there and positive away from it (a synthetic surface with a known peak)."""

from __future__ import annotations

import numpy as np
import pytest

from stoop.analysis import Settings
from stoop.analysis.dataset import AXES, ScenarioData
from stoop.analysis.gam import single_threaded_blas
from stoop.analysis.optima import analyze_scenario, fit_surface
from stoop.analysis.regret import ReferenceFit, first_sustained, grid_optimum
from stoop.analysis.synthetic import DEFAULT_RANGES, RIDGE, synthetic_columns


@pytest.fixture(scope="module")
def data() -> ScenarioData:
    c = synthetic_columns(20_000, 3, RIDGE)
    X = np.column_stack([c["N"], c["altitude"], c["distance"]])
    return ScenarioData({"scenario": "synthetic"}, X, c["catch"], c["falcon_speed_at_min"],
                        [DEFAULT_RANGES[a] for a in AXES], "config")


def test_grid_optimum_is_the_optimum_stoop_analyze_reports(data) -> None:
    with single_threaded_blas():
        res = analyze_scenario(data, Settings())
        got = grid_optimum(fit_surface(data, Settings()))
    o = res.optimum
    assert got["optimum"] == pytest.approx([o.N, o.altitude, o.distance], rel=1e-9)
    assert got["p"] == pytest.approx(o.p, rel=1e-9)
    assert got["ci"] == pytest.approx([o.p_lo, o.p_hi], rel=1e-9)


def test_regret_is_zero_at_the_reference_optimum_and_positive_off_it(data) -> None:
    with single_threaded_blas():
        ref = ReferenceFit(fit_surface(data, Settings()))
    r0, se0 = ref.regret(ref.opt["optimum"])
    assert r0 == pytest.approx(0.0, abs=1e-12) and se0 == pytest.approx(0.0, abs=1e-9)
    # RIDGE peaks in N at 1.6 and in distance at 350 m: N = 10 and 800 m are far down it
    N, h, _ = ref.opt["optimum"]
    r, se = ref.regret([10.0, h, 800.0])
    assert r > 0.1 and r > 5 * se


def test_first_sustained_is_the_first_n_from_which_it_always_holds() -> None:
    assert first_sustained([1, 2, 3, 4], [False, True, False, True]) == 4
    assert first_sustained([1, 2, 3], [True, True, True]) == 1
    assert first_sustained([1, 2], [True, False]) is None
