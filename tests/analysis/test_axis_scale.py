"""axes.N.scale: a cliff at N = 1.15 and a peak at 1.4 are found on a log N scale, not on
the paper's linear one (issue 10, item 1)."""

from __future__ import annotations

import numpy as np
import pytest

from stoop.analysis import Settings
from stoop.analysis.dataset import ScenarioData
from stoop.analysis.optima import analyze_scenario
from stoop.errors import ConfigError, DataError
from tests.analysis.conftest import CLIFF


def test_log_scale_finds_the_peak_above_the_cliff(cliff_fits):
    o = cliff_fits["log"].optimum
    assert abs(o.N - CLIFF.N0) <= 0.1, o.N
    assert CLIFF.N_cliff < o.N


def test_linear_scale_misses_it(cliff_fits):
    # 40 uniform bins over [1, 20] hold the cliff and the peak in one bin: the paper's
    # scale cannot tell them apart and the maximum lands elsewhere (here the N = 1 edge).
    assert abs(cliff_fits["linear"].optimum.N - CLIFF.N0) > 0.1


def test_reported_in_N_itself(cliff_fits):
    r = cliff_fits["log"]
    assert r.fit["N_scale"] == "log"
    # the grid spans the N the rows reach (1e5 uniform rows: within 1e-3 of [1, 20])
    assert 1.0 <= r.grid["N"][0] < 1.001 and 19.999 < r.grid["N"][-1] <= 20.0
    # log grid: equal ratios between neighbours, so N is resolved most finely at low N
    ratio = r.grid["N"][1:] / r.grid["N"][:-1]
    np.testing.assert_allclose(ratio, ratio[0], rtol=1e-9)
    cN = r.fig6["N"]
    np.testing.assert_allclose(cN["x"], r.grid["N"])
    np.testing.assert_allclose(cN["at"][:, 0], r.grid["N"])
    assert np.all(r.fig5["N"] == r.grid["N"])
    assert [f["N"] for f in r.fig4] == list(Settings().fig4_N)


def test_bad_scale_names_the_option():
    with pytest.raises(ConfigError, match=r"axes\.N\.scale = 'logit': one of log, linear"):
        Settings(N_scale="logit")


def test_log_scale_needs_positive_N():
    rng = np.random.default_rng(0)
    X = np.column_stack([rng.uniform(0, 5, 500), rng.uniform(0, 1, 500), rng.uniform(0, 1, 500)])
    data = ScenarioData({"scenario": "z"}, X, rng.random(500) < 0.5, None,
                        [(0.0, 5.0), (0.0, 1.0), (0.0, 1.0)], "config")
    with pytest.raises(DataError, match=r"axes\.N\.scale = 'log' needs N > 0.*--N-scale linear"):
        analyze_scenario(data, Settings())
    assert analyze_scenario(data, Settings(N_scale="linear", bins=10, n_splines=5)).n_rows == 500
