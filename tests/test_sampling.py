"""stoop.sampling: uniform strategies over the ranges; strategy i depends only on (seed, i)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from stoop.errors import ConfigError
from stoop.sampling import STRATEGY_DTYPE, Ranges, draw_strategies, strategies_from_arrays

R = Ranges(N=(1.0, 20.0), altitude=(-200.0, 1500.0), distance=(0.0, 800.0))


def test_within_ranges_and_spread_over_them() -> None:
    s = draw_strategies(R, seed=5, start=0, stop=20_000)
    assert s.dtype == STRATEGY_DTYPE and np.array_equal(s["index"], np.arange(20_000))
    for name, (lo, hi) in (("N", R.N), ("altitude", R.altitude), ("distance", R.distance),
                           ("azimuth", R.azimuth)):
        v = s[name]
        assert v.min() >= lo and v.max() < hi
        # uniform: mean within 6 sd (sd = (hi - lo) / sqrt(12 n)) of the centre
        assert abs(v.mean() - (lo + hi) / 2) < 6 * (hi - lo) / math.sqrt(12 * len(v))


def test_strategy_i_depends_only_on_seed_and_i() -> None:
    whole = draw_strategies(R, seed=7, start=0, stop=300)
    parts = np.concatenate([draw_strategies(R, 7, a, b) for a, b in ((0, 1), (1, 128), (128, 300))])
    assert whole.tobytes() == parts.tobytes()
    assert draw_strategies(R, 7, 250, 251).tobytes() == whole[250:251].tobytes()
    other = draw_strategies(R, 8, 0, 300)
    assert not np.any(other["N"] == whole["N"])


def test_ranges_scale_the_same_draws() -> None:
    a = draw_strategies(R, 3, 0, 50)
    b = draw_strategies(Ranges(N=(0.0, 1.0), altitude=(0.0, 1.0), distance=(0.0, 1.0),
                               azimuth=(0.0, 1.0)), 3, 0, 50)
    np.testing.assert_allclose(a["N"], 1.0 + 19.0 * b["N"], rtol=1e-12)
    np.testing.assert_allclose(a["distance"], 800.0 * b["distance"], rtol=1e-12)


def test_fixed_axis() -> None:
    s = draw_strategies(Ranges(altitude=(100.0, 100.0)), 1, 0, 10)
    assert np.all(s["altitude"] == 100.0)


@pytest.mark.parametrize(
    "kw, match",
    [
        (dict(N=(5.0, 1.0)), r"sampling\.N = \[5\.0, 1\.0\]: low must be <= high"),
        (dict(distance=(-1.0, 5.0)), r"sampling\.distance.*>= 0"),
        (dict(altitude=(0.0, math.inf)), r"sampling\.altitude.*finite"),
        (dict(N=(-1.0, 2.0)), r"sampling\.N.*>= 0"),
    ],
)
def test_bad_ranges_name_key_and_value(kw, match) -> None:
    with pytest.raises(ConfigError, match=match):
        Ranges(**kw)


def test_bad_seed_and_index_range() -> None:
    with pytest.raises(ConfigError, match="seed"):
        draw_strategies(R, -1, 0, 1)
    with pytest.raises(ConfigError, match="index range"):
        draw_strategies(R, 1, 5, 4)


def test_strategies_from_arrays_broadcasts() -> None:
    s = strategies_from_arrays([1.0, 2.0, 3.0], 100.0, 50.0, 0.5)
    assert list(s["index"]) == [0, 1, 2] and np.all(s["altitude"] == 100.0)
