"""The report's verdict rules (stoop.reproduce.verdict, stoop.reproduce.paired): each rule
gives each of its answers on inputs built to need it, so no rule is vacuous."""

from __future__ import annotations

import pytest

from stoop.reproduce import paired
from stoop.reproduce import verdict as vd

R, M, C = vd.REPRODUCES, vd.MISSES, vd.CANNOT_TELL


@pytest.mark.parametrize(("paper", "extent", "span", "resolved", "want"), [
    ((2.8, 2.8), (2.5, 3.1), 0.1, True, R),     # inside a narrow region
    ((2.8, 2.8), (1.4, 1.8), 0.1, True, M),     # outside the region
    ((2.8, 2.8), (1.4, 1.8), 0.9, True, M),     # outside even a ridge: still a miss
    ((1500, 1500), (250, 1500), 0.75, True, C),  # inside a ridge
    ((2.8, 2.8), (2.5, 3.1), 0.1, False, C),    # the fit is not resolved
    ((1.0, 6.0), (5.5, 7.0), 0.2, True, R),     # a paper range overlapping the region
])
def test_location(paper, extent, span, resolved, want) -> None:
    assert vd.location(paper, extent, span, resolved) == want


@pytest.mark.parametrize(("paper", "ours", "supported", "want"), [
    ((0.64, 0.64), (0.60, 0.68), True, R),
    ((0.64, 0.64), (0.80, 0.88), True, M),
    ((0.64, 0.64), (0.40, 0.90), True, C),      # too wide to tell
    ((0.64, 0.64), (0.60, 0.68), False, C),     # the raw rate excludes the fit
    ((0.95, 1.0), (0.97, 1.0), True, R),        # "≈ 100 %"
])
def test_probability(paper, ours, supported, want) -> None:
    assert vd.probability(paper, ours, supported) == want


def test_a_collapsed_interval_that_no_rows_can_check_cannot_tell() -> None:
    """A fit saturated at 1 over few rows: its interval collapses to [1, 1], which reads as
    precise; with too few raw rows around the point to check it, the rule cannot tell."""
    assert vd.probability((0.95, 1.0), (1.0, 1.0), True, checkable=True) == R
    assert vd.probability((0.95, 1.0), (1.0, 1.0), True, checkable=False) == C
    assert vd.probability((0.64, 0.64), (0.80, 0.88), True, checkable=False) == C


def test_raw_checks_reads_a_recorded_support_check() -> None:
    assert vd.raw_checks({"supported": False, "checkable": True}) == (False, True)
    assert vd.raw_checks({"supported": True, "checkable": False}) == (True, False)
    assert vd.raw_checks(None) == (True, True)  # no check recorded


def test_the_tiny_tau_claim_reads_the_curve_points_check() -> None:
    """fig6.tiny_tau passes the curve point's raw-rate check to the p rule (the τ = 0.1 ms
    claim read 'reproduces' on 1000 rows, from a fit at 100.0 % [100.0, 100.0])."""
    from types import SimpleNamespace

    import numpy as np

    from stoop.reproduce import fig6

    def res(checkable: bool) -> dict:
        curve = {"x": np.array([100.0, 150.0, 900.0]), "p": np.array([1.0, 0.99, 0.5]),
                 "p_lo": np.array([1.0, 0.97, 0.4]), "p_hi": np.array([1.0, 1.0, 0.6]),
                 "supported": np.array([True, True, True]),
                 "checkable": np.array([checkable, True, True])}
        return {"s": SimpleNamespace(fig6={"altitude": curve})}

    ok, uncheckable = fig6.tiny_tau(res(True), "s"), fig6.tiny_tau(res(False), "s")
    assert ok["altitude"] == 100.0 and ok["verdict"] == R
    assert uncheckable["checkable"] is False and uncheckable["verdict"] == C


def test_point() -> None:
    assert vd.point(True, [], True) == R
    assert vd.point(False, [], True) == M
    assert vd.point(True, ["altitude"], True) == C
    assert vd.point(True, [], False) == C
    assert vd.point(None, [], True) == C


def test_trend() -> None:
    down = [0.9, 0.7, 0.4]
    assert vd.trend(down, [(0.85, 0.95), (0.6, 0.8), (0.3, 0.5)], "down") == R
    # monotone point estimates whose ends overlap: not enough
    assert vd.trend(down, [(0.5, 0.95), (0.5, 0.8), (0.3, 0.6)], "down") == C
    # a later interval wholly above an earlier one: the other way
    assert vd.trend([0.4, 0.9], [(0.3, 0.5), (0.85, 0.95)], "down") == M
    assert vd.trend([0.4, 0.9], [(0.3, 0.5), (0.85, 0.95)], "up") == R
    assert vd.trend([0.4], [(0.3, 0.5)], "down") == C


def test_flat_high_similar_direction() -> None:
    assert vd.flat([(1.4, 1.8), (1.5, 2.0), (1.6, 1.9)], [0.1, 0.1, 0.1]) == R
    assert vd.flat([(1.4, 1.8), (2.0, 2.5)], [0.1, 0.1]) == M
    assert vd.flat([(1.4, 1.8), (1.5, 2.0)], [0.1, 0.7]) == C
    assert vd.high([(900, 1500), (1000, 1500)], 650) == R
    assert vd.high([(900, 1500), (-200, 300)], 650) == M
    assert vd.high([(900, 1500), (300, 1500)], 650) == C
    a, b = [(1.4, 1.8), (200, 400), (0, 100)], [(1.6, 2.0), (300, 600), (0, 50)]
    assert vd.similar(a, b, (0.8, 0.9), (0.85, 0.95), False) == R
    assert vd.similar(a, b, (0.8, 0.9), (0.85, 0.95), True) == C
    assert vd.similar(a, [(2.5, 3.0), (300, 600), (0, 50)], (0.8, 0.9), (0.85, 0.95),
                      False) == M
    assert vd.similar(a, b, (0.5, 0.6), (0.85, 0.95), False) == M
    assert vd.direction((0.40, 0.50), (0.60, 0.70), "lower") == R
    assert vd.direction((0.65, 0.75), (0.50, 0.60), "lower") == M
    assert vd.direction((0.55, 0.65), (0.60, 0.70), "lower") == C
    assert vd.direction(None, (0.60, 0.70), "lower") == C


def test_paired_agreement() -> None:
    assert paired.agreement(0.002, -0.005, 0.009) == paired.AGREES
    assert paired.agreement(0.02, 0.012, 0.028) == paired.DIFFERS
    assert paired.agreement(0.015, -0.002, 0.032) == paired.CANNOT_TELL


def test_every_rule_is_written_down() -> None:
    for kind in ("location", "speed", "p", "point", "trend", "flat", "high", "similar",
                 "direction"):
        assert len(vd.RULES[kind]) > 40


def _jinking_entry(alt_extent, alt_reaches) -> dict:
    """A fitted jinking entry as report.json holds it: the continuous-delay baseline at
    10⁶, whose near-optimal region runs along altitude up to the outermost row."""
    return {
        "optimum": {"N": 2.37, "altitude": 1466.6, "distance": 0.0009, "p": 0.896,
                    "p_lo": 0.874, "p_hi": 0.914, "intercept_speed": 109.5,
                    "intercept_speed_lo": 108.9, "intercept_speed_hi": 110.1},
        "region": {"N": [2.01, 2.85], "altitude": list(alt_extent), "distance": [0.0009, 800.0],
                   "reaches": {"N": [False, False], "altitude": list(alt_reaches),
                               "distance": [True, True]},
                   "spans": {"N": 0.117, "altitude": 0.517, "distance": 1.0},
                   "ridge_axes": ["altitude", "distance"]},
        "resolution": {"resolved": True}, "support": {"supported": True},
        "fit": {"ranges": [[1.0, 20.0], [-200.0, 1500.0], [0.0, 800.0]]},
    }


def test_a_region_reaching_the_outermost_row_reaches_the_range_edge() -> None:
    """The paper's altitude* 1500 m is the sampled range's top; no uniform row lands on it
    (1499.9996 m at 10⁶). A region that reaches the grid's last point cannot exclude it."""
    from stoop.reproduce.table1 import comparisons, searched_extent

    assert searched_extent([621.7, 1499.9996], [False, True], [-200.0, 1500.0]) == (621.7, 1500.0)
    assert searched_extent([0.0009, 453.3], [True, False], [0.0, 800.0]) == (0.0, 453.3)
    assert searched_extent([621.7, 1499.9996], None, [-200.0, 1500.0]) == (621.7, 1499.9996)

    def altitude_verdict(reaches) -> str:
        rows = comparisons(_jinking_entry((621.7, 1499.9996), reaches), "jinking")
        return next(c for c in rows if c["key"] == "altitude")["verdict"]

    assert altitude_verdict((False, True)) == C  # inside a ridge (span 0.517)
    assert altitude_verdict((False, False)) == M  # a region that stops short of the top
