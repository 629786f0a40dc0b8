"""End to end on synthetic Bernoulli data with a known interior optimum (n = 2e5)."""

from __future__ import annotations

import numpy as np
import pytest

from stoop.analysis import analyze_path
from stoop.analysis.report import run_document
from stoop.analysis.synthetic import DEFAULT_RANGES, Surface, write_synthetic

SURFACE = Surface()


@pytest.fixture(scope="module")
def run(tmp_path_factory):
    root = tmp_path_factory.mktemp("synthetic")
    write_synthetic(root, 200_000, seed=3, surface=SURFACE)
    return analyze_path(root)


def test_optimum_within_5_percent_of_each_axis_range(run):
    # Acceptance bound of issue 6: 5 % of each axis range (measured here ≤ 1.5 %).
    (r,) = run.scenarios
    o = r.optimum
    for axis, fitted, true in zip(
        ("N", "altitude", "distance"),
        (o.N, o.altitude, o.distance),
        SURFACE.optimum,
        strict=True,
    ):
        lo, hi = DEFAULT_RANGES[axis]
        assert abs(fitted - true) <= 0.05 * (hi - lo), axis


def test_interval_covers_true_maximum(run):
    o = run.scenarios[0].optimum
    assert o.p_lo <= SURFACE.p_max <= o.p_hi
    assert o.p_lo < o.p < o.p_hi


def test_intercept_speed_matches_truth_at_the_optimum(run):
    # Synthetic speeds: known mean + N(0, 3²); 3 m/s is one noise s.d.
    o = run.scenarios[0].optimum
    assert o.intercept_speed == pytest.approx(SURFACE.intercept_speed(o.N, o.altitude), abs=3)
    assert o.near_speed_n > 10


def test_conditional_optima_and_curves_are_consistent(run):
    r = run.scenarios[0]
    f5 = r.fig5
    # Fig 5's global optimum is the Table 1 optimum seen through the speed model.
    assert f5["optimum"][0] == pytest.approx(r.optimum.N, abs=0.5)
    assert f5["optimum"][1] == pytest.approx(r.optimum.intercept_speed, abs=5.0)
    # Fig 6: the maximum of each curve is the global maximum up to grid resolution.
    for c in r.fig6.values():
        assert np.max(c["p"]) == pytest.approx(r.optimum.p, abs=0.01)
        assert np.all(c["p_lo"] <= c["p"]) and np.all(c["p"] <= c["p_hi"])
    # The baseline scenario shows its paper Table 1 row.
    assert r.table1["prey"] == "smooth" and r.table1["N"] == "5.6"


def test_json_document_has_the_contract_keys(run):
    doc = run_document(run)
    (s,) = doc["scenarios"]
    assert {"labels", "n_rows", "n_catch", "optimum"} <= set(s)
    assert {"N", "altitude", "distance", "p", "p_lo", "p_hi", "intercept_speed"} <= set(
        s["optimum"]
    )
    assert s["n_rows"] == 200_000 and s["labels"]["prey"] == "smooth"
    assert s["conditional_optima"]["best_N_by_speed"] and s["curves"]["N"]
