"""Interval estimates of catch rates, shared by the convergence study, the reports and the
validation scripts (one definition each)."""

from __future__ import annotations

import math

import numpy as np

Z95 = 1.959964


def wilson(k: int, n: int, z: float = Z95) -> tuple[float, float, float]:
    """Fraction k/n with its Wilson score interval (NaN for n = 0)."""
    if n == 0:
        return math.nan, math.nan, math.nan
    p = k / n
    c = (p + z * z / (2 * n)) / (1 + z * z / n)
    h = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / (1 + z * z / n)
    return p, max(0.0, c - h), min(1.0, c + h)


def paired_difference(a: np.ndarray, b: np.ndarray, z: float = Z95) -> tuple[float, float, float]:
    """p_a - p_b of paired Bernoulli outcomes with its Wald interval (McNemar's variance).

    With n10 = #(a and not b), n01 = #(b and not a): Δ = (n10 - n01)/n and
    Var Δ = (n10 + n01 - (n10 - n01)²/n)/n² (Agresti, Categorical Data Analysis §10.1).
    """
    n = a.size
    n10 = int(np.sum(a & ~b))
    n01 = int(np.sum(~a & b))
    d = (n10 - n01) / n
    se = math.sqrt(max(0.0, n10 + n01 - (n10 - n01) ** 2 / n)) / n
    return d, d - z * se, d + z * se
