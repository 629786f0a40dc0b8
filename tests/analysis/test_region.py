"""The near-optimal region and interior optima next to a cliff (issue 21).

Synthetic surfaces with a known truth (`stoop.analysis.synthetic.ProfileSurface`), fitted
in memory as `stoop analyze` fits them (1e5 uniform strategies each).
"""

from __future__ import annotations

import json

import numpy as np
import pytest

from stoop.analysis import Settings
from stoop.analysis.dataset import AXES, ScenarioData, scenario_name
from stoop.analysis.gam import single_threaded_blas
from stoop.analysis.optima import MAX_P_WIDTH, analyze_scenario
from stoop.analysis.region import near_optimal, paper_box
from stoop.analysis.synthetic import (
    CLIFF_INTERIOR,
    DEFAULT_RANGES,
    RIDGE,
    synthetic_columns,
    write_synthetic,
)
from tests.analysis.test_cli import _cli

ROWS = 100_000
SPAN = {a: DEFAULT_RANGES[a][1] - DEFAULT_RANGES[a][0] for a in AXES}


def _fit(surface, seed: int):
    c = synthetic_columns(ROWS, seed, surface)
    X = np.column_stack([c["N"], c["altitude"], c["distance"]])
    data = ScenarioData({"scenario": "synthetic"}, X, c["catch"], c["falcon_speed_at_min"],
                        [DEFAULT_RANGES[a] for a in AXES], "config")
    with single_threaded_blas():
        return analyze_scenario(data, Settings())


@pytest.fixture(scope="module")
def cliff():
    return _fit(CLIFF_INTERIOR, seed=5)


@pytest.fixture(scope="module")
def ridge():
    return _fit(RIDGE, seed=6)


def _true_p(surface, r) -> np.ndarray:
    g = np.meshgrid(r.grid["N"], r.grid["altitude"], r.grid["distance"], indexing="ij")
    return surface.probability(*g)


def test_cliff_keeps_the_interior_optimum(cliff):
    # A cliff just above N = 1 and gentle interior optima in altitude (700 m) and distance
    # (300 m, asymmetric): the fit must not smooth either axis to a line, which would put
    # the optimum on an edge of the box.
    o, (N0, h0, d0) = cliff.optimum, CLIFF_INTERIOR.optimum
    assert abs(o.altitude - h0) <= 0.1 * SPAN["altitude"], o
    assert abs(o.distance - d0) <= 0.1 * SPAN["distance"], o
    assert abs(np.log(o.N / N0)) <= 0.1 * np.log(20.0), o
    assert CLIFF_INTERIOR.p_max - CLIFF_INTERIOR.probability(o.N, o.altitude, o.distance) <= 0.02


def test_cliff_region_holds_the_truth_and_is_connected(cliff):
    reg = cliff.optimum.region
    for axis, v in zip(AXES, CLIFF_INTERIOR.optimum, strict=True):
        lo, hi = reg.as_dict()[axis]
        assert lo <= v <= hi, (axis, lo, hi)
    assert reg.connected and reg.components == 1
    assert reg.threshold == pytest.approx(cliff.optimum.p_lo)


def test_ridge_region_covers_the_ridge_and_nothing_clearly_worse(ridge):
    # RIDGE: flat in altitude, peaks in log N (1.6) and distance (350 m). Every altitude
    # catches as well, so the region must span the altitude axis; strategies whose true P
    # is clearly lower (0.1 below the maximum) must lie outside it.
    reg = ridge.optimum.region
    lo, hi = reg.as_dict()["altitude"]
    assert lo <= DEFAULT_RANGES["altitude"][0] + 0.05 * SPAN["altitude"]
    assert hi >= DEFAULT_RANGES["altitude"][1] - 0.05 * SPAN["altitude"]
    assert "altitude" in reg.ridge_axes
    assert "N" not in reg.ridge_axes and "distance" not in reg.ridge_axes
    truth = _true_p(RIDGE, ridge)
    assert truth[reg.mask].min() >= RIDGE.p_max - 0.1
    clearly_worse = truth < RIDGE.p_max - 0.1
    assert clearly_worse.any() and not (reg.mask & clearly_worse).any()
    # ... and the ridge is named in a warning, not left to a single argmax
    assert any("a ridge" in w and "altitude" in w for w in ridge.warnings)


def test_resolution_is_judged_by_what_was_achieved(cliff):
    res = cliff.resolution
    assert res["p_interval_width"] == pytest.approx(cliff.optimum.p_hi - cliff.optimum.p_lo)
    assert res["p_interval_width"] < MAX_P_WIDTH and res["supported"] and res["resolved"]
    assert "min_rows" not in res


def test_region_definition_on_a_constructed_surface():
    # two bumps of equal height on a grid: two pieces, and per-axis bounds spanning both
    x = np.linspace(0.0, 1.0, 21)
    X, Y = np.meshgrid(x, x, indexing="ij")
    p = 0.9 * np.maximum(np.exp(-((X - 0.2) ** 2 + (Y - 0.5) ** 2) / 0.005),
                         np.exp(-((X - 0.8) ** 2 + (Y - 0.5) ** 2) / 0.005))
    reg = near_optimal(p, 0.8, [x, x * 100], ("a", "b"))
    assert not reg.connected and reg.components == 2
    assert reg.bounds[0][0] == pytest.approx(x[np.flatnonzero((p >= 0.8).any(1))[0]])
    assert reg.bounds[0][1] == pytest.approx(x[np.flatnonzero((p >= 0.8).any(1))[-1]])
    assert reg.bounds[1][0] >= 40 and reg.bounds[1][1] <= 60
    # a lower threshold joins them into one connected piece
    assert near_optimal(p, 1e-9, [x, x], ("a", "b")).connected
    # the mask is the definition itself: P >= threshold
    assert np.array_equal(reg.mask, p >= 0.8)
    # the bumps stop short of every edge; a surface rising along b reaches b's last point
    assert reg.reaches == ((False, False), (False, False))
    rising = near_optimal(np.broadcast_to(x[None, :], (21, 21)), 0.9, [x, x], ("a", "b"))
    assert rising.reaches == ((True, True), (False, True))
    assert rising.as_dict()["reaches"] == {"a": [True, True], "b": [False, True]}


def test_paper_box_parses_table1_ranges():
    assert paper_box({"N": "1–6", "altitude": "150–200", "distance": "70"}) == [
        (1.0, 6.0), (150.0, 200.0), (70.0, 70.0)]
    assert paper_box({"N": "2.8", "altitude": "1500", "distance": ">105"}) is None


def test_scenario_named_once():
    assert scenario_name({"scenario": "quick", "prey": "smooth"}) == "quick (prey=smooth)"
    assert scenario_name({"prey": "smooth", "tau": "0.05"}) == "prey=smooth, tau=0.05"
    assert scenario_name({}) == "(all rows)"


def test_region_in_json_and_table(tmp_path, monkeypatch, capsys):
    write_synthetic(tmp_path, 6000, seed=3, surface=RIDGE)
    code, out, err = _cli(monkeypatch, capsys, tmp_path, "--json",
                             "--bins", "12", "--splines", "5")
    assert code == 0, err
    (s,) = json.loads(out)["scenarios"]
    o, reg = s["optimum"], s["optimum"]["region"]
    for axis in AXES:
        lo, hi = reg[axis]
        assert lo <= o[axis] <= hi
    assert isinstance(reg["connected"], bool) and reg["threshold"] == pytest.approx(o["p_lo"])
    # the baseline-smooth labels: the paper's Table 1 row says where its strategy lies
    assert s["paper_table1"]["in_region"] in (True, False)
    assert all("region" in f for f in s["fig4_local_optima"])
    bands = [b for b in s["conditional_optima"]["best_N_by_speed"] if b["N"] is not None]
    assert bands and all(b["N_region"][0] <= b["N"] <= b["N_region"][1] for b in bands)
    code, out, err = _cli(monkeypatch, capsys, tmp_path, "--bins", "12", "--splines", "5")
    text = " ".join(out.split())
    assert "near-optimal region" in text and "the region" in text
    assert "λ = (" not in text  # the fit's footer is for --verbose
    code, out, err = _cli(monkeypatch, capsys, tmp_path, "--verbose", "--bins", "12",
                          "--splines", "5")
    assert "λ = (" in out
    assert "scenario=baseline-smooth" not in err and "scenario baseline-smooth (" in err


def test_paper_point_on_the_range_edge_is_judged_not_called_outside(tmp_path, monkeypatch,
                                                                    capsys):
    # Table 1 jinking: altitude 1500 m is the sampled range's upper end; 500 uniform rows
    # reach just below it, which once reported the point "outside the sampled box"
    labels = {"scenario": "baseline-jinking", "prey": "jinking", "tau": "0.05",
              "xi": "0.007", "chi": "0.0"}
    write_synthetic(tmp_path, 500, seed=3, labels=labels)
    alt_hi = DEFAULT_RANGES["altitude"][1]
    code, out, err = _cli(monkeypatch, capsys, tmp_path, "--json", "--bins", "6",
                          "--splines", "4")
    assert code == 0, err
    (s,) = json.loads(out)["scenarios"]
    t1 = s["paper_table1"]
    assert float(t1["altitude"]) == alt_hi
    assert "note" not in t1 and isinstance(t1["in_region"], bool) and t1["p_fit_max"] > 0
