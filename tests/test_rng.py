"""stoop.rng: SplitMix64 streams keyed (seed, engagement, stream), MODEL §9.

Statistical tolerances: n = 200 000 uniforms; the mean of U[0,1) has sd 1/sqrt(12 n)
= 6.5e-4, so |mean - 1/2| < 0.004 is > 6 sd; a 20-bin chi-square has 19 dof (mean 19,
sd 6.2), 60 is > 6 sd; a correlation of independent streams has sd 1/sqrt(n) = 2.2e-3,
so |r| < 0.015 is > 6 sd. Seeded, so none of them flakes.
"""

from __future__ import annotations

import numpy as np
import pytest

from stoop import rng
from stoop._jit import njit

N = 200_000


@njit
def _draws(seed, index, stream, n):
    st = rng.stream_key(seed, index, stream)
    out = np.empty(n)
    for k in range(n):
        st, out[k] = rng.next_uniform(st)
    return out


def test_uniform_in_unit_interval_and_flat() -> None:
    u = _draws(1, 0, rng.STREAM_VISION, N)
    assert u.min() >= 0.0 and u.max() < 1.0
    assert abs(u.mean() - 0.5) < 0.004
    counts = np.bincount((u * 20).astype(int), minlength=20)
    chi2 = ((counts - N / 20) ** 2 / (N / 20)).sum()
    assert chi2 < 60.0


def test_53_random_bits() -> None:
    u = _draws(3, 5, 0, 1000)
    assert np.all(u * 2.0**53 == np.floor(u * 2.0**53))  # multiples of 2**-53
    assert len(np.unique(u)) == 1000


@pytest.mark.parametrize(
    "other", [(2, 0, 3), (1, 1, 3), (1, 0, 4)], ids=["seed", "index", "stream"]
)
def test_streams_of_other_keys_are_independent(other) -> None:
    a = _draws(1, 0, 3, N)
    b = _draws(*other, N)
    assert not np.array_equal(a[:10], b[:10])
    assert abs(np.corrcoef(a, b)[0, 1]) < 0.015


def test_successive_draws_uncorrelated() -> None:
    u = _draws(7, 11, rng.STREAM_PREY_FORCING, N)
    assert abs(np.corrcoef(u[:-1], u[1:])[0, 1]) < 0.015


def test_stream_is_a_pure_function_of_its_key() -> None:
    assert np.array_equal(_draws(9, 2**40, 2, 100), _draws(9, 2**40, 2, 100))
    # draw k does not depend on how many draws came before in another stream
    assert np.array_equal(_draws(9, 3, 1, 50)[:10], _draws(9, 3, 1, 10))


def test_stream_constants_distinct() -> None:
    streams = [v for k, v in vars(rng).items() if k.startswith("STREAM_")]
    # strategy, prey init, prey forcing, vision, control, sample phase (MODEL §9)
    assert len(streams) == len(set(streams)) == 6


def test_known_values_pin_the_generator() -> None:
    # SplitMix64 of 0 + γ is 0xE220A8397B1DCDAF (Steele, Lea & Flood 2014 reference)
    assert int(rng.mix64(np.uint64(0) + rng.GAMMA)) == 0xE220A8397B1DCDAF
