"""Optima of a fitted catch surface: Table 1 (global), Fig 4 maps, Fig 5 and Fig 6.

All maxima are taken over a regular prediction grid evaluated through the tensor
factorisation of the basis (``TensorBasis.grid_eta``); the global optimum is then refined
continuously inside the sampling box.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import scipy.optimize as sopt
from scipy.special import expit

from stoop.analysis.dataset import AXES, Cells, ScenarioData, bin_rows
from stoop.analysis.gam import (
    GridDesign,
    PenalizedFit,
    TensorBasis,
    fit_binomial,
    fit_gaussian,
    predict_interval,
    select_lambda,
)
from stoop.errors import DataError

#: Paper Table 1 (Mills et al. 2018), by prey motion.
PAPER_TABLE1 = {
    "straight": {"N": "1–6", "altitude": "150–200", "distance": "70–90", "speed": "35–45"},
    "smooth": {"N": "5.6", "altitude": "350", "distance": "0–200", "speed": "50–55"},
    "jinking": {"N": "2.8", "altitude": "1500", "distance": "641", "speed": ">105"},
}
BASELINE = {"tau": 0.05, "xi": 0.007, "chi": 0.0}
#: Fewer catches than this and the optimum is mostly noise: warn.
FEW_CATCHES = 50
#: Fewer rows than this and the optimum's location is not resolved: the jinking baseline's
#: first 5 000 engagements put altitude* at 1088 m, its 20 000 at 284 m, and only N* and
#: max P agreed between two 20 000-row fits (README, Validation and Table 1 gaps;
#: docs/analysis.md, "How many engagements an optimum needs").
MIN_ROWS_OPTIMUM = 20_000


@dataclass(frozen=True)
class Settings:
    """Resolution of the analysis; the defaults are justified in docs/analysis.md.

    bins: cells per axis of the pooling grid; n_splines: B-splines per axis of the te
    smooth; n_grid: prediction points per axis; speed_band: Fig 5 band width (m/s);
    fig4_N: the N values of the Fig 4 panels; near: half-width, as a fraction of each axis
    range, of the box around the optimum whose catches give the raw intercept speed.
    """

    bins: int = 40
    n_splines: int = 8
    n_grid: int = 61
    speed_band: float = 5.0
    fig4_N: tuple[float, ...] = (1.0, 2.8, 5.6, 15.0)
    near: float = 0.05
    level: float = 0.95


@dataclass
class Optimum:
    N: float
    altitude: float
    distance: float
    p: float
    p_lo: float
    p_hi: float
    intercept_speed: float | None = None
    intercept_speed_lo: float | None = None
    intercept_speed_hi: float | None = None
    near_speed_mean: float | None = None
    near_speed_n: int = 0


@dataclass
class ScenarioResult:
    """Everything reported for one scenario (the JSON document is built from this)."""

    labels: dict[str, str]
    n_rows: int
    n_catch: int
    optimum: Optimum
    fit: dict
    speed_fit: dict | None
    grid: dict[str, np.ndarray]
    fig4: list[dict]
    fig5: dict | None
    fig6: dict
    table1: dict | None
    warnings: list[str] = field(default_factory=list)
    #: Planned vs finished engagements of the sweep(s) behind the rows (None: not stoop's).
    completeness: dict | None = None
    #: ``{"n_rows", "min_rows", "resolved"}``: whether there are rows enough for the optimum.
    resolution: dict = field(default_factory=dict)


def baseline_prey(labels: dict[str, str]) -> str | None:
    """The prey motion if these labels are a paper baseline scenario, else None."""
    name = labels.get("scenario", "")
    if name.startswith("baseline-") and name[len("baseline-") :] in PAPER_TABLE1:
        return name[len("baseline-") :]
    if "scenario" in labels or labels.get("prey") not in PAPER_TABLE1:
        return None
    try:
        if all(abs(float(labels[k]) - v) < 1e-12 for k, v in BASELINE.items()):
            return labels["prey"]
    except (KeyError, ValueError):
        return None
    return None


def _fit_catch(cells: Cells, basis: TensorBasis):
    X = GridDesign(basis, cells.centres)

    def fit_at(lam, beta0):
        return fit_binomial(X, cells.k, cells.m, basis, lam, n_rows=cells.n_rows, beta0=beta0)

    best, trace = select_lambda(fit_at, 3)
    return best, trace


def _fit_speed(cells: Cells, basis: TensorBasis) -> PenalizedFit | None:
    if (cells.k_speed > 0).sum() < 10:  # fewer cells with catches than the null space + 2
        return None
    X = GridDesign(basis, cells.centres)

    def fit_at(lam, beta0):
        return fit_gaussian(X, cells.speed_mean, cells.k_speed, cells.speed_ss, basis, lam)

    best, _ = select_lambda(fit_at, 3)
    return best


def _refine(basis: TensorBasis, beta: np.ndarray, x0: np.ndarray, ranges) -> np.ndarray:
    lo = np.array([r[0] for r in ranges])
    span = np.array([r[1] - r[0] for r in ranges])

    def neg_eta(u: np.ndarray) -> float:  # optimise in unit coordinates: axes differ 100x
        x = lo + np.clip(u, 0, 1) * span
        return -float((basis.matrix(x[None, :]) @ beta)[0])

    res = sopt.minimize(
        neg_eta, (x0 - lo) / span, method="L-BFGS-B", bounds=[(0.0, 1.0)] * 3, options={"eps": 1e-5}
    )
    x = lo + np.clip(res.x, 0, 1) * span
    return x if -res.fun >= -neg_eta((x0 - lo) / span) else x0


def _curve(basis, fit, P, axes, keep_axis) -> dict:
    """Max over the other two axes of the grid, with pointwise intervals at the argmax."""
    moved = np.moveaxis(P, keep_axis, 0).reshape(P.shape[keep_axis], -1)
    arg = moved.argmax(axis=1)
    others = [i for i in range(3) if i != keep_axis]
    shape = [len(axes[i]) for i in others]
    j, k = np.unravel_index(arg, shape)
    pts = np.empty((len(arg), 3))
    pts[:, keep_axis] = axes[keep_axis]
    pts[:, others[0]] = axes[others[0]][j]
    pts[:, others[1]] = axes[others[1]][k]
    p, lo, hi = predict_interval(basis.matrix(pts), fit, logit=True)
    return {"x": axes[keep_axis], "p": p, "p_lo": lo, "p_hi": hi, "at": pts}


def _fig5(P: np.ndarray, V: np.ndarray, axes, band: float) -> dict:
    """Max catch probability per (N, intercept-speed band), and both optimum lines."""
    v0 = np.floor(np.nanmin(V) / band) * band
    nb = int(np.floor((np.nanmax(V) - v0) / band)) + 1
    b = np.clip(np.floor((V - v0) / band).astype(int), 0, nb - 1)
    nN = P.shape[0]
    M = np.full((nN, nb), -np.inf)
    rows = np.broadcast_to(np.arange(nN)[:, None, None], P.shape)
    np.maximum.at(M, (rows.ravel(), b.ravel()), P.ravel())
    M[~np.isfinite(M)] = np.nan
    centers = v0 + band * (np.arange(nb) + 0.5)
    has_b = ~np.all(np.isnan(M), axis=0)
    best_N = np.full(nb, np.nan)
    best_N[has_b] = axes[0][np.nanargmax(M[:, has_b], axis=0)]
    best_speed = centers[np.nanargmax(np.where(np.isnan(M), -1, M), axis=1)]
    i, jb = np.unravel_index(np.nanargmax(np.where(np.isnan(M), -1, M)), M.shape)
    return {
        "N": axes[0],
        "speed": centers,
        "p_max": M,
        "best_N_by_speed": best_N,
        "best_speed_by_N": best_speed,
        "optimum": (float(axes[0][i]), float(centers[jb])),
    }


EDGE = 0.01  # fraction of an axis range that counts as "on its edge"


def edge_side(v: float, lo: float, hi: float, frac: float = EDGE) -> str | None:
    """'lower' / 'upper' when v is within `frac` of the range [lo, hi] of an end, else None.

    A degenerate range (lo == hi, a fixed axis) has no edge.
    """
    span = hi - lo
    if span <= 0:
        return None
    if v - lo <= frac * span:
        return "lower"
    return "upper" if hi - v <= frac * span else None


def edge_warnings(name: str, x: np.ndarray, ranges) -> list[str]:
    """Warn where the optimum sits on the edge of a sampled range.

    There the surface's maximum may lie outside the range, or on a plateau whose
    drop at the edge is narrower than the smooth resolves (seen on real sweeps at
    N = 1): the reported coordinate then says "at or beyond the edge", not "here".
    """
    out = []
    for axis, v, (lo, hi) in zip(AXES, x, ranges, strict=True):
        side = edge_side(v, lo, hi)
        if side:
            out.append(
                f"scenario {name}: the optimum {axis} = {v:.4g} is on the {side} edge of the "
                f"sampled range [{lo:g}, {hi:g}]; the maximum may lie beyond it or on a plateau "
                "the smooth cannot resolve: check the raw catch rates or widen the range"
            )
    return out


def analyze_scenario(data: ScenarioData, settings: Settings | None = None) -> ScenarioResult:
    """Fit the catch and intercept-speed GAMs of one scenario and extract all optima.

    Parameters
    ----------
    data : ScenarioData
    settings : Settings

    Returns
    -------
    ScenarioResult

    Raises
    ------
    DataError
        If the scenario has no catches or only catches (no surface to maximise).
    """
    settings = Settings() if settings is None else settings
    name = ", ".join(f"{k}={v}" for k, v in data.labels.items()) or "(all rows)"
    warnings = list(data.warnings)
    if data.n_catch == 0:
        raise DataError(
            f"scenario {name}: no catches in {data.n_rows} rows; "
            "the catch probability has no optimum"
        )
    if data.n_catch == data.n_rows:
        raise DataError(
            f"scenario {name}: all {data.n_rows} rows are catches; "
            "the catch probability has no optimum"
        )
    resolution = {"n_rows": data.n_rows, "min_rows": MIN_ROWS_OPTIMUM,
                  "resolved": data.n_rows >= MIN_ROWS_OPTIMUM}  # fmt: skip
    if not resolution["resolved"]:
        warnings.append(
            f"scenario {name}: only {data.n_rows:,} rows, fewer than the {MIN_ROWS_OPTIMUM:,} "
            "an optimum needs (docs/analysis.md): the optimum below is not resolved; "
            "read P(catch) and its interval, not N*/altitude*/distance*"
        )
    if min(data.n_catch, data.n_rows - data.n_catch) < FEW_CATCHES:
        warnings.append(
            f"scenario {name}: only {min(data.n_catch, data.n_rows - data.n_catch)}"
            f" rows of the rarer outcome (< {FEW_CATCHES}); the optimum is unreliable"
        )
    cells = bin_rows(data, settings.bins)
    basis = TensorBasis(data.ranges, settings.n_splines)
    fit, trace = _fit_catch(cells, basis)
    if not fit.converged:
        warnings.append(f"scenario {name}: catch GAM did not converge at the chosen λ")
    axes = [np.linspace(lo, hi, settings.n_grid) for lo, hi in data.ranges]
    eta = basis.grid_eta(fit.beta, axes)
    P = expit(eta)
    i, j, k = np.unravel_index(np.argmax(eta), eta.shape)
    x0 = np.array([axes[0][i], axes[1][j], axes[2][k]])
    x = _refine(basis, fit.beta, x0, data.ranges)
    Xopt = basis.matrix(x[None, :])
    p, plo, phi = (
        float(v[0]) for v in predict_interval(Xopt, fit, logit=True, level=settings.level)
    )
    opt = Optimum(float(x[0]), float(x[1]), float(x[2]), p, plo, phi)
    warnings.extend(edge_warnings(name, x, data.ranges))

    speed_fit = None
    fig5 = None
    if data.speed is not None:
        sfit = _fit_speed(cells, basis)
        span = np.array([hi - lo for lo, hi in data.ranges])
        near = np.all(np.abs(data.X - x) <= settings.near * span, axis=1) & data.catch
        near &= np.isfinite(data.speed)
        opt.near_speed_n = int(near.sum())
        if opt.near_speed_n:
            opt.near_speed_mean = float(np.mean(data.speed[near]))
        if sfit is None:
            warnings.append(f"scenario {name}: too few catches for the intercept-speed model")
        else:
            v, vlo, vhi = (float(a[0]) for a in predict_interval(Xopt, sfit, logit=False))
            opt.intercept_speed, opt.intercept_speed_lo, opt.intercept_speed_hi = v, vlo, vhi
            V = basis.grid_eta(sfit.beta, axes)
            fig5 = _fig5(P, V, axes, settings.speed_band)
            speed_fit = {
                "lam": sfit.lam.tolist(),
                "edf": sfit.edf,
                "criterion": "GCV (rows)",
                "score": sfit.criterion,
                "n_catch_used": int(cells.k_speed.sum()),
            }

    fig4 = []
    for Nv in settings.fig4_N:
        slack = 0.005 * (data.ranges[0][1] - data.ranges[0][0])  # data min/max ranges
        if not data.ranges[0][0] - slack <= Nv <= data.ranges[0][1] + slack:
            warnings.append(
                f"scenario {name}: Fig 4 panel N = {Nv} is outside the sampled "
                f"N range {data.ranges[0]}; skipped"
            )
            continue
        e = basis.grid_eta(fit.beta, [np.array([Nv]), axes[1], axes[2]])[0]
        a, b = np.unravel_index(np.argmax(e), e.shape)
        local = (float(axes[1][a]), float(axes[2][b]), float(expit(e[a, b])))
        fig4.append({"N": Nv, "p": expit(e), "local_optimum": local})
    fig6 = {"N": _curve(basis, fit, P, axes, 0), "altitude": _curve(basis, fit, P, axes, 1)}
    prey = baseline_prey(data.labels)
    fit_info = {
        "family": "binomial",
        "link": "logit",
        "smooth": f"te({', '.join(AXES)})",
        "n_splines": settings.n_splines,
        "bins": settings.bins,
        "n_cells": int((cells.m > 0).sum()),
        "lam": fit.lam.tolist(),
        "edf": fit.edf,
        "criterion": "UBRE (row-level deviance, n = rows)",
        "score": fit.criterion,
        "n_lambda_evaluations": len(trace),
        "ranges": [list(r) for r in data.ranges],
        "ranges_source": data.ranges_source,
    }
    return ScenarioResult(
        labels=data.labels,
        n_rows=data.n_rows,
        n_catch=data.n_catch,
        optimum=opt,
        fit=fit_info,
        speed_fit=speed_fit,
        grid=dict(zip(AXES, axes, strict=True)),
        fig4=fig4,
        fig5=fig5,
        fig6=fig6,
        table1=None if prey is None else {"prey": prey, **PAPER_TABLE1[prey]},
        warnings=warnings,
        resolution=resolution,
    )
