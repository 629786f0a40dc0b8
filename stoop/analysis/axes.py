"""The scale each strategy axis is binned and smoothed on (the analysis option axes.N.scale).

The GAM, the pooling grid and every argmax work in *model coordinates*: N is replaced
by log N when ``axes.N.scale = "log"`` (the default), altitude and distance stay linear.
Everything reported (optima, curves, plot axes) is mapped back to N itself.

Why log: the catch surface changes fastest at low N (a cliff near N = 1.1-1.5 on real
jinking sweeps), while 40 uniform bins over [1, 20] are 0.475 wide; on a log scale the
same 40 bins are 0.075 wide in log N, i.e. 7.8 % of N everywhere.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from stoop.errors import ConfigError, DataError

#: Allowed values of axes.N.scale; "linear" is the paper's (uniform N bins and splines).
SCALES = ("log", "linear")


def check_scale(value: object) -> str:
    """The scale name, or a ConfigError naming axes.N.scale, the value and the choices."""
    if value not in SCALES:
        raise ConfigError("axes.N.scale", value, f"one of {', '.join(SCALES)}")
    return str(value)


@dataclass(frozen=True)
class AxisScales:
    """Forward (strategy -> model coordinates) and inverse maps of the three axes."""

    N: str = "log"

    def __post_init__(self) -> None:
        check_scale(self.N)

    @property
    def log_N(self) -> bool:
        return self.N == "log"

    def check_ranges(self, ranges: Sequence[tuple[float, float]], name: str) -> None:
        """Refuse log N on a range that reaches N <= 0 (log undefined)."""
        if self.log_N and not ranges[0][0] > 0:
            raise DataError(
                f"scenario {name}: axes.N.scale = 'log' needs N > 0, the N range is "
                f"[{ranges[0][0]:g}, {ranges[0][1]:g}]; use --N-scale linear"
            )

    def forward(self, X: np.ndarray) -> np.ndarray:
        """(n, 3) strategies -> model coordinates (a copy)."""
        U = np.array(X, dtype=float, copy=True)
        if self.log_N:
            U[..., 0] = np.log(U[..., 0])
        return U

    def inverse(self, U: np.ndarray) -> np.ndarray:
        """(n, 3) model coordinates -> strategies (a copy)."""
        X = np.array(U, dtype=float, copy=True)
        if self.log_N:
            X[..., 0] = np.exp(X[..., 0])
        return X

    def forward_N(self, N: np.ndarray | float) -> np.ndarray:
        return np.log(N) if self.log_N else np.asarray(N, dtype=float)

    def inverse_N(self, u: np.ndarray | float) -> np.ndarray:
        return np.exp(u) if self.log_N else np.asarray(u, dtype=float)

    def forward_ranges(self, ranges: Sequence[tuple[float, float]]) -> list[tuple[float, float]]:
        """The sampling box in model coordinates."""
        out = [(float(lo), float(hi)) for lo, hi in ranges]
        if self.log_N:
            out[0] = (float(np.log(out[0][0])), float(np.log(out[0][1])))
        return out
