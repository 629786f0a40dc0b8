"""Optima of a fitted catch surface: Table 1 (global), Fig 4 maps, Fig 5 and Fig 6.

All maxima are taken over a regular prediction grid evaluated through the tensor
factorisation of the basis (``TensorBasis.grid_eta``); the global optimum is then refined
continuously inside the sampling box.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace

import numpy as np
import scipy.optimize as sopt
from scipy.special import expit
from scipy.stats import binom

from stoop.analysis.axes import AxisScales, check_scale
from stoop.analysis.dataset import AXES, Cells, ScenarioData, bin_rows, scenario_name
from stoop.analysis.gam import (
    GridDesign,
    PenalizedFit,
    TensorBasis,
    fit_binomial,
    fit_gaussian,
    predict_interval,
    select_lambda,
)
from stoop.analysis.region import Region, near_optimal, paper_box
from stoop.analysis.support import MIN_ROWS, Support, covered_box, neighbourhood
from stoop.config import paper_baseline_prey
from stoop.errors import ConfigError, DataError
from stoop.paper import TABLE1

BASELINE = {"tau": 0.05, "xi": 0.007, "chi": 0.0}
#: Fewer catches than this and the optimum is mostly noise: warn.
FEW_CATCHES = 50
#: The optimum is resolved when the 95 % interval of max P is at most this wide (and the
#: raw catch rate around it checks the fit): max P is then known to about ±0.05, the
#: precision at which strategies are told apart (docs/analysis.md, "Resolution").
MAX_P_WIDTH = 0.10


@dataclass(frozen=True)
class Settings:
    """Resolution of the analysis; the defaults are justified in docs/analysis.md.

    bins: cells per axis of the pooling grid; n_splines: B-splines per axis of the te
    smooth; n_grid: prediction points per axis; speed_band: Fig 5 band width (m/s);
    fig4_N: the N values of the Fig 4 panels; near: half-width, as a fraction of each axis
    range (in model coordinates), of the box around the optimum whose catches give the raw
    intercept speed; N_scale: the analysis option axes.N.scale, "log" (bin and smooth in
    log N, the default) or "linear" (the paper's choice), stoop.analysis.axes; smoothing:
    the λ criterion, "ubre" (default) or "reml" (Laplace REML, as mgcv's method = "REML";
    no better on the issue-21 surfaces, docs/analysis.md).
    """

    bins: int = 40
    n_splines: int = 8
    n_grid: int = 61
    speed_band: float = 5.0
    fig4_N: tuple[float, ...] = (1.0, 2.8, 5.6, 15.0)
    near: float = 0.05
    level: float = 0.95
    N_scale: str = "log"
    smoothing: str = "ubre"

    def __post_init__(self) -> None:
        check_scale(self.N_scale)
        if self.smoothing not in ("ubre", "reml"):
            raise ConfigError("smoothing", self.smoothing, "one of ubre, reml")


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
    support: Support | None = None  # raw catch rate around it (stoop.analysis.support)
    region: Region | None = None  # strategies that cannot be told from it (analysis.region)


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
    #: What the fit achieved: the width of the interval of max P, the raw support, the
    #: region's ridges, and ``resolved`` (docs/analysis.md, "Resolution").
    resolution: dict = field(default_factory=dict)


def baseline_prey(labels: dict[str, str], config: dict | None = None) -> str | None:
    """The prey motion if these rows are a paper baseline scenario, else None: by the
    config the rows were run with (prey, ranges and readings, whatever the scenario's name
    or step: the -fast presets and --fast runs too, stoop.config.paper_baseline_prey),
    else, for rows without one (synthetic data, foreign files), by the labels."""
    if config and {"prey", "guidance", "integration"} <= set(config):  # a sweep's config
        try:
            return paper_baseline_prey(config)
        except (KeyError, TypeError, ValueError, AttributeError):
            return None
    name = labels.get("scenario", "")
    if name.startswith("baseline-") and name[len("baseline-") :] in TABLE1:
        return name[len("baseline-") :]
    if "scenario" in labels or labels.get("prey") not in TABLE1:
        return None
    try:
        if all(abs(float(labels[k]) - v) < 1e-12 for k, v in BASELINE.items()):
            return labels["prey"]
    except (KeyError, ValueError):
        return None
    return None


def _fit_catch(cells: Cells, basis: TensorBasis, criterion: str = "ubre"):
    X = GridDesign(basis, cells.centres)

    def fit_at(lam, beta0):
        return fit_binomial(X, cells.k, cells.m, basis, lam, n_rows=cells.n_rows, beta0=beta0,
                            criterion=criterion)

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


def refine(basis: TensorBasis, beta: np.ndarray, x0: np.ndarray, ranges) -> np.ndarray:
    """The maximum of the linear predictor near `x0` (a grid argmax), continuous within
    `ranges` (model coordinates, L-BFGS-B in unit coordinates); `x0` if it is no better."""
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


def _in_N(curve: dict, scales: AxisScales, on_x: bool) -> dict:
    """A Fig 6 curve from model coordinates back to N (its x when it is the N curve)."""
    at = scales.inverse(curve["at"])
    x = scales.inverse_N(curve["x"]) if on_x else curve["x"]
    return {**curve, "x": x, "at": at}


def _fig5(P: np.ndarray, V: np.ndarray, axes, band: float, observed: tuple[float, float]
          ) -> dict:
    """Max catch probability per (N, intercept-speed band), and both optimum lines.

    Only grid points whose fitted speed lies within the ``observed`` catch speeds count:
    the speed model extrapolates where there are no catches (bands at −17.5 m/s otherwise).
    ``best_at`` is each band's best grid point (model coordinates; NaN for an empty band).
    """
    vmin, vmax = observed
    speed = V
    inside = np.isfinite(speed) & (speed >= vmin) & (speed <= vmax)
    v0 = np.floor(vmin / band) * band
    nb = int(np.floor((vmax - v0) / band)) + 1
    b = np.clip(np.floor((np.where(inside, speed, vmin) - v0) / band).astype(int), 0, nb - 1)
    nN = P.shape[0]
    M = np.full((nN, nb), -np.inf)
    rows = np.broadcast_to(np.arange(nN)[:, None, None], P.shape)
    np.maximum.at(M, (rows[inside], b[inside]), P[inside])
    M[~np.isfinite(M)] = np.nan
    centers = v0 + band * (np.arange(nb) + 0.5)
    has_b = ~np.all(np.isnan(M), axis=0)
    best_N = np.full(nb, np.nan)
    best_N[has_b] = axes[0][np.nanargmax(M[:, has_b], axis=0)]
    has_N = ~np.all(np.isnan(M), axis=1)
    best_speed = np.full(nN, np.nan)
    best_speed[has_N] = centers[np.nanargmax(M[has_N], axis=1)]
    best_at = np.full((nb, 3), np.nan)
    for jb in np.flatnonzero(has_b):
        ijk = np.unravel_index(np.argmax(np.where(inside & (b == jb), P, -np.inf)), P.shape)
        best_at[jb] = [axes[d][ijk[d]] for d in range(3)]
    i, jb = np.unravel_index(np.nanargmax(np.where(np.isnan(M), -1, M)), M.shape)
    return {
        "N": axes[0],
        "speed": centers,
        "p_max": M,
        "best_N_by_speed": best_N,
        "best_speed_by_N": best_speed,
        "optimum": (float(axes[0][i]), float(centers[jb])),
        "best_at": best_at,
        "observed_speed": (float(vmin), float(vmax)),
    }


def _unsupported_warning(name: str, what: str, flags: list[bool], level: float) -> list[str]:
    """One warning when more conditional optima lack support than chance explains.

    Each check is at ``level``, so about (1 − level) of supported points fail it by chance;
    warn only past the 99.9th percentile of that binomial count (per-point flags are in
    the JSON either way).
    """
    n, bad = len(flags), sum(not f for f in flags)
    if n == 0 or bad <= binom.ppf(0.999, n, 1.0 - level):
        return []
    return [f"scenario {name}: {bad} of {n} {what} are not carried by the raw catch rate "
            "around them (Wilson interval excludes the fitted P): the fit is not supported "
            "by the data there"]


def _coverage_warnings(name: str, box_real: np.ndarray, ranges) -> list[str]:
    """Say where the rows reach less of an axis than its sampling range (searched there)."""
    out = []
    for axis, (a, b), (lo, hi) in zip(AXES, box_real, ranges, strict=True):
        if hi > lo and (a - lo > EDGE * (hi - lo) or hi - b > EDGE * (hi - lo)):
            out.append(
                f"scenario {name}: the rows cover {axis} in [{a:.4g}, {b:.4g}] of the sampled "
                f"range [{lo:g}, {hi:g}]; optima are searched only there"
            )
    return out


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


@dataclass
class SurfaceFit:
    """The catch GAM of one scenario in model coordinates (what every optimum reads)."""

    scales: AxisScales
    mdata: ScenarioData  # rows and ranges in model coordinates (log N by default)
    cells: Cells
    basis: TensorBasis
    fit: PenalizedFit
    trace: list
    box: list[tuple[float, float]]  # the box the rows reach, model coordinates

    def grid_axes(self, n: int) -> list[np.ndarray]:
        """A regular prediction grid over `box`, n points per axis (model coordinates)."""
        return [np.linspace(lo, hi, n) for lo, hi in self.box]


def fit_surface(data: ScenarioData, settings: Settings) -> SurfaceFit:
    """Bin the rows in model coordinates and fit the catch GAM (λ by UBRE)."""
    name = scenario_name(data.labels)
    scales = AxisScales(settings.N_scale)
    scales.check_ranges(data.ranges, name)
    # Fit in model coordinates (log N by default); report in N (stoop.analysis.axes).
    mdata = replace(data, X=scales.forward(data.X), ranges=scales.forward_ranges(data.ranges))
    cells = bin_rows(mdata, settings.bins)
    basis = TensorBasis(mdata.ranges, settings.n_splines)
    fit, trace = _fit_catch(cells, basis, settings.smoothing)
    # Every argmax stays inside what the rows reach: no extrapolation along any axis.
    return SurfaceFit(scales, mdata, cells, basis, fit, trace, covered_box(mdata.X, mdata.ranges))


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
    name = scenario_name(data.labels)
    warnings = list(data.warnings)  # every step below appends to it, in report order
    _check_rows(data, name, warnings)
    fs = fit_surface(data, settings)
    if not fs.fit.converged:
        warnings.append(f"scenario {name}: catch GAM did not converge at the chosen λ")
    box_real = fs.scales.inverse(np.array(fs.box).T).T
    warnings.extend(_coverage_warnings(name, box_real, data.ranges))
    axes = fs.grid_axes(settings.n_grid)
    axes_real = [fs.scales.inverse_N(axes[0]), axes[1], axes[2]]
    eta = fs.basis.grid_eta(fs.fit.beta, axes)
    P = expit(eta)
    opt, x, Xopt = _global_optimum(fs, data, settings, axes, eta, name, warnings)
    opt.region = near_optimal(P, opt.p_lo, axes_real, AXES)
    resolution = _resolution(data, opt, name, warnings)
    speed_fit, fig5 = None, None
    if data.speed is not None:
        speed_fit, fig5 = _speed_optima(fs, data, settings, axes, P, opt, x, Xopt, name,
                                        warnings)
    fig4 = _fig4(fs, data, settings, axes, box_real, name, warnings, opt)
    fig6 = _fig6(fs, settings, axes, P, name, warnings)
    warnings.extend(_unsupported_warning(
        name, "Fig 4 local optima", [f["support"].supported for f in fig4], settings.level))
    prey = baseline_prey(data.labels, data.config)
    return ScenarioResult(
        labels=data.labels,
        n_rows=data.n_rows,
        n_catch=data.n_catch,
        optimum=opt,
        fit=_fit_info(fs, data, settings),
        speed_fit=speed_fit,
        grid=dict(zip(AXES, axes_real, strict=True)),
        fig4=fig4,
        fig5=fig5,
        fig6=fig6,
        table1=None if prey is None else _paper_row(fs, prey, opt, data.ranges),
        warnings=warnings,
        resolution=resolution,
    )


def _check_rows(data: ScenarioData, name: str, warnings: list[str]) -> None:
    """Refuse a scenario without both outcomes; warn when the rarer outcome is scarce."""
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
    if min(data.n_catch, data.n_rows - data.n_catch) < FEW_CATCHES:
        warnings.append(
            f"scenario {name}: only {min(data.n_catch, data.n_rows - data.n_catch)}"
            f" rows of the rarer outcome (< {FEW_CATCHES}); the optimum is unreliable"
        )


def _resolution(data: ScenarioData, opt: Optimum, name: str, warnings: list[str]) -> dict:
    """Judge the optimum by what the fit achieved, not by a row count.

    Resolved: the 95 % interval of max P is at most `MAX_P_WIDTH` wide and the raw catch
    rate around the optimum checks the fit (enough rows there, and its interval holds the
    fitted P). Separately, axes along which the near-optimal region spans most of the
    range are named: there the location is not a statistic of the data, the region is.
    """
    width = opt.p_hi - opt.p_lo
    sup = opt.support
    reasons = []
    if width > MAX_P_WIDTH:
        reasons.append(f"the 95 % interval of max P is {width:.2f} wide (> {MAX_P_WIDTH:.2f})")
    if sup is not None and not sup.supported:
        reasons.append("the raw catch rate around the optimum excludes the fit")
    elif sup is not None and not sup.checkable:
        reasons.append("too few rows around the optimum to check the fit")
    region = opt.region
    ridges = [] if region is None else region.ridge_axes
    out = {"n_rows": data.n_rows, "resolved": not reasons, "reasons": reasons,
           "p_interval_width": width, "max_p_interval_width": MAX_P_WIDTH,
           "supported": None if sup is None else sup.supported,
           "checkable": None if sup is None else sup.checkable,
           "region_connected": None if region is None else region.connected,
           "ridge_axes": ridges}
    if reasons:
        warnings.append(f"scenario {name}: the optimum is not resolved: {'; '.join(reasons)}."
                        " Read max P and its interval, not N*/altitude*/distance*")
    elif ridges:
        warnings.append(
            f"scenario {name}: the near-optimal region spans most of the range of "
            f"{' and '.join(ridges)}: a ridge, so the optimum's {' and '.join(ridges)} is not "
            "a property of the data; report the region (Table 1 output, --json "
            "optimum.region)")
    return out


def _paper_row(fs: SurfaceFit, prey: str, opt: Optimum, ranges) -> dict:
    """The paper's Table 1 row, and whether its strategy is in the near-optimal region.

    The paper's box (ranges such as N 1–6) is inside when some point of it, within the
    searched box, has fitted P ≥ the region's threshold. A paper value within `EDGE` of an
    axis' range beyond the rows' reach is judged at the reach's edge.
    """
    row: dict = {"prey": prey, **TABLE1[prey], "in_region": None, "p_fit_max": None}
    pb = paper_box(TABLE1[prey])
    if pb is None or opt.region is None:
        return row
    box_real = fs.scales.inverse(np.array(fs.box).T).T
    cut = []
    for (a, b), (clo, chi), (lo, hi) in zip(pb, box_real, ranges, strict=True):
        a, b = max(a, lo), min(b, hi)
        if a > b:
            row["in_region"] = False
            row["note"] = "outside the sampled box"
            return row
        # within EDGE of the rows' reach (a point on the range's edge, rows up to 1495 m of
        # 1500 m): judged at the reach's edge rather than called outside
        tol = EDGE * (hi - lo)
        a2, b2 = max(a, clo), min(b, chi)
        if a2 > b2:
            if a > chi + tol or b < clo - tol:
                row["in_region"] = False
                row["note"] = "outside the rows' reach"
                return row
            a2 = b2 = chi if a > chi else clo
        cut.append((a2, b2))
    grids = [np.geomspace(*cut[0], 9) if fs.scales.log_N else np.linspace(*cut[0], 9),
             np.linspace(*cut[1], 9), np.linspace(*cut[2], 9)]
    pts = np.column_stack([g.ravel() for g in np.meshgrid(*grids, indexing="ij")])
    p = expit(fs.basis.matrix(fs.scales.forward(pts)) @ fs.fit.beta)
    row["p_fit_max"] = float(p.max())
    row["in_region"] = bool(p.max() >= opt.region.threshold)
    return row


def _support(fs: SurfaceFit, settings: Settings, u: np.ndarray, p_fit: float) -> Support:
    """The raw catch rate around model point `u` against the fitted `p_fit`."""
    return neighbourhood(fs.cells, fs.mdata.ranges, settings.bins, u, p_fit)


def global_argmax(fs: SurfaceFit, axes, eta: np.ndarray) -> np.ndarray:
    """Table 1's optimum in model coordinates: the argmax of the grid `eta` over `axes`,
    refined off the grid within the rows' box (`refine`)."""
    i, j, k = np.unravel_index(np.argmax(eta), eta.shape)
    return refine(fs.basis, fs.fit.beta, np.array([axes[0][i], axes[1][j], axes[2][k]]), fs.box)


def _global_optimum(fs: SurfaceFit, data: ScenarioData, settings: Settings, axes, eta,
                    name: str, warnings: list[str],
                    ) -> tuple[Optimum, np.ndarray, np.ndarray]:
    """Table 1's optimum: the grid argmax refined off the grid, its interval and support.

    Returns (the optimum in N, its model coordinates, its basis row).
    """
    x = global_argmax(fs, axes, eta)
    Xopt = fs.basis.matrix(x[None, :])
    p, plo, phi = (
        float(v[0]) for v in predict_interval(Xopt, fs.fit, logit=True, level=settings.level)
    )
    x_real = fs.scales.inverse(x)
    opt = Optimum(float(x_real[0]), float(x_real[1]), float(x_real[2]), p, plo, phi)
    opt.support = _support(fs, settings, x, p)
    warnings.extend(edge_warnings(name, x_real, data.ranges))
    if not opt.support.supported:
        warnings.append(
            f"scenario {name}: the fitted P = {p:.3f} at the optimum (N = {opt.N:.3g}, "
            f"altitude = {opt.altitude:.0f}, distance = {opt.distance:.0f}) is not carried by "
            f"the data: {opt.support.text()}; the smooth rose where the samples are sparse: "
            "report the raw rates there or sample more around it"
        )
    elif not opt.support.checkable:
        warnings.append(
            f"scenario {name}: too few rows near the optimum to check the fit against the "
            f"raw catch rate ({opt.support.text()}; {MIN_ROWS} needed): the optimum rests "
            "on the smooth alone; sample more"
        )
    return opt, x, Xopt


def _speed_optima(fs: SurfaceFit, data: ScenarioData, settings: Settings, axes, P, opt: Optimum,
                  x: np.ndarray, Xopt: np.ndarray, name: str, warnings: list[str],
                  ) -> tuple[dict | None, dict | None]:
    """The intercept speed at the optimum (set on `opt`) and Fig 5; (speed_fit, fig5)."""
    sfit = _fit_speed(fs.cells, fs.basis)
    span = np.array([hi - lo for lo, hi in fs.mdata.ranges])
    near = np.all(np.abs(fs.mdata.X - x) <= settings.near * span, axis=1) & data.catch
    near &= np.isfinite(data.speed)
    opt.near_speed_n = int(near.sum())
    if opt.near_speed_n:
        opt.near_speed_mean = float(np.mean(data.speed[near]))
    if sfit is None:
        warnings.append(f"scenario {name}: too few catches for the intercept-speed model")
        return None, None
    v, vlo, vhi = (float(a[0]) for a in predict_interval(Xopt, sfit, logit=False))
    opt.intercept_speed, opt.intercept_speed_lo, opt.intercept_speed_hi = v, vlo, vhi
    V = fs.basis.grid_eta(sfit.beta, axes)
    seen = data.speed[data.catch & np.isfinite(data.speed)]
    observed = (float(seen.min()), float(seen.max()))
    if not observed[0] <= v <= observed[1]:
        warnings.append(
            f"scenario {name}: the fitted intercept speed at the optimum, {v:.1f} m/s, "
            f"is outside the observed catch speeds [{observed[0]:.1f}, "
            f"{observed[1]:.1f}] m/s (the speed model extrapolates there)"
        )
    fig5 = _fig5(P, V, axes, settings.speed_band, observed)
    fig5["support"] = [
        None if np.isnan(at[0]) else _support(fs, settings, at, pm)
        for at, pm in zip(fig5["best_at"], np.nanmax(
            np.where(np.isnan(fig5["p_max"]), -1, fig5["p_max"]), axis=0), strict=True)
    ]
    fig5["N_region"] = _fig5_regions(fs, fig5, settings)
    scales = fs.scales
    fig5.update(
        N=scales.inverse_N(axes[0]), best_N_by_speed=scales.inverse_N(fig5["best_N_by_speed"]),
        optimum=(float(scales.inverse_N(fig5["optimum"][0])), fig5["optimum"][1]),
        best_at=scales.inverse(fig5["best_at"]),
    )
    flags = [s.supported for s in fig5["support"] if s is not None]
    warnings.extend(
        _unsupported_warning(name, "Fig 5 speed bands' best P", flags, settings.level)
    )
    speed_fit = {
        "lam": sfit.lam.tolist(),
        "edf": sfit.edf,
        "criterion": "GCV (rows)",
        "score": sfit.criterion,
        "n_catch_used": int(fs.cells.k_speed.sum()),
    }
    return speed_fit, fig5


def _fig5_regions(fs: SurfaceFit, fig5: dict, settings: Settings) -> list:
    """Each speed band's near-optimal N: the N whose best P in that band reaches the lower
    end of the interval at the band's best attack ([lo, hi] in N; None for an empty band)."""
    out: list = [None] * len(fig5["speed"])
    have = np.flatnonzero(np.isfinite(fig5["best_at"][:, 0]))
    if not len(have):
        return out
    _, plo, _ = predict_interval(fs.basis.matrix(fig5["best_at"][have]), fs.fit, logit=True,
                                 level=settings.level)
    for jb, lo in zip(have, plo, strict=True):
        col = fig5["p_max"][:, jb]
        Ns = fs.scales.inverse_N(fig5["N"][np.isfinite(col) & (col >= lo)])
        out[jb] = [float(Ns.min()), float(Ns.max())] if len(Ns) else None
    return out


def _fig4(fs: SurfaceFit, data: ScenarioData, settings: Settings, axes, box_real: np.ndarray,
          name: str, warnings: list[str], opt: Optimum) -> list[dict]:
    """The Fig 4 maps: P over (altitude, distance) at each of `settings.fig4_N`, each with
    its local optimum's near-optimal region and the global region's slice at that N."""
    fig4 = []
    for Nv in settings.fig4_N:
        nlo, nhi = box_real[0]
        slack = 0.005 * (data.ranges[0][1] - data.ranges[0][0])  # data min/max ranges
        if not nlo - slack <= Nv <= nhi + slack:
            warnings.append(
                f"scenario {name}: Fig 4 panel N = {Nv} is outside the sampled "
                f"N range [{nlo:g}, {nhi:g}]; skipped"
            )
            continue
        uN = float(np.clip(fs.scales.forward_N(Nv), *fs.box[0]))  # within the slack of the box
        e = fs.basis.grid_eta(fs.fit.beta, [np.array([uN]), axes[1], axes[2]])[0]
        a, b = np.unravel_index(np.argmax(e), e.shape)
        local = (float(axes[1][a]), float(axes[2][b]), float(expit(e[a, b])))
        u = np.array([uN, local[0], local[1]])
        sup = _support(fs, settings, u, local[2])
        _, plo, _ = predict_interval(fs.basis.matrix(u[None, :]), fs.fit, logit=True,
                                     level=settings.level)
        region = near_optimal(expit(e), float(plo[0]), [axes[1], axes[2]], AXES[1:])
        fig4.append({"N": Nv, "p": expit(e), "local_optimum": local, "support": sup,
                     "region": region, "global_threshold": opt.p_lo})
    return fig4


def _fig6(fs: SurfaceFit, settings: Settings, axes, P, name: str, warnings: list[str]) -> dict:
    """The Fig 6 curves: max P over the other axes against N and against altitude."""
    fig6 = {}
    for key, axis in (("N", 0), ("altitude", 1)):
        c = _curve(fs.basis, fs.fit, P, axes, axis)
        sups = [_support(fs, settings, u, pv) for u, pv in zip(c["at"], c["p"], strict=True)]
        c["supported"] = np.array([s.supported for s in sups])
        # whether raw rows can check the point at all: a fit that saturates where no
        # row can refute it has an interval that collapses, not one that is precise
        c["checkable"] = np.array([s.checkable for s in sups])
        fig6[key] = _in_N(c, fs.scales, on_x=axis == 0)
        warnings.extend(_unsupported_warning(
            name, f"points of the Fig 6 curve over {key}", list(c["supported"]), settings.level))
    return fig6


def _fit_info(fs: SurfaceFit, data: ScenarioData, settings: Settings) -> dict:
    """What the JSON says about the catch GAM."""
    return {
        "family": "binomial",
        "link": "logit",
        "smooth": f"te({', '.join(AXES)})",
        "n_splines": settings.n_splines,
        "bins": settings.bins,
        "n_cells": int((fs.cells.m > 0).sum()),
        "lam": fs.fit.lam.tolist(),
        "edf": fs.fit.edf,
        "criterion": ("UBRE (row-level deviance, n = rows)" if settings.smoothing == "ubre"
                      else "REML (Laplace)"),
        "score": fs.fit.criterion,
        "n_lambda_evaluations": len(fs.trace),
        "ranges": [list(r) for r in data.ranges],
        "ranges_source": data.ranges_source,
        "N_scale": fs.scales.N,
    }
