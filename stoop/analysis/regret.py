"""A reference fit's optimum and the regret of a candidate under it (docs/analysis.md).

The regret of an estimated optimum x̂ under a reference catch surface P_ref (a large
uniform sweep's GAM) is P_ref(x*_ref) − P_ref(x̂), with x*_ref the reference's own optimum
as `stoop analyze` finds it. benchmarks/bench_adaptive.py and
scripts/adaptive_vs_uniform.py both measure sampling designs by it.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from scipy.special import expit

from stoop.analysis.gam import predict_interval
from stoop.analysis.optima import Settings, SurfaceFit, global_argmax


def grid_optimum(fs: SurfaceFit, n_grid: int = Settings.n_grid,
                 level: float = Settings.level) -> dict:
    """The global optimum of the fit `fs` as `stoop analyze` computes it (grid argmax,
    refined, with its `level` interval of max P): model point, optimum in N, P, interval."""
    axes = fs.grid_axes(n_grid)
    x = global_argmax(fs, axes, fs.basis.grid_eta(fs.fit.beta, axes))
    p, lo, hi = (float(v[0]) for v in
                 predict_interval(fs.basis.matrix(x[None, :]), fs.fit, logit=True, level=level))
    return {"x_model": x, "optimum": fs.scales.inverse(x).tolist(), "p": p, "ci": [lo, hi],
            "ci_width": hi - lo}


class ReferenceFit:
    """P_ref of a large uniform fit, and the regret of a candidate optimum under it."""

    def __init__(self, fs: SurfaceFit, n_grid: int = Settings.n_grid) -> None:
        self.fs = fs
        self.opt = grid_optimum(fs, n_grid)

    def _row(self, x_model: np.ndarray) -> np.ndarray:
        return np.asarray(self.fs.basis.matrix(x_model[None, :]).todense()).ravel()

    def regret(self, x_real: Sequence[float]) -> tuple[float, float]:
        """(P_ref(x*_ref) − P_ref(x̂), its delta-method standard error) for x̂ = `x_real`
        (N, altitude, distance): both P from the same coefficients, so their covariance
        enters the error."""
        fs = self.fs
        a = self._row(self.opt["x_model"])
        b = self._row(fs.scales.forward(np.asarray(x_real, float)[None, :])[0])
        pa, pb = expit(a @ fs.fit.beta), expit(b @ fs.fit.beta)
        g = pa * (1 - pa) * a - pb * (1 - pb) * b
        return float(pa - pb), float(np.sqrt(max(g @ fs.fit.cov @ g, 0.0)))


def first_sustained(ns: Sequence[int], ok: Sequence[bool]) -> int | None:
    """The first checkpoint n from which `ok` holds at every later one (None: never)."""
    out = None
    for n, good in zip(ns, ok, strict=True):
        if good and out is None:
            out = n
        elif not good:
            out = None
    return out


__all__ = ["ReferenceFit", "first_sustained", "grid_optimum"]
