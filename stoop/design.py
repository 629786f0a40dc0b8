"""The sampling design: which distribution each attack-strategy axis is drawn from.

`[sampling] N_scale = "uniform"` (the paper's, the default) draws N uniformly over its
range; `"log"` draws log N uniformly, so each factor of N gets the same share of the
engagements (uniform N puts 84 % of them at N > 4 on [1, 20], where little happens).

Both use the same uniform draw u of engagement i (stoop.sampling, stream STRATEGY):
N = lo + (hi − lo)·u or N = lo·(hi/lo)^u, so strategy i stays a pure function of
(seed, i, config). This module is deliberately outside the jitted sources
(stoop._cache._JIT_FILES): adding a design leaves the kernel hash, and so every
existing results directory, untouched.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from stoop.errors import ConfigError
from stoop.sampling import Ranges, draw_strategies

#: Allowed values of [sampling] N_scale; the first is the default (the paper's design).
N_SCALES = ("uniform", "log")


@dataclass(frozen=True)
class Design:
    """How strategies are spread over the ranges (the [sampling] keys beyond the ranges)."""

    N_scale: str = "uniform"

    def __post_init__(self) -> None:
        if self.N_scale not in N_SCALES:
            raise ConfigError("sampling.N_scale", self.N_scale, f"one of {', '.join(N_SCALES)}")

    def check(self, ranges: Ranges) -> None:
        """Refuse a log design on an N range that reaches 0 (log undefined)."""
        if self.N_scale == "log" and not ranges.N[0] > 0:
            raise ConfigError(
                "sampling.N_scale", self.N_scale,
                f"'log' needs sampling.N low > 0 (N = {list(ranges.N)}); or use 'uniform'",
            )  # fmt: skip

    def resolved(self) -> dict[str, str]:
        """The keys a resolved config shows: none at the default, so configs written before
        the key existed keep their hash (stoop.model.ADDED_KEYS)."""
        return {} if self.N_scale == N_SCALES[0] else {"N_scale": self.N_scale}


def draw(ranges: Ranges, design: Design, seed: int, start: int, stop: int) -> np.ndarray:
    """Strategies of engagements [start, stop) under `design` (STRATEGY_DTYPE).

    Uniform: exactly `stoop.sampling.draw_strategies`. Log: the same draws with N's range
    set to [0, 1] give u, and N = lo·(hi/lo)^u.
    """
    design.check(ranges)
    if design.N_scale == "uniform":
        return draw_strategies(ranges, seed, start, stop)
    lo, hi = ranges.N
    out = draw_strategies(replace(ranges, N=(0.0, 1.0)), seed, start, stop)
    out["N"] = np.minimum(lo * np.exp(np.log(hi / lo) * out["N"]), hi)  # rounding: stay <= hi
    return out
