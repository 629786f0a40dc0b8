"""Attack strategies drawn uniformly over the sampling ranges (MODEL §8).

Strategy i depends only on (seed, i): draws come from stream STREAM_STRATEGY of
engagement i, so any chunk of the index space can be drawn on its own.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from stoop._jit import njit
from stoop.errors import ConfigError
from stoop.rng import STREAM_STRATEGY, next_uniform, stream_key

STRATEGY_DTYPE = np.dtype(
    [
        ("index", np.int64),
        ("N", np.float64),
        ("altitude", np.float64),
        ("distance", np.float64),
        ("azimuth", np.float64),
    ]
)


@dataclass(frozen=True)
class Ranges:
    """Uniform sampling ranges [lo, hi] of the attack strategy (paper: Methods)."""

    N: tuple[float, float] = (1.0, 20.0)
    altitude: tuple[float, float] = (-200.0, 1500.0)  # m, falcon above prey
    distance: tuple[float, float] = (0.0, 800.0)  # m, horizontal
    azimuth: tuple[float, float] = (0.0, 2.0 * math.pi)  # rad

    def __post_init__(self) -> None:
        for name in ("N", "altitude", "distance", "azimuth"):
            r = getattr(self, name)
            key = f"sampling.{name}"
            if (
                len(r) != 2
                or not all(isinstance(x, (int, float)) and not isinstance(x, bool) for x in r)
                or not all(math.isfinite(x) for x in r)
            ):
                raise ConfigError(key, list(r), "[low, high] with two finite numbers")
            if r[0] > r[1]:
                raise ConfigError(key, list(r), "low must be <= high")
        if self.N[0] < 0:
            raise ConfigError("sampling.N", list(self.N), "navigation constants must be >= 0")
        if self.distance[0] < 0:
            raise ConfigError("sampling.distance", list(self.distance), "distances must be >= 0")

    def as_array(self) -> np.ndarray:
        """(4, 2) float64: rows N, altitude, distance, azimuth."""
        return np.array([self.N, self.altitude, self.distance, self.azimuth], dtype=np.float64)


@njit
def _draw(seed, start, stop, lohi, out_idx, out):
    for j in range(stop - start):
        i = start + j
        st = stream_key(seed, i, STREAM_STRATEGY)
        out_idx[j] = i
        for c in range(4):
            st, u = next_uniform(st)
            out[j, c] = lohi[c, 0] + (lohi[c, 1] - lohi[c, 0]) * u


def draw_strategies(ranges: Ranges, seed: int, start: int, stop: int) -> np.ndarray:
    """Strategies of engagements [start, stop) as a STRATEGY_DTYPE structured array.

    Parameters
    ----------
    ranges : Ranges
        Sampling ranges.
    seed : int
        Scenario seed, 0 <= seed < 2**63.
    start, stop : int
        Engagement index range.
    """
    if not (0 <= seed < 2**63):
        raise ConfigError("seed", seed, "an integer in [0, 2**63)")
    if not (0 <= start <= stop):
        raise ConfigError("index range", (start, stop), "0 <= start <= stop")
    n = stop - start
    idx = np.empty(n, np.int64)
    vals = np.empty((n, 4), np.float64)
    _draw(seed, start, stop, ranges.as_array(), idx, vals)
    out = np.empty(n, STRATEGY_DTYPE)
    out["index"] = idx
    for c, name in enumerate(("N", "altitude", "distance", "azimuth")):
        out[name] = vals[:, c]
    return out


def strategies_from_arrays(
    N: np.ndarray, altitude: np.ndarray, distance: np.ndarray, azimuth: np.ndarray,
    index: np.ndarray | None = None,
) -> np.ndarray:
    """Pack explicit strategies (tests, `stoop trace`) into a STRATEGY_DTYPE array."""
    N = np.atleast_1d(np.asarray(N, np.float64))
    n = N.shape[0]
    out = np.empty(n, STRATEGY_DTYPE)
    out["index"] = np.arange(n) if index is None else index
    out["N"] = N
    out["altitude"] = np.broadcast_to(altitude, n)
    out["distance"] = np.broadcast_to(distance, n)
    out["azimuth"] = np.broadcast_to(azimuth, n)
    return out
