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

import math
from collections.abc import Mapping
from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np

from stoop._jit import njit
from stoop.errors import ConfigError
from stoop.rng import next_uniform, stream_key
from stoop.sampling import Ranges, draw_strategies

#: Allowed values of [sampling] N_scale; the first is the default (the paper's design).
N_SCALES = ("uniform", "log")


#: The design's own stream of engagement i (beyond stoop.rng's 0-4, which the kernel
#: reads): which engagements of an adaptive round are focused, and on which point.
STREAM_DESIGN = 5


@dataclass(frozen=True)
class Focus:
    """Round `round` of an adaptive sweep (stoop.adaptive): where it concentrates.

    A `fraction` of its engagements is drawn uniformly in a box around one of `points`
    (the argmax of posterior draws of the previous rounds' GAM, strategy coordinates),
    picked uniformly; the box's half-width is `half_width` of each axis range, N measured
    in log N when `log_N`. The rest follow the base design. Round 0 has no points: all
    uniform.
    """

    round: int
    base_seed: int
    points: tuple[tuple[float, float, float], ...] = ()
    fraction: float = 0.5
    half_width: float = 0.05
    log_N: bool = True

    def __post_init__(self) -> None:
        if not isinstance(self.round, int) or self.round < 0:
            raise ConfigError("sampling.adaptive.round", self.round, "an integer >= 0")
        if not 0.0 <= self.fraction <= 1.0:
            raise ConfigError("sampling.adaptive.fraction", self.fraction, "a number in [0, 1]")
        if not 0.0 < self.half_width <= 1.0:
            raise ConfigError("sampling.adaptive.half_width", self.half_width, "in (0, 1]")
        if any(len(p) != 3 or not all(map(math.isfinite, p)) for p in self.points):
            raise ConfigError("sampling.adaptive.points", "...", "finite [N, altitude, distance]")

    @classmethod
    def from_table(cls, t: Mapping[str, Any]) -> Focus:
        """The [sampling.adaptive] table of a resolved config."""
        known = {f for f in cls.__dataclass_fields__}
        unknown = [k for k in t if k not in known]
        if unknown:
            raise ConfigError(f"sampling.adaptive.{unknown[0]}", t[unknown[0]],
                              f"unknown key; allowed: {', '.join(known)}")
        kw = dict(t)
        kw["points"] = tuple(tuple(float(x) for x in p) for p in kw.get("points", ()))
        return cls(**kw)

    def resolved(self) -> dict[str, Any]:
        return {"round": self.round, "base_seed": self.base_seed,
                "points": [list(p) for p in self.points], "fraction": self.fraction,
                "half_width": self.half_width, "log_N": self.log_N}


@dataclass(frozen=True)
class Design:
    """How strategies are spread over the ranges (the [sampling] keys beyond the ranges)."""

    N_scale: str = "uniform"
    adaptive: Focus | None = field(default=None)

    def __post_init__(self) -> None:
        if self.N_scale not in N_SCALES:
            raise ConfigError("sampling.N_scale", self.N_scale, f"one of {', '.join(N_SCALES)}")
        if isinstance(self.adaptive, Mapping):  # from a TOML / resolved-config table
            object.__setattr__(self, "adaptive", Focus.from_table(self.adaptive))

    def check(self, ranges: Ranges) -> None:
        """Refuse a log design on an N range that reaches 0 (log undefined)."""
        if self.N_scale == "log" and not ranges.N[0] > 0:
            raise ConfigError(
                "sampling.N_scale", self.N_scale,
                f"'log' needs sampling.N low > 0 (N = {list(ranges.N)}); or use 'uniform'",
            )

    def resolved(self) -> dict[str, str]:
        """The keys a resolved config shows: none at the default, so configs written before
        the key existed keep their hash (stoop.model.ADDED_KEYS)."""
        out: dict[str, Any] = {} if self.N_scale == N_SCALES[0] else {"N_scale": self.N_scale}
        if self.adaptive is not None:
            out["adaptive"] = self.adaptive.resolved()
        return out


@njit
def _design_uniforms(seed, start, stop, out):
    for j in range(stop - start):
        st = stream_key(seed, start + j, STREAM_DESIGN)
        for c in range(out.shape[1]):
            st, out[j, c] = next_uniform(st)


def _focused(ranges: Ranges, f: Focus, base: np.ndarray, u: np.ndarray, seed: int,
             start: int, stop: int) -> np.ndarray:
    """`base` with its focused engagements' (N, altitude, distance) moved into the box
    around their point; `u` holds the same engagements' uniform draws (unit ranges)."""
    v = np.empty((stop - start, 2))
    _design_uniforms(seed, start, stop, v)
    sel = v[:, 0] < f.fraction
    if not f.points or not sel.any():
        return base
    pts = np.asarray(f.points, dtype=float)
    which = np.minimum((v[sel, 1] * len(pts)).astype(np.int64), len(pts) - 1)
    out = base.copy()
    for c, name in enumerate(("N", "altitude", "distance")):
        lo, hi = getattr(ranges, name)
        log = c == 0 and f.log_N and lo > 0
        a, b = (math.log(lo), math.log(hi)) if log else (lo, hi)
        centre = np.log(pts[which, c]) if log else pts[which, c]
        h = f.half_width * (b - a)
        blo, bhi = np.maximum(centre - h, a), np.minimum(centre + h, b)
        x = blo + (bhi - blo) * u[name][sel]  # the axis' own draw, mapped into the box
        out[name][sel] = np.clip(np.exp(x) if log else x, lo, hi)
    return out


def draw(ranges: Ranges, design: Design, seed: int, start: int, stop: int) -> np.ndarray:
    """Strategies of engagements [start, stop) under `design` (STRATEGY_DTYPE).

    Uniform: exactly `stoop.sampling.draw_strategies`. Log: the same draws with N's range
    set to [0, 1] give u, and N = lo·(hi/lo)^u. An adaptive round (`Focus`) then moves its
    focused engagements into the box around their point, each axis by its same draw u.
    """
    design.check(ranges)
    if design.N_scale == "uniform":
        out = draw_strategies(ranges, seed, start, stop)
    else:
        lo, hi = ranges.N
        out = draw_strategies(replace(ranges, N=(0.0, 1.0)), seed, start, stop)
        out["N"] = np.minimum(lo * np.exp(np.log(hi / lo) * out["N"]), hi)  # rounding: <= hi
    if design.adaptive is not None:
        unit = draw_strategies(replace(ranges, N=(0.0, 1.0), altitude=(0.0, 1.0),
                                       distance=(0.0, 1.0)), seed, start, stop)
        out = _focused(ranges, design.adaptive, out, unit, seed, start, stop)
    return out
