"""The near-optimal region: every strategy whose fitted P cannot be told from the maximum.

Definition (docs/analysis.md, "The near-optimal region"): a strategy x is near-optimal when
its fitted P(catch) is at least the lower end of the 95 % interval of the maximum,

    R = { x in the searched box : P̂(x) ≥ P_lo(x*) },

evaluated on the prediction grid. Reported per axis as the [lo, hi] the region spans (its
projection), with whether it is one connected piece (26-neighbour connectivity on the grid)
and the fraction of the box it fills. A point (the paper's Table 1 strategy) is inside when
the definition holds there, not merely when it lies inside the per-axis box.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np
from scipy.ndimage import label

#: An axis whose region spans at least this fraction of the searched range is a ridge along
#: it: the data say nothing about where on that axis to attack.
RIDGE_FRACTION = 0.5


@dataclass(frozen=True)
class Region:
    """The near-optimal set on a grid, summarised per axis."""

    threshold: float  # P_lo of the optimum: the least P inside
    names: tuple[str, ...]
    bounds: tuple[tuple[float, float], ...]  # per axis, reported units
    spans: tuple[float, ...]  # per axis, the fraction of the searched range covered
    connected: bool
    components: int
    fraction: float  # of the grid points of the box
    #: per axis, whether the region reaches the grid's first and last point (the grid
    #: ends at the outermost rows, a hair inside the sampled range)
    reaches: tuple[tuple[bool, bool], ...] = ()
    mask: np.ndarray | None = field(default=None, repr=False, compare=False)  # on the grid

    @property
    def ridge_axes(self) -> list[str]:
        """Axes along which the region reaches across most of the range."""
        return [n for n, s in zip(self.names, self.spans, strict=True) if s >= RIDGE_FRACTION]

    def as_dict(self) -> dict:
        out: dict = {n: list(b) for n, b in zip(self.names, self.bounds, strict=True)}
        out["reaches"] = {n: list(r) for n, r in zip(self.names, self.reaches, strict=True)}
        out.update(connected=self.connected, components=self.components,
                   threshold=self.threshold, fraction_of_box=self.fraction,
                   ridge_axes=self.ridge_axes,
                   definition="fitted P >= lower end of the 95 % interval of max P")
        return out

    def text(self, fmt: Sequence[str]) -> str:
        parts = [f"{n} [{lo:{f}}, {hi:{f}}]"
                 for n, (lo, hi), f in zip(self.names, self.bounds, fmt, strict=True)]
        shape = "connected" if self.connected else f"{self.components} separate pieces"
        return ", ".join(parts) + f" ({shape})"


def near_optimal(p: np.ndarray, threshold: float, axes: Sequence[np.ndarray],
                 names: Sequence[str]) -> Region:
    """The region ``p ≥ threshold`` of a gridded surface.

    Parameters
    ----------
    p : ndarray
        Fitted P on the full grid ``axes`` (any number of dimensions).
    threshold : float
        The lower end of the interval of the maximum.
    axes : sequence of ndarray
        The grid's coordinates per axis, in the units to report (N itself, metres).
    names : sequence of str

    Returns
    -------
    Region
        Empty only if no grid point reaches ``threshold`` (then it holds the argmax alone:
        the grid misses a maximum sharper than its own step).
    """
    mask = p >= threshold
    if not mask.any():  # a peak narrower than the grid: keep the grid argmax itself
        mask = np.zeros_like(mask)
        mask[np.unravel_index(np.argmax(p), p.shape)] = True
    bounds, spans, reaches = [], [], []
    for d, ax in enumerate(axes):
        on = mask.any(axis=tuple(i for i in range(p.ndim) if i != d))
        idx = np.flatnonzero(on)
        lo, hi = float(ax[idx[0]]), float(ax[idx[-1]])
        bounds.append((lo, hi))
        reaches.append((bool(idx[0] == 0), bool(idx[-1] == len(ax) - 1)))
        span = float(ax[-1] - ax[0])
        # in grid steps, so that the log-N axis counts its fraction in log N, as it is fitted
        spans.append((idx[-1] - idx[0]) / max(len(ax) - 1, 1) if span > 0 else 1.0)
    _, n = label(mask, structure=np.ones((3,) * p.ndim))
    return Region(float(threshold), tuple(names), tuple(bounds), tuple(spans), n == 1, int(n),
                  float(mask.mean()), tuple(reaches), mask)


def paper_box(t1: dict) -> list[tuple[float, float]] | None:
    """The paper's Table 1 strategy as per-axis [lo, hi] (``"1–6"``, ``"350"``), or None."""
    out = []
    for key in ("N", "altitude", "distance"):
        text = str(t1.get(key, "")).replace("−", "-").replace("–", "-").strip()
        try:
            parts = [float(v) for v in text.split("-") if v.strip()]
        except ValueError:
            return None
        if not parts:
            return None
        out.append((min(parts), max(parts)))
    return out
