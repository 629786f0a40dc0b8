"""The binned GAM solver: agreement with pygam, with row-level fits, and the λ criterion."""

from __future__ import annotations

import numpy as np
import pytest
from pygam import LogisticGAM, te

from stoop.analysis.dataset import ScenarioData, bin_rows
from stoop.analysis.gam import (
    GridDesign,
    RowDesign,
    TensorBasis,
    fit_binomial,
    fit_gaussian,
    predict_interval,
    select_lambda,
    single_threaded_blas,
)
from stoop.analysis.synthetic import DEFAULT_RANGES, Surface, synthetic_columns

RANGES = [DEFAULT_RANGES[a] for a in ("N", "altitude", "distance")]


@pytest.fixture(autouse=True)
def _one_blas_thread():
    with single_threaded_blas():  # as analyze_path runs; 5x faster on a shared machine
        yield


def _logistic_rows(n: int, seed: int) -> tuple[np.ndarray, np.ndarray]:
    rng = np.random.default_rng(seed)
    X = rng.uniform(0, 1, (n, 3))
    eta = 1 - 8 * ((X[:, 0] - 0.4) ** 2 + (X[:, 1] - 0.6) ** 2 + (X[:, 2] - 0.5) ** 2)
    y = (rng.random(n) < 1 / (1 + np.exp(-eta))).astype(float)
    return X, y


def test_solver_reproduces_pygam_at_fixed_lambda():
    # Same basis, penalty and penalized likelihood: only solver round-off may differ
    # (pygam tol 1e-10; measured 1.6e-9 here), so 1e-6 leaves room without hiding a bug.
    X, y = _logistic_rows(1500, seed=1)
    ranges = list(zip(X.min(0), X.max(0), strict=True))
    basis = TensorBasis(ranges, 6)
    lam = [2.0, 3.0, 5.0]
    ours = fit_binomial(RowDesign(basis, X), y, np.ones_like(y), basis, lam)
    ref = LogisticGAM(
        te(0, 1, 2, n_splines=6, lam=lam), fit_intercept=False, tol=1e-10, max_iter=200
    ).fit(X, y)
    assert ours.converged
    np.testing.assert_allclose(ours.beta, ref.coef_, atol=1e-6)
    assert ours.edf == pytest.approx(ref.statistics_["edof"], rel=1e-6)


def test_grid_design_equals_explicit_model_matrix():
    basis = TensorBasis(RANGES, [8, 7, 6])
    axes = [np.linspace(1.2, 19, 7), np.linspace(-100, 1400, 5), np.linspace(10, 790, 6)]
    pts = np.column_stack([a.ravel() for a in np.meshgrid(*axes, indexing="ij")])
    grid, rows = GridDesign(basis, axes), RowDesign(basis, pts)
    rng = np.random.default_rng(0)
    beta, w = rng.normal(size=basis.n_coefs), rng.random(len(pts))
    np.testing.assert_allclose(grid.eta(beta), rows.eta(beta), atol=1e-12)
    np.testing.assert_allclose(grid.xt(w), rows.xt(w), atol=1e-12)
    np.testing.assert_allclose(grid.gram(w), rows.gram(w), atol=1e-12)
    # and the penalty is pygam's own te penalty
    t = te(0, 1, 2, n_splines=[8, 7, 6], lam=[1.0, 2.0, 3.0])
    t.compile(np.array(RANGES).T)
    P = basis.penalty([1.0, 2.0, 3.0]) - np.sqrt(np.finfo(float).eps) * np.eye(basis.n_coefs)
    np.testing.assert_allclose(P, t.build_penalties().toarray(), atol=1e-10)


@pytest.fixture(scope="module")
def on_centres():
    """Bernoulli rows whose strategies sit exactly on 8³ cell centres: binning is exact."""
    bins = 8
    rng = np.random.default_rng(7)
    cols = synthetic_columns(3000, seed=7)
    X = np.column_stack([cols["N"], cols["altitude"], cols["distance"]])
    data = ScenarioData({}, X, cols["catch"], None, RANGES, "test")
    cells = bin_rows(data, bins)
    idx = np.repeat(np.arange(bins**3), cells.m.astype(int))
    Xrows = cells.points[idx]
    yrows = np.concatenate(
        [
            np.r_[np.ones(int(k)), np.zeros(int(m - k))]
            for k, m in zip(cells.k, cells.m, strict=True)
        ]
    )
    rng.shuffle(np.arange(3))  # rows order is irrelevant; keep the rng used
    return cells, Xrows, yrows


def test_binned_fit_equals_row_fit_and_same_criterion(on_centres):
    cells, Xrows, yrows = on_centres
    basis = TensorBasis(RANGES, 5)
    lam = [1.0, 10.0, 100.0]
    f_cells = fit_binomial(GridDesign(basis, cells.centres), cells.k, cells.m, basis, lam)
    f_rows = fit_binomial(RowDesign(basis, Xrows), yrows, np.ones_like(yrows), basis, lam)
    np.testing.assert_allclose(f_cells.beta, f_rows.beta, atol=1e-7)
    assert f_cells.edf == pytest.approx(f_rows.edf, rel=1e-8)
    # Row-level deviance and UBRE are reproduced from cells exactly (up to round-off).
    assert f_cells.deviance_rows == pytest.approx(f_rows.deviance_rows, rel=1e-10)
    assert f_cells.criterion == pytest.approx(f_rows.criterion, rel=1e-9, abs=1e-12)


def test_reml_score_same_on_rows_and_cells_and_is_the_laplace_formula(on_centres):
    cells, Xrows, yrows = on_centres
    basis = TensorBasis(RANGES, 5)
    lam = [1.0, 10.0, 100.0]
    f_cells = fit_binomial(GridDesign(basis, cells.centres), cells.k, cells.m, basis, lam,
                           criterion="reml")
    f_rows = fit_binomial(RowDesign(basis, Xrows), yrows, np.ones_like(yrows), basis, lam,
                          criterion="reml")
    assert f_cells.criterion == pytest.approx(f_rows.criterion, rel=1e-9)
    assert f_cells.scores["ubre"] == pytest.approx(f_rows.scores["ubre"], rel=1e-9, abs=1e-12)
    # ½D + ½β'Sβ + ½log|X'WX + S| − ½log|S|₊, recomputed densely (eigenvalues of S itself)
    S = basis.penalty(lam) - np.sqrt(np.finfo(float).eps) * np.eye(basis.n_coefs)
    ev = np.linalg.eigvalsh(S)
    H = np.linalg.inv(f_rows.cov)
    want = (0.5 * (f_rows.deviance_rows + f_rows.beta @ S @ f_rows.beta)
            + 0.5 * np.linalg.slogdet(H)[1] - 0.5 * np.sum(np.log(ev[ev > 1e-8 * ev.max()])))
    assert f_rows.criterion == pytest.approx(want, rel=1e-8)
    assert (ev <= 1e-8 * ev.max()).sum() == 8  # the tensor-linear null space


def test_pygam_ubre_is_not_representation_invariant_but_ours_is(on_centres):
    # Why we do not use pygam's UBRE: on the same data it differs between rows and cells.
    cells, Xrows, yrows = on_centres
    use = cells.m > 0
    Xc, y, w = cells.points[use], cells.k[use] / cells.m[use], cells.m[use]
    kw = dict(fit_intercept=False, tol=1e-10, max_iter=200)
    g_rows = LogisticGAM(te(0, 1, 2, n_splines=5, lam=1.0), **kw).fit(Xrows, yrows)
    g_cells = LogisticGAM(te(0, 1, 2, n_splines=5, lam=1.0), **kw).fit(Xc, y, weights=w)
    np.testing.assert_allclose(g_rows.coef_, g_cells.coef_, atol=1e-6)
    u_rows, u_cells = g_rows.statistics_["UBRE"], g_cells.statistics_["UBRE"]
    assert abs(u_rows - u_cells) > 0.01 * abs(u_rows)


def test_lambda_selection_identical_on_rows_and_cells(on_centres):
    cells, Xrows, yrows = on_centres
    basis = TensorBasis(RANGES, 5)
    grid, rows = GridDesign(basis, cells.centres), RowDesign(basis, Xrows)
    ones = np.ones_like(yrows)
    best_c, _ = select_lambda(
        lambda l, b0: fit_binomial(grid, cells.k, cells.m, basis, l, beta0=b0), 3
    )
    best_r, _ = select_lambda(lambda l, b0: fit_binomial(rows, yrows, ones, basis, l, beta0=b0), 3)
    # Same criterion values at every λ -> the same search path and the same choice.
    np.testing.assert_allclose(np.log10(best_c.lam), np.log10(best_r.lam), atol=1e-6)
    assert best_c.criterion == pytest.approx(best_r.criterion, rel=1e-9)


def test_gaussian_cell_means_equal_row_fit():
    rng = np.random.default_rng(3)
    basis = TensorBasis(RANGES, 5)
    axes = [np.linspace(lo, hi, 6) for lo, hi in RANGES]
    pts = np.column_stack([a.ravel() for a in np.meshgrid(*axes, indexing="ij")])
    n_obs = rng.integers(0, 5, len(pts)).astype(float)
    idx = np.repeat(np.arange(len(pts)), n_obs.astype(int))
    y = 30 + 0.03 * pts[idx, 1] + rng.normal(0, 3, len(idx))
    s1 = np.bincount(idx, weights=y, minlength=len(pts))
    ybar = np.divide(s1, n_obs, out=np.zeros_like(s1), where=n_obs > 0)
    ss = float(np.sum((y - ybar[idx]) ** 2))
    lam = [1.0, 2.0, 3.0]
    fc = fit_gaussian(GridDesign(basis, axes), ybar, n_obs, ss, basis, lam)
    fr = fit_gaussian(RowDesign(basis, pts[idx]), y, np.ones_like(y), 0.0, basis, lam)
    np.testing.assert_allclose(fc.beta, fr.beta, atol=1e-8)
    assert fc.criterion == pytest.approx(fr.criterion, rel=1e-9)


def test_binned_agrees_with_unbinned_on_continuous_rows():
    # Rows at their own (continuous) strategies vs pooled on the production 40³ grid at
    # the binned fit's λ. Binning rounds a strategy by ≤ half a cell, which flattens the
    # peak a little (second order in the cell width). Bound: |Δp| ≤ 0.25 of the 95 %
    # half-width everywhere on a 15³ grid (measured ≈ 0.1 at fixed λ: 0.003 in p).
    n = 15_000
    cols = synthetic_columns(n, seed=5, surface=Surface(p_max=0.6))
    X = np.column_stack([cols["N"], cols["altitude"], cols["distance"]])
    data = ScenarioData({}, X, cols["catch"], None, RANGES, "test")
    cells = bin_rows(data, 40)
    basis = TensorBasis(RANGES, 8)
    grid = GridDesign(basis, cells.centres)
    best, _ = select_lambda(
        lambda l, b0: fit_binomial(grid, cells.k, cells.m, basis, l, beta0=b0), 3, max_evals=10
    )
    y = cols["catch"].astype(float)
    f_rows = fit_binomial(RowDesign(basis, X), y, np.ones(n), basis, best.lam)
    axes = [np.linspace(lo, hi, 15) for lo, hi in RANGES]
    pts = np.column_stack([a.ravel() for a in np.meshgrid(*axes, indexing="ij")])
    M = basis.matrix(pts)
    p_c, lo, hi = predict_interval(M, best, logit=True)
    p_r = predict_interval(M, f_rows, logit=True)[0]
    assert np.max(np.abs(p_c - p_r) / ((hi - lo) / 2)) < 0.25
    assert np.argmax(p_c) == np.argmax(p_r)
    assert best.edf == pytest.approx(f_rows.edf, rel=0.05)
