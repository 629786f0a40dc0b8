"""Binned tensor-product GAMs: binomial (logit) for catch, Gaussian for intercept speed.

The basis and penalties are pygam's: a ``te(N, altitude, distance)`` tensor product of
cubic B-splines with second-order difference penalties (P-splines), one smoothing
parameter per margin, exactly as ``pygam.te`` builds them. The penalized IRLS solve is
our own because pygam densifies the model matrix and refits from scratch for every
smoothing parameter (≈ 17 s per fit on the binned 20³ problem here), which rules out a
real λ search inside the 60 s budget. The tensor basis is sparse (4³ = 64 non-zeros a
row), so the normal equations cost milliseconds; tests check that at a fixed λ this
solver reproduces ``pygam.LogisticGAM`` coefficients.

Smoothing selection (MODEL: "as the paper did with mgcv"): mgcv's default for a
known-scale family is UBRE (Mallows' Cp), ``D/n + 2·edf/n − 1``. We compute it from the
*row-level* deviance ``D_rows = D_cells + C`` where ``C`` depends only on the cell counts,
and with ``n`` the number of rows, so the score, and hence the chosen λ, is the same
whether a fit sees rows or cells (pygam's own UBRE uses ``n`` = number of cells and the
cell deviance, which is why it does not carry over). For the Gaussian intercept-speed
fit the analogue is GCV with the row-level residual sum of squares (between-cell part
from the fit plus the within-cell sum of squares), again with ``n`` = rows.
"""

from __future__ import annotations

import contextlib
from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass, field

import numpy as np
import scipy.linalg as sla
import scipy.optimize as sopt
import scipy.sparse as sps
from pygam import te
from scipy.special import expit, xlogy
from scipy.stats import norm
from threadpoolctl import threadpool_limits

#: Ridge added to the penalty for numerical safety; pygam adds the same sqrt(eps).
RIDGE = float(np.sqrt(np.finfo(float).eps))
#: log10 λ search box. Below 1e-3 the 8³ fit is effectively unpenalized, above 1e7 it is
#: the penalty null space (tensor-linear), so the box spans everything that matters.
LOG10_LAM_BOUNDS = (-3.0, 7.0)
#: Rows of the model matrix built at a time (a dense 8³ block of 20k rows is 80 MB).
CHUNK_ROWS = 20_000


@contextlib.contextmanager
def single_threaded_blas() -> Iterator[None]:
    """Run BLAS/LAPACK on one thread, restoring the previous count afterwards.

    The λ search is hundreds of 512² Cholesky factorisations. On this 2-core machine,
    shared with other jobs, OpenBLAS's spinning worker threads made each one 5x slower
    (measured 0.20 s vs 0.037 s for factor + inverse under load; 1.6 vs 2.7 ms idle).
    """
    with threadpool_limits(limits=1, user_api="blas"):
        yield


class TensorBasis:
    """pygam's ``te`` basis over fixed axis ranges, with separately scaled penalties.

    Parameters
    ----------
    ranges : sequence of (lo, hi)
        The box the B-splines span, one pair per axis (edge knots).
    n_splines : int or sequence of int
        Basis functions per axis.
    """

    def __init__(self, ranges: Sequence[tuple[float, float]], n_splines: int | Sequence[int]):
        self.ranges = [(float(lo), float(hi)) for lo, hi in ranges]
        d = len(self.ranges)
        ns = [int(n_splines)] * d if np.isscalar(n_splines) else [int(v) for v in n_splines]
        self.n_splines = ns
        self.term = te(*range(d), n_splines=ns)
        # compile() takes edge knots from the data's min/max: give it the box corners so the
        # basis spans the sampling range, not whatever the sample happened to reach.
        self.term.compile(np.array(self.ranges, dtype=float).T)
        self.n_coefs = int(np.prod(ns))
        self.penalties = self._marginal_penalties()
        # S_λ = Σ λ_i (I ⊗ P_i ⊗ I) is diagonal in the Kronecker product of the marginal
        # eigenbases, so its eigenvalues are the sums λ_1 e_1a + λ_2 e_2b + λ_3 e_3c: log|S|₊
        # (REML) costs nothing at any λ.
        self.penalty_eigs = [np.clip(np.linalg.eigvalsh(m.build_penalties().toarray()), 0, None)
                             for m in self.term._terms]

    def _marginal_penalties(self) -> list[sps.csr_matrix]:
        out = []
        for i, marginal in enumerate(self.term._terms):
            marginal.lam = [1.0]
            blocks = [
                sps.csr_matrix(marginal.build_penalties())
                if j == i
                else sps.identity(self.n_splines[j], format="csr")
                for j in range(len(self.n_splines))
            ]
            P = blocks[0]
            for b in blocks[1:]:
                P = sps.kron(P, b, format="csr")  # pygam's tensor order: first axis major
            out.append(P)
        return out

    def penalty(self, lam: Sequence[float]) -> np.ndarray:
        """Dense ``Σ λ_i S_i + ridge·I``."""
        S = sum(float(l_) * P for l_, P in zip(lam, self.penalties, strict=True))
        return S.toarray() + RIDGE * np.eye(self.n_coefs)

    def log_det_penalty(self, lam: Sequence[float]) -> float:
        """``log|S_λ|₊``: the log product of the penalty's non-zero eigenvalues (no ridge).

        A direction is unpenalized only when it lies in every margin's null space (the
        tensor-linear functions, 2³ of them for second-order differences).
        """
        e, in_null = np.zeros(()), np.ones((), dtype=bool)
        for l_, ev in zip(lam, self.penalty_eigs, strict=True):
            e = np.add.outer(e, float(l_) * ev)
            in_null = np.logical_and.outer(in_null, ev <= 1e-9 * ev.max())
        return float(np.sum(np.log(e[~in_null])))

    def matrix(self, X: np.ndarray) -> sps.csr_matrix:
        """Sparse model matrix for points ``X`` (n, d), built in chunks."""
        X = np.asarray(X, dtype=float)
        parts = [
            sps.csr_matrix(self.term.build_columns(X[i : i + CHUNK_ROWS]))
            for i in range(0, max(len(X), 1), CHUNK_ROWS)
        ]
        return sps.vstack(parts, format="csr")

    def marginal(self, axis: int, values: np.ndarray) -> np.ndarray:
        """Dense marginal basis (len(values), n_splines[axis]) for one axis."""
        values = np.asarray(values, dtype=float)
        X = np.zeros((len(values), len(self.ranges)))
        X[:, axis] = values
        return self.term._terms[axis].build_columns(X).toarray()

    def grid_eta(self, beta: np.ndarray, axes: Sequence[np.ndarray]) -> np.ndarray:
        """Linear predictor on a full grid via the tensor factorisation (no model matrix)."""
        Bs = [self.marginal(i, a) for i, a in enumerate(axes)]
        coef = beta.reshape(self.n_splines)
        return np.einsum("ia,jb,kc,abc->ijk", *Bs, coef, optimize=True)


    def grid_se(self, cov: np.ndarray, axes: Sequence[np.ndarray]) -> np.ndarray:
        """Pointwise standard error of the linear predictor on a full grid.

        ``diag(X V X')`` with ``X = A ⊗ B ⊗ C``: one margin at a time, so a 61³ grid of
        a 512-coefficient fit costs ~50 M multiply-adds, not 61³ × 512².
        """
        A, B, C = (self.marginal(i, a) for i, a in enumerate(axes))
        na, nb, nc = self.n_splines
        V = cov.reshape(na, nb, nc, na, nb, nc)
        t = np.einsum("ia,ix,abcxyz->ibcyz", A, A, V, optimize=True)
        t = np.einsum("jb,jy,ibcyz->ijcz", B, B, t, optimize=True)
        var = np.einsum("kc,kz,ijcz->ijk", C, C, t, optimize=True)
        return np.sqrt(np.clip(var, 0.0, None))


class RowDesign:
    """Model matrix at arbitrary points (rows, or anything small): sparse products."""

    def __init__(self, basis: TensorBasis, X: np.ndarray):
        self.M = basis.matrix(X)
        self.MT = self.M.T.tocsr()
        self.n_coefs = basis.n_coefs

    def eta(self, beta: np.ndarray) -> np.ndarray:
        return self.M @ beta

    def gram(self, w: np.ndarray) -> np.ndarray:
        return (self.MT @ sps.diags(w) @ self.M).toarray()

    def xt(self, r: np.ndarray) -> np.ndarray:
        return self.MT @ r


class GridDesign:
    """Model matrix at the centres of a regular grid, never formed.

    On a grid the tensor basis is a Kronecker product ``B_N ⊗ B_h ⊗ B_d`` of the
    marginal bases, so ``Xβ``, ``X'r`` and ``X'WX`` are staged contractions over one axis
    at a time: milliseconds for 40³ cells and 10³ coefficients, against ~40 ms for one
    sparse ``X'WX`` at 20³ cells. Cells are in C order (N slowest, distance fastest).
    """

    def __init__(self, basis: TensorBasis, axes: Sequence[np.ndarray]):
        self.B = [basis.marginal(i, a) for i, a in enumerate(axes)]
        self.shape = tuple(len(a) for a in axes)
        self.ns = tuple(basis.n_splines)
        self.n_coefs = basis.n_coefs

    def eta(self, beta: np.ndarray) -> np.ndarray:
        A, B, C = self.B
        t = np.tensordot(beta.reshape(self.ns), C, axes=([2], [1]))  # a b k
        t = np.tensordot(t, B, axes=([1], [1]))  # a k j
        t = np.tensordot(t, A, axes=([0], [1]))  # k j i
        return t.transpose(2, 1, 0).ravel()

    def xt(self, r: np.ndarray) -> np.ndarray:
        A, B, C = self.B
        t = np.tensordot(r.reshape(self.shape), C, axes=([2], [0]))  # i j c
        t = np.tensordot(t, B, axes=([1], [0]))  # i c b
        t = np.tensordot(t, A, axes=([0], [0]))  # c b a
        return t.transpose(2, 1, 0).ravel()

    def gram(self, w: np.ndarray) -> np.ndarray:
        A, B, C = self.B
        (nA, nB, nC), (sa, sb, sc) = self.shape, self.ns
        # Outer products of each margin's rows, then one BLAS contraction per axis.
        AA = (A[:, :, None] * A[:, None, :]).reshape(nA, sa * sa)
        BB = (B[:, :, None] * B[:, None, :]).reshape(nB, sb * sb)
        CC = (C[:, :, None] * C[:, None, :]).reshape(nC, sc * sc)
        t1 = w.reshape(nA * nB, nC) @ CC  # (i j) (c e)
        t2 = np.tensordot(t1.reshape(nA, nB, sc * sc), BB, axes=([1], [0]))  # i (ce) (bf)
        t3 = AA.T @ t2.reshape(nA, -1)  # (a g) (c e) (b f)
        H = t3.reshape(sa, sa, sc, sc, sb, sb).transpose(0, 4, 2, 1, 5, 3)
        return H.reshape(self.n_coefs, self.n_coefs)


@dataclass
class PenalizedFit:
    """One penalized fit at fixed λ; ``criterion`` is row-equivalent UBRE or GCV."""

    beta: np.ndarray
    lam: np.ndarray
    edf: float
    deviance_rows: float
    criterion: float
    cov: np.ndarray = field(repr=False)
    iterations: int
    converged: bool
    #: Both scores of a binomial fit, whichever ``criterion`` holds: {"ubre", "reml"}.
    scores: dict = field(default_factory=dict)


def saturated_offset(k: np.ndarray, m: np.ndarray) -> float:
    """``D_rows − D_cells`` for Bernoulli rows pooled into binomial cells.

    Notes
    -----
    A Bernoulli row has saturated log-likelihood 0, a binomial cell
    ``k log(k/m) + (m−k) log(1−k/m)``; the deviances therefore differ by
    ``−2 Σ [k log(k/m) + (m−k) log(1−k/m)]``, independent of the fitted μ.
    """
    use = m > 0
    k, m = k[use], m[use]
    p = k / m
    return float(-2.0 * np.sum(xlogy(k, p) + xlogy(m - k, 1.0 - p)))


def _binomial_cell_deviance(k: np.ndarray, m: np.ndarray, mu: np.ndarray) -> float:
    use = m > 0
    k, m, mu = k[use], m[use], np.clip(mu[use], 1e-300, 1 - 1e-16)
    return float(2.0 * np.sum(xlogy(k, k / (m * mu)) + xlogy(m - k, (m - k) / (m * (1.0 - mu)))))


def fit_binomial(
    design: RowDesign | GridDesign,
    k: np.ndarray,
    m: np.ndarray,
    basis: TensorBasis,
    lam: Sequence[float],
    n_rows: float | None = None,
    beta0: np.ndarray | None = None,
    tol: float = 1e-10,
    max_iter: int = 100,
    criterion: str = "ubre",
) -> PenalizedFit:
    """Penalized IRLS for a logit-link binomial GAM on cells (k successes of m).

    Parameters
    ----------
    design : RowDesign or GridDesign
        The model matrix at the cell (or row) covariates.
    k, m : ndarray
        Successes and trials per cell, in the design's order (rows: m = 1; empty cells
        m = 0 contribute nothing).
    basis : TensorBasis
        Supplies the penalties.
    lam : sequence of float
        One smoothing parameter per axis.
    n_rows : float, optional
        Number of Bernoulli rows behind the cells (default ``m.sum()``), the ``n`` of UBRE.
    beta0 : ndarray, optional
        Warm start.
    tol : float
        Convergence: relative change of the penalized deviance.
    max_iter : int
    criterion : {"reml", "ubre"}
        Which score goes into ``criterion`` (both are in ``scores``): the Laplace
        approximate REML of the fit (``reml_score``) or the row-level UBRE
        ``D_rows/n + 2 edf/n − 1``.

    Returns
    -------
    PenalizedFit

    Notes
    -----
    Maximises ``l(β) − ½ β'Sβ`` (mgcv's and pygam's convention) by Newton steps with step
    halving on the penalized deviance. ``cov`` is the Bayesian posterior covariance
    ``(X'WX + S)⁻¹`` (Wood 2017 §6.10), used for the intervals.
    """
    k = np.asarray(k, dtype=float)
    m = np.asarray(m, dtype=float)
    lam = np.asarray(lam, dtype=float)
    S = basis.penalty(lam)
    n = float(m.sum()) if n_rows is None else float(n_rows)
    if beta0 is None:
        # Start from the pooled logit: a constant is in the span of the tensor basis.
        p0 = np.clip(k.sum() / m.sum(), 1e-6, 1 - 1e-6)
        beta = np.full(design.n_coefs, np.log(p0 / (1 - p0)))
    else:
        beta = beta0.copy()

    def pen_dev(b: np.ndarray) -> float:
        return _binomial_cell_deviance(k, m, expit(design.eta(b))) + b @ S @ b

    obj = pen_dev(beta)
    converged = False
    it = 0
    for it in range(1, max_iter + 1):  # noqa: B007 - `it` is reported
        mu = expit(design.eta(beta))
        H = design.gram(m * mu * (1.0 - mu)) + S
        grad = design.xt(k - m * mu) - S @ beta
        step = sla.cho_solve(sla.cho_factor(H, check_finite=False), grad, check_finite=False)
        t = 1.0
        while True:
            cand = beta + t * step
            new = pen_dev(cand)
            if np.isfinite(new) and new <= obj + 1e-12 * abs(obj):
                break
            t *= 0.5
            if t < 1e-8:
                cand, new = beta, obj
                break
        change = abs(obj - new) / (abs(new) + 1.0)
        beta, obj = cand, new
        if change < tol:
            converged = True
            break
    mu = expit(design.eta(beta))
    XtWX = design.gram(m * mu * (1.0 - mu))
    cf = sla.cho_factor(XtWX + S, check_finite=False)
    cov = sla.cho_solve(cf, np.eye(len(S)), check_finite=False)
    edf = float(np.sum(cov * XtWX))  # tr((X'WX+S)⁻¹ X'WX), both symmetric
    dev_cells = _binomial_cell_deviance(k, m, mu)
    dev_rows = dev_cells + saturated_offset(k, m)
    ubre = dev_rows / n + 2.0 * edf / n - 1.0
    # ½ log|X'WX + S| from the Cholesky factor already at hand
    half_logdet_h = float(np.sum(np.log(np.diag(cf[0]))))
    reml = reml_score(dev_rows, float(beta @ (S - RIDGE * np.eye(len(S))) @ beta),
                      half_logdet_h, basis.log_det_penalty(lam))
    scores = {"ubre": ubre, "reml": reml}
    if criterion not in scores:
        raise ValueError(f"criterion {criterion!r}: one of reml, ubre")
    return PenalizedFit(beta, lam, edf, dev_rows, scores[criterion], cov, it, converged, scores)


def reml_score(dev_rows: float, pen: float, half_logdet_h: float, logdet_s: float) -> float:
    """Laplace approximate restricted likelihood of a known-scale GAM, as mgcv's REML.

    ``V = ½ D + ½ β'S_λβ + ½ log|X'WX + S_λ| − ½ log|S_λ|₊`` (Wood 2011, eq. 4 with
    φ = 1; constants dropped). It is minus the log of the penalized likelihood integrated
    over β under the prior β ~ N(0, S_λ⁻), so it weighs how well λ predicts the data
    rather than the fit's own residuals: unlike UBRE it has no flat direction towards
    over-smoothing an axis whose effect is weak next to one that needs little smoothing.
    ``D`` is the row-level deviance, so, like the UBRE here, the score is the same whether
    the fit sees rows or cells (the cell constant is independent of λ anyway).
    """
    return 0.5 * (dev_rows + pen) + half_logdet_h - 0.5 * logdet_s


def fit_gaussian(
    design: RowDesign | GridDesign,
    ybar: np.ndarray,
    n_obs: np.ndarray,
    ss_within: float,
    basis: TensorBasis,
    lam: Sequence[float],
) -> PenalizedFit:
    """Penalized weighted least squares on cell means (Gaussian, identity link).

    Parameters
    ----------
    design : RowDesign or GridDesign
    ybar, n_obs : ndarray
        Mean outcome and number of observations per cell (``n_obs = 0``: no weight).
    ss_within : float
        ``Σ (y − ȳ_cell)²`` over all observations, so the residual sum of squares and
        GCV are the row-level ones.
    basis : TensorBasis
    lam : sequence of float

    Returns
    -------
    PenalizedFit
        ``criterion`` is row-level GCV ``n·RSS/(n − edf)²``; ``cov`` is ``σ²(X'WX+S)⁻¹``.
    """
    S = basis.penalty(lam)
    XtWX = design.gram(n_obs)
    cf = sla.cho_factor(XtWX + S, check_finite=False)
    beta = sla.cho_solve(cf, design.xt(n_obs * ybar), check_finite=False)
    Vu = sla.cho_solve(cf, np.eye(len(S)), check_finite=False)
    edf = float(np.sum(Vu * XtWX))
    n = float(n_obs.sum())
    rss = float(np.sum(n_obs * (ybar - design.eta(beta)) ** 2) + ss_within)
    gcv = n * rss / max(n - edf, 1.0) ** 2
    sigma2 = rss / max(n - edf, 1.0)
    return PenalizedFit(beta, np.asarray(lam, float), edf, rss, gcv, sigma2 * Vu, 1, True)


def select_lambda(
    fit_at: Callable[[np.ndarray, np.ndarray | None], PenalizedFit],
    n_axes: int,
    start_grid: Sequence[float] | None = None,
    max_evals: int = 30,
) -> tuple[PenalizedFit, list[tuple[list[float], float]]]:
    """Minimise a fit's ``criterion`` over log λ (one λ per axis).

    A common-λ grid (log10 steps of 2 across ``LOG10_LAM_BOUNDS``) finds the basin, then a
    bounded Powell search (at most ``max_evals`` fits, log10 tolerance 0.1: the criterion
    is flat near its minimum) refines the log λ separately, warm-starting every fit.

    Parameters
    ----------
    fit_at : callable
        ``fit_at(lam, beta0) -> PenalizedFit``.
    n_axes : int
        Number of smoothing parameters.
    start_grid : sequence of float, optional
        log10 λ values for the common grid.
    max_evals : int
        Budget of the Powell refinement.

    Returns
    -------
    best : PenalizedFit
    trace : list of (log10 λ, criterion)
    """
    lo, hi = LOG10_LAM_BOUNDS
    grid = np.arange(lo, hi + 0.5, 2.0) if start_grid is None else np.asarray(start_grid)
    trace: list[tuple[list[float], float]] = []
    cache: dict[tuple[float, ...], PenalizedFit] = {}
    state: dict[str, PenalizedFit | None] = {"best": None}

    def evaluate(log_lam: np.ndarray) -> float:
        key = tuple(np.round(np.clip(log_lam, lo, hi), 6))
        if key not in cache:
            best = state["best"]
            fit = fit_at(10.0 ** np.array(key), None if best is None else best.beta)
            cache[key] = fit
            trace.append((list(key), fit.criterion))
            if best is None or fit.criterion < best.criterion:
                state["best"] = fit
        return cache[key].criterion

    for g in grid:
        evaluate(np.full(n_axes, g))
    x0 = np.log10(state["best"].lam)
    sopt.minimize(
        evaluate,
        x0,
        method="Powell",
        bounds=[(lo, hi)] * n_axes,
        options={"xtol": 0.1, "ftol": 1e-9, "maxfev": max_evals},
    )
    return state["best"], trace


def predict_interval(
    X: sps.csr_matrix | np.ndarray, fit: PenalizedFit, logit: bool, level: float = 0.95
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Prediction with a pointwise interval from the posterior covariance.

    Parameters
    ----------
    X : model matrix rows
    fit : PenalizedFit
    logit : bool
        True for the binomial fit: the interval is built on the logit scale and mapped
        through the inverse link (so it stays inside (0, 1)).
    level : float
        Coverage, 0.95 by default.

    Returns
    -------
    estimate, lower, upper : ndarray
    """
    Xd = X.toarray() if sps.issparse(X) else np.asarray(X)
    eta = Xd @ fit.beta
    se = np.sqrt(np.einsum("ij,jk,ik->i", Xd, fit.cov, Xd))
    z = norm.ppf(0.5 + level / 2.0)
    lo, hi = eta - z * se, eta + z * se
    if logit:
        return expit(eta), expit(lo), expit(hi)
    return eta, lo, hi
