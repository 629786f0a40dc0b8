"""stoop.physics.vision (Eq 9-11): ε ⊥ r_d, |ε| ≤ ξ |r_d|, λ = r × v / |r|², the readings."""

from __future__ import annotations

import math

import numpy as np
import pytest

from stoop import rng
from stoop._jit import njit
from stoop.codes import (
    NOISE_DIRECTION_ONLY,
    NOISE_OWN_VELOCITY,
    NOISE_PER_SAMPLE,
    NOISE_RATE_BOUNDED,
)
from stoop.physics import vision


@njit  # the rng state stays a uint64 inside numba (from Python it round-trips as int)
def _sightings(r_d, xi, n=2000):
    st = rng.stream_key(1, 0, rng.STREAM_VISION)
    out = np.empty((n, 3))
    for k in range(n):
        rt, st = vision.noisy_line_of_sight(r_d, xi, st)
        out[k] = rt
    return out


@pytest.mark.parametrize("r_d", [(30.0, -4.0, 12.0), (0.0, 0.0, -500.0), (1e-3, 2e-3, 0.0)])
def test_error_perpendicular_and_bounded(r_d) -> None:
    xi = 0.02
    r = np.asarray(r_d)
    eps = _sightings(r_d, xi) - r  # = ε |r_d|
    nr = np.linalg.norm(r)
    assert np.all(np.abs(eps @ r) <= 1e-9 * nr * nr)  # ⊥ r_d (rounding only)
    mag = np.linalg.norm(eps, axis=1) / nr
    assert mag.max() <= xi * (1 + 1e-12)
    # |ε| ~ U(0, ξ): mean ξ/2 within 6 sd (sd = ξ / sqrt(12 n))
    assert abs(mag.mean() - xi / 2) < 6 * xi / math.sqrt(12 * len(mag))


def test_direction_uniform_about_the_line_of_sight() -> None:
    eps = _sightings((0.0, 0.0, 10.0), 0.05, 4000) - np.array([0.0, 0.0, 10.0])
    ang = np.arctan2(eps[:, 1], eps[:, 0])
    counts = np.histogram(ang, bins=8, range=(-math.pi, math.pi))[0]
    assert counts.min() > 0.8 * 500 and counts.max() < 1.2 * 500  # 8 bins of 500 ± ~22


def test_zero_error_and_zero_distance_still_consume_two_draws() -> None:
    st0 = np.uint64(rng.stream_key(1, 0, rng.STREAM_VISION))
    s, _ = rng.next_uniform(st0)
    s, _ = rng.next_uniform(np.uint64(s))  # numba hands uint64 back as a Python int
    for r_d, xi in (((1.0, 2.0, 3.0), 0.0), ((0.0, 0.0, 0.0), 0.1)):
        rt, st = vision.noisy_line_of_sight(r_d, xi, st0)
        assert rt == r_d and np.uint64(st) == np.uint64(s)


def test_line_of_sight_rate() -> None:
    lam = vision.line_of_sight_rate((10.0, 0.0, 0.0), (0.0, 5.0, 0.0))
    assert lam == pytest.approx((0.0, 0.0, 0.5))  # r × v / r² = 50 e_z / 100
    assert vision.line_of_sight_rate((0.0, 0.0, 0.0), (1.0, 0.0, 0.0)) == (0.0, 0.0, 0.0)


def test_error_bound_by_reading() -> None:
    assert vision.error_bound(0.007, 0.1, 0.05, NOISE_RATE_BOUNDED) == pytest.approx(0.014)
    for noise in (NOISE_PER_SAMPLE, NOISE_DIRECTION_ONLY, NOISE_OWN_VELOCITY):
        assert vision.error_bound(0.007, 0.1, 0.05, noise) == 0.007


def test_sampled_relative_velocity_readings() -> None:
    args = ((2.0, 0.0, 0.0), (1.0, 0.0, 0.0), (5.0, 0.0, 0.0), (3.0, 0.0, 0.0),
            (0.0, 4.0, 0.0), (0.0, 1.0, 0.0), 0.5)
    assert vision.sampled_relative_velocity(NOISE_PER_SAMPLE, *args) == (2.0, 0.0, 0.0)
    assert vision.sampled_relative_velocity(NOISE_DIRECTION_ONLY, *args) == (4.0, 0.0, 0.0)
    assert vision.sampled_relative_velocity(NOISE_OWN_VELOCITY, *args) == (0.0, 6.0, 0.0)
