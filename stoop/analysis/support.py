"""Does the data carry an optimum? The raw catch rate around it and the region searched.

Two guards against a spline's value where the samples cannot hold it (issue 10):

* `neighbourhood`: the catches and rows of the pooling cells around a point (a cube of
  cells grown until it holds `min_rows` rows, at most `max_radius` cells each way), with
  the Wilson interval of the raw rate. An optimum is *unsupported* when that interval
  excludes the fitted P there: a fit that rose into a sparsely sampled corner.
* `covered_box`: the part of the sampling box the rows actually reach, per axis, so no
  argmax extrapolates beyond the sampled range of any axis.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from scipy.ndimage import uniform_filter

from stoop.analysis.dataset import Cells
from stoop.stats import wilson

#: Rows the neighbourhood of an optimum should hold before its raw rate is read.
MIN_ROWS = 30
#: Largest half-width of the neighbourhood, in cells (4 of 40: 10 % of each axis).
MAX_RADIUS = 4


@dataclass(frozen=True)
class Support:
    """Raw catches around a point and whether they carry the fitted P there."""

    rows: int
    catches: int
    rate: float
    lo: float
    hi: float
    radius: int  # half-width of the cube of cells, in cells
    p_fit: float

    @property
    def supported(self) -> bool:
        """False when the raw Wilson interval excludes the fitted P (no rows: True)."""
        return self.rows == 0 or self.lo <= self.p_fit <= self.hi

    @property
    def checkable(self) -> bool:
        """True when the neighbourhood reached `MIN_ROWS` rows; below that, the raw rate
        can neither carry nor refute the fit, which is itself worth saying."""
        return self.rows >= MIN_ROWS

    def as_dict(self) -> dict:
        return {"rows": self.rows, "catches": self.catches, "rate": self.rate,
                "rate_lo": self.lo, "rate_hi": self.hi, "radius_cells": self.radius,
                "p_fit": self.p_fit, "supported": self.supported,
                "checkable": self.checkable}

    def text(self) -> str:
        if self.rows == 0:
            return f"no rows within ±{self.radius} cells"
        return (f"raw rate {self.rate:.3f} [{self.lo:.3f}, {self.hi:.3f}] from {self.catches}"
                f" of {self.rows} rows within ±{self.radius} cells")


def cell_index(u: np.ndarray, ranges: Sequence[tuple[float, float]], bins: int) -> np.ndarray:
    """Pooling-cell index per axis of model-coordinate points (..., 3), as `bin_rows` cuts."""
    lo = np.array([r[0] for r in ranges])
    hi = np.array([r[1] for r in ranges])
    idx = np.floor((np.asarray(u, float) - lo) / (hi - lo) * bins).astype(np.int64)
    return np.clip(idx, 0, bins - 1)


def neighbourhood(
    cells: Cells, ranges: Sequence[tuple[float, float]], bins: int, u: np.ndarray,
    p_fit: float, min_rows: int = MIN_ROWS, max_radius: int = MAX_RADIUS,
) -> Support:
    """Raw catch rate in the smallest cube of cells around ``u`` holding ``min_rows`` rows.

    Parameters
    ----------
    cells : Cells
        The pooled rows (model coordinates).
    ranges : sequence of (lo, hi)
        The pooling box, model coordinates.
    bins : int
        Cells per axis.
    u : ndarray (3,)
        The point, model coordinates.
    p_fit : float
        The fitted P at the point.
    """
    m = cells.m.reshape(bins, bins, bins)
    k = cells.k.reshape(bins, bins, bins)
    c = cell_index(u, ranges, bins)
    for r in range(1, max_radius + 1):
        sl = tuple(slice(max(i - r, 0), min(i + r + 1, bins)) for i in c)
        rows = int(m[sl].sum())
        if rows >= min_rows:
            break
    catches = int(round(float(k[sl].sum())))
    rate, lo, hi = wilson(catches, rows)
    return Support(rows, catches, rate, lo, hi, r, float(p_fit))


def covered_box(
    U: np.ndarray, ranges: Sequence[tuple[float, float]]
) -> list[tuple[float, float]]:
    """Per axis, the sampling range cut to the rows' own [min, max] (model coordinates)."""
    out = []
    for i, (lo, hi) in enumerate(ranges):
        a, b = max(lo, float(U[:, i].min())), min(hi, float(U[:, i].max()))
        out.append((a, b) if b > a else (lo, hi))  # a single value: keep the box
    return out


def supported_points(
    cells: Cells, ranges: Sequence[tuple[float, float]], bins: int, points: np.ndarray,
    min_rows: int = MIN_ROWS, radius: int = MAX_RADIUS,
) -> np.ndarray:
    """Per point (model coordinates, (n, 3)): do the ±`radius` cells around it hold at
    least `min_rows` rows? The region where a raw rate can check the fit at all."""
    w = 2 * radius + 1
    m = cells.m.reshape(bins, bins, bins).astype(float)
    # the cube sums as a box filter; zeros outside the box, as `neighbourhood` clips
    counts = uniform_filter(m, size=w, mode="constant", cval=0.0) * w**3
    c = cell_index(points, ranges, bins)
    return counts[c[:, 0], c[:, 1], c[:, 2]] >= min_rows - 0.5
