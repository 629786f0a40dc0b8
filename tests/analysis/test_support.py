"""An optimum must sit where the data carry it (issue 10, item 2): raw support around it,
no argmax beyond the rows' range of any axis, no Fig 5 band beyond the observed speeds."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pytest

import stoop.analysis.optima as om
from stoop.analysis.dataset import Cells, ScenarioData
from stoop.analysis.gam import single_threaded_blas
from stoop.analysis.support import covered_box, neighbourhood
from stoop.analysis.synthetic import DEFAULT_RANGES, Surface, synthetic_columns
from stoop.stats import wilson

RANGES = [DEFAULT_RANGES[a] for a in ("N", "altitude", "distance")]
FAST = om.Settings(bins=20, n_splines=6)


def _data(surface, n, seed, ranges=None) -> ScenarioData:
    c = synthetic_columns(n, seed, surface, ranges)
    X = np.column_stack([c["N"], c["altitude"], c["distance"]])
    return ScenarioData({"scenario": "t"}, X, c["catch"], c["falcon_speed_at_min"], RANGES,
                        "config")


def _analyze(data, settings=FAST):
    with single_threaded_blas():
        return om.analyze_scenario(data, settings)


def test_optimum_pushed_to_a_sparse_corner_is_flagged(cliff_fits):
    # The paper's linear N scale cannot see the cliff; its smooth rises into a corner at
    # N = 1 where the raw catch rate is far lower (the N* = 1.00 at a corner).
    r = cliff_fits["linear"]
    s = r.optimum.support
    assert not s.supported and s.hi < r.optimum.p
    assert s.rows >= 30 and s.catches == pytest.approx(s.rate * s.rows)
    assert any("is not carried by the data" in w for w in r.warnings)


def test_supported_optimum_is_not_flagged(cliff_fits):
    r = cliff_fits["log"]
    assert r.optimum.support.supported
    assert r.optimum.support.lo <= r.optimum.p <= r.optimum.support.hi
    assert not any("is not carried by the data" in w for w in r.warnings)
    assert not any("not carried by the raw catch rate" in w for w in r.warnings)


def test_neighbourhood_grows_until_it_holds_enough_rows():
    bins = 5
    m = np.zeros((bins,) * 3)
    k = np.zeros_like(m)
    m[2, 2, 2], k[2, 2, 2] = 10, 9  # the centre cell alone: 10 rows
    m[0, 0, 0], k[0, 0, 0] = 40, 4  # reached only at radius 2
    z = np.zeros(bins**3)
    cells = Cells([np.arange(bins)] * 3, k.ravel(), m.ravel(), z, z, 0.0, 50)
    box = [(0.0, 5.0)] * 3
    s = neighbourhood(cells, box, bins, np.array([2.5, 2.5, 2.5]), 0.9, min_rows=30)
    assert (s.radius, s.rows, s.catches) == (2, 50, 13)
    assert (s.rate, s.lo, s.hi) == pytest.approx(wilson(13, 50))
    assert not s.supported  # 0.9 is far above 13/50
    s1 = neighbourhood(cells, box, bins, np.array([2.5, 2.5, 2.5]), 0.9, min_rows=10)
    assert (s1.radius, s1.rows, s1.catches) == (1, 10, 9) and s1.supported


def test_covered_box_is_the_rows_range_within_the_sampling_box():
    U = np.array([[2.0, -5.0, 3.0], [4.0, 7.0, 3.0]])
    assert covered_box(U, [(0, 10), (-1, 5), (0, 9)]) == [(2.0, 4.0), (-1.0, 5.0), (0.0, 9.0)]


def test_no_argmax_beyond_the_sampled_range(monkeypatch):
    # Rows reach only N <= 5 of the box [1, 20], and P still rises at N = 5 (true peak at 8).
    data = _data(Surface(N0=8.0), 30_000, 1, {**DEFAULT_RANGES, "N": (1.0, 5.0)})
    top = data.X[:, 0].max()
    r = _analyze(data)
    n_star = r.optimum.N
    assert n_star <= top
    assert r.fig6["N"]["x"].max() <= top and r.grid["N"].max() <= top
    assert any("the rows cover N in" in w for w in r.warnings)
    # Control: searched over the whole box, the same fit extrapolates far beyond the rows.
    monkeypatch.setattr(om, "covered_box", lambda U, ranges: list(ranges))
    n_star = _analyze(data).optimum.N
    assert n_star > top + 5


@dataclass(frozen=True)
class _SteepSpeed(Surface):
    """Catches only near h0; intercept speed steep in altitude, so the speed model
    extrapolates far beyond the observed speeds away from them."""

    def intercept_speed(self, N, h):
        return 60.0 + 0.15 * (np.asarray(h) - self.h0)


def _bands(r) -> tuple[float, float]:
    f5 = r.fig5
    used = f5["speed"][~np.isnan(f5["best_N_by_speed"])]
    half = (f5["speed"][1] - f5["speed"][0]) / 2
    return float(used.min() - half), float(used.max() + half)


def test_fig5_never_reports_a_band_outside_the_observed_speeds(monkeypatch):
    data = _data(_SteepSpeed(sh=200.0, p_max=0.4), 30_000, 2)
    seen = data.speed[data.catch]
    r = _analyze(data)
    lo, hi = _bands(r)
    band = om.Settings().speed_band
    # every band overlaps [min, max] of the catches' speeds: edges within one band of them
    assert seen.min() - band < lo <= seen.min() and seen.max() <= hi < seen.max() + band
    assert r.fig5["observed_speed"] == pytest.approx((seen.min(), seen.max()))
    # Control: binned over every fitted speed, bands run far past the observed ones.
    fig5 = om._fig5
    monkeypatch.setattr(om, "_fig5", lambda P, V, axes, b, obs:
                        fig5(P, V, axes, b, (np.nanmin(V), np.nanmax(V))))
    lo_all, hi_all = _bands(_analyze(data))
    assert lo_all < seen.min() - 4 * band and hi_all > seen.max() + 4 * band


def test_an_optimum_with_too_few_rows_around_it_is_called_uncheckable():
    # The quick start's 500 rows leave the optimum's ±4 cells empty: neither supported
    # nor refuted by the raw rate, and the table and warnings must say so.
    bins = 9
    m = np.zeros((bins,) * 3)
    k = np.zeros_like(m)
    m[8, 8, 8], k[8, 8, 8] = 5, 5  # a far corner, outside the ±4 cells of the centre
    z = np.zeros(bins**3)
    cells = Cells([np.arange(bins)] * 3, k.ravel(), m.ravel(), z, z, 0.0, 5)
    box = [(0.0, 9.0)] * 3
    s = neighbourhood(cells, box, bins, np.array([0.5, 0.5, 0.5]), 0.95)
    assert s.rows == 0 and s.supported and not s.checkable
    assert s.text() == "no rows within ±4 cells"
    assert s.as_dict()["checkable"] is False
    s2 = neighbourhood(cells, box, bins, np.array([8.5, 8.5, 8.5]), 0.95)
    assert s2.rows == 5 and not s2.checkable


def test_sparse_fit_warns_that_the_optimum_cannot_be_checked():
    # 150 rows over 20³ cells: even a central ±4-cell cube (729 cells) expects ~14 rows
    r = _analyze(_data(Surface(), 150, 3))
    assert not r.optimum.support.checkable, r.optimum.support
    assert any("too few rows near the optimum" in w for w in r.warnings)


def test_supported_points_are_the_checkable_neighbourhoods():
    from stoop.analysis.support import supported_points

    rng = np.random.default_rng(4)
    bins = 10
    m = rng.poisson(0.08, bins**3).astype(float)
    k = np.minimum(m, rng.poisson(0.04, bins**3))
    z = np.zeros(bins**3)
    cells = Cells([np.arange(bins)] * 3, k, m, z, z, 0.0, int(m.sum()))
    box = [(0.0, 10.0)] * 3
    pts = rng.uniform(0.0, 10.0, (200, 3))
    got = supported_points(cells, box, bins, pts)
    want = np.array([neighbourhood(cells, box, bins, p, 0.5).checkable for p in pts])
    assert got.any() and not got.all()  # the fixture must exercise both answers
    np.testing.assert_array_equal(got, want)
