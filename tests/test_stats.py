"""Interval estimates (stoop.stats) against published values."""

from __future__ import annotations

import math

import numpy as np
import pytest

from stoop.stats import paired_difference, wilson


def test_wilson_matches_the_textbook_interval() -> None:
    """5/10: Wilson 95 % [0.2366, 0.7634]; 0/10: [0, 0.2775] (Newcombe 1998, Table I)."""
    p, lo, hi = wilson(5, 10)
    assert (p, round(lo, 4), round(hi, 4)) == (0.5, 0.2366, 0.7634)
    assert wilson(0, 10)[1] == 0.0 and round(wilson(0, 10)[2], 4) == 0.2775
    assert all(math.isnan(x) for x in wilson(0, 0))


def test_paired_difference_is_antisymmetric_and_zero_for_identical_samples() -> None:
    rng = np.random.default_rng(4)
    a, b = rng.random(500) < 0.3, rng.random(500) < 0.4
    d, lo, hi = paired_difference(a, b)
    d2, lo2, hi2 = paired_difference(b, a)
    assert d == pytest.approx(-d2) and lo == pytest.approx(-hi2) and hi == pytest.approx(-lo2)
    assert lo < d < hi
    assert paired_difference(a, a) == (0.0, 0.0, 0.0)
