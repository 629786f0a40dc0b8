"""The order a kernel call's engagements enter the lanes kernel: the longest first.

The lanes kernel (stoop.kernels.lanes) advances W engagements per thread in lockstep and
refills a finished lane from one queue, in array order; the call ends when its last lane
finishes. An engagement taken near the end that runs long (a tail chase of 10⁵ steps
against a mean of 3·10⁴) keeps its thread stepping with the other lanes idle. Taking the
longest first (LPT scheduling) leaves short ones for the end. Lengths are not known
before a run, so the mean step count of the sweep's earlier engagements in the same cell
of (N, altitude, distance) predicts them. Replayed on the 10⁶ step counts of the jinking
baseline with `--fast`, lanes are busy 99.5 % of a 1000-engagement call's lane-steps
against 92.9 % in index order, and 98.4 % against 94.1 % at 250 engagements and the fixed
step (benchmarks/lane_occupancy.py); measured on whole chunks, benchmarks/ab_order.py.

A row does not depend on the order it is run in (MODEL §9; tests/test_lanes.py), so the
order changes a call's wall time only, never its rows.
"""

from __future__ import annotations

import numpy as np

from stoop.sampling import Ranges

#: Cells per axis of (N, altitude, distance): 4³ = 64 cells fill within a chunk's first
#: calls; finer grids predicted worse in the simulation (too few rows per cell).
CELLS = 4
_AXES = ("N", "altitude", "distance")


class LongestFirst:
    """Orders a call's engagements by their predicted step count, longest first.

    Parameters
    ----------
    ranges : Ranges
        The scenario's sampling ranges; the cells divide them evenly.
    cells : int
        Cells per axis.
    """

    def __init__(self, ranges: Ranges, cells: int = CELLS) -> None:
        box = ranges.as_array()[:3]
        self._lo = box[:, 0]
        self._width = np.maximum(box[:, 1] - box[:, 0], 1e-300) / cells
        self._cells = cells
        self._sum = np.zeros(cells**3)
        self._count = np.zeros(cells**3)

    def _cell(self, strategies: np.ndarray) -> np.ndarray:
        x = np.stack([strategies[a] for a in _AXES], axis=1)
        k = np.clip(((x - self._lo) / self._width).astype(np.int64), 0, self._cells - 1)
        return (k[:, 0] * self._cells + k[:, 1]) * self._cells + k[:, 2]

    def order(self, strategies: np.ndarray) -> np.ndarray:
        """A permutation of `strategies`: predicted longest first (stable; index order
        while nothing has been learned)."""
        if not self._count.any():
            return np.arange(len(strategies))
        mean = self._sum.sum() / self._count.sum()
        by_cell = np.where(self._count > 0, self._sum / np.maximum(self._count, 1), mean)
        return np.argsort(-by_cell[self._cell(strategies)], kind="stable")

    def learn(self, strategies: np.ndarray, n_steps: np.ndarray) -> None:
        """Add a finished call's step counts (rows in the order of `strategies`)."""
        cell = self._cell(strategies)
        np.add.at(self._sum, cell, np.asarray(n_steps, np.float64))
        np.add.at(self._count, cell, 1.0)
