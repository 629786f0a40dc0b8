"""Adaptive sampling: rounds that put part of their engagements where the optimum lies.

Round 0 is the scenario's own design (uniform over the box, or log-uniform N). After
round r the catch GAM is fitted on rounds 0..r (`stoop.analysis.optima.fit_surface`);
`n_draws` draws of its coefficients from the posterior N(β̂, V) give, each, an argmax
over the covered box. Round r + 1 draws `fraction` of its engagements in a
box around those argmax points (one picked uniformly per engagement) and the rest from
the base design, so the whole surface stays estimated (`stoop.design.Focus`). The run
stops when the 95 % interval of max P (the fitted P at the optimum, as `stoop analyze`
reports it) is narrower than `target_ci` and the draws agree on the optimum, or after
`rounds` rounds. The draws agree when 95 % of their argmax lie within ±`agree` of each
axis range (N in log N) of the fitted optimum, *or* when the posterior median regret of
the fitted optimum is at most `regret`: over the draws, the median of (the draw's best P
over the supported grid points, those whose ±4 cells hold ≥ 30 rows, minus the draw's P
at the fitted optimum). The second form exists because on a flat ridge the argmax draws
spread along it for ever (the location is not identified) while the reported optimum
catches as well as any supported strategy; it bounds the typical, not the worst, draw
(docs/analysis.md has the measurements that chose it).

Every round is a sub-dataset, ``OUT/<partition>/round=r/``, and an ordinary scenario:
its config (seed `round_seed(seed, r)`, the focus points) is a pure function of
(seed, r, config, previous rounds' data) and is recorded in its `_scenario.json`, so a
killed round resumes chunk by chunk from its own record, and a round whose directory
does not yet exist is planned again from the finished rounds, with the same result.
Every row carries its round in a ``round`` column; `stoop analyze` pools the rounds.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable, Iterator
from dataclasses import dataclass, field

import numpy as np
import scipy.linalg as sla
import scipy.sparse as sps
from scipy.special import expit

from stoop.analysis.dataset import ROUND_KEY, ScenarioData, load_scenario
from stoop.analysis.gam import predict_interval, single_threaded_blas
from stoop.analysis.optima import Settings, SurfaceFit, fit_surface, refine
from stoop.analysis.support import supported_points
from stoop.config import Scenario
from stoop.design import Design, Focus, draw
from stoop.errors import ConfigError, DataError
from stoop.store import SCENARIO_FILE, ParquetStore, open_results

#: Seed step between rounds (the SplitMix64 increment): round r runs seed + r·step.
ROUND_SEED_STEP = 0x9E3779B97F4A7C15
#: Share of argmax draws that must lie in the agreement box.
AGREE_SHARE = 0.95


def round_seed(seed: int, r: int) -> int:
    """The seed of round r (round 0: the scenario's own seed)."""
    return (seed + r * ROUND_SEED_STEP) % (2**63)


@dataclass(frozen=True)
class AdaptiveSettings:
    """How an adaptive sweep proceeds; `analysis` is the GAM each round plans from."""

    rounds: int = 6
    target_ci: float = 0.05
    fraction: float = 0.5
    half_width: float = 0.05
    agree: float = 0.05
    regret: float = 0.01
    n_draws: int = 100
    n_grid: int = 31
    analysis: Settings = field(default_factory=Settings)

    def __post_init__(self) -> None:
        if not isinstance(self.rounds, int) or not 1 <= self.rounds <= 1000:
            raise ConfigError("--rounds", self.rounds, "an integer in [1, 1000]")
        if not 0.0 < self.target_ci < 1.0:
            raise ConfigError("--target-ci", self.target_ci, "a width of P in (0, 1)")
        if not 0.0 < self.regret < 1.0:
            raise ConfigError("--regret", self.regret, "a difference of P in (0, 1)")


@dataclass
class Posterior:
    """What the rounds so far say about the optimum."""

    n_rows: int
    x_hat: np.ndarray  # fitted optimum on the grid (strategy coordinates)
    p_hat: float
    p_lo: float  # 95 % interval of P at the fitted optimum, as `stoop analyze` reports it
    p_hi: float
    max_p: np.ndarray  # (K,) max P of each coefficient draw
    argmax: np.ndarray  # (K, 3) argmax of each draw (strategy coordinates)
    agree_share: float  # share of argmax draws within the agreement box
    regret: float  # posterior median regret of x_hat over the supported grid (nan: none)

    @property
    def ci(self) -> tuple[float, float]:
        return self.p_lo, self.p_hi

    @property
    def ci_width(self) -> float:
        lo, hi = self.ci
        return hi - lo

    def converged(self, s: AdaptiveSettings) -> bool:
        agree = self.agree_share >= AGREE_SHARE or self.regret <= s.regret  # nan: False
        return self.ci_width < s.target_ci and agree


def posterior(data: ScenarioData, s: AdaptiveSettings, seed: int) -> Posterior:
    """Fit the catch GAM on `data` and draw `s.n_draws` argmax / max P from its posterior.

    The draws use numpy's PCG64 seeded by `seed`, the fit runs BLAS on one thread: the
    same data give the same draws.
    """
    with single_threaded_blas():
        fs = fit_surface(data, s.analysis)
        axes = fs.grid_axes(s.n_grid)
        B = [fs.basis.marginal(i, a) for i, a in enumerate(axes)]
        ns = fs.basis.n_splines
        L = sla.cholesky(fs.fit.cov, lower=True, check_finite=False)
        z = np.random.default_rng(seed).standard_normal((s.n_draws, fs.basis.n_coefs))
        betas = np.vstack([fs.fit.beta, fs.fit.beta + z @ L.T])  # row 0: the fit itself
        eta = np.einsum("ia,jb,kc,nabc->nijk", *B, betas.reshape(len(betas), *ns),
                        optimize=True).reshape(len(betas), -1)
    idx = np.argmax(eta, axis=1)
    ijk = np.unravel_index(idx, (s.n_grid,) * 3)
    pts = np.column_stack([axes[d][ijk[d]] for d in range(3)])  # model coordinates
    span = np.array([hi - lo for lo, hi in fs.mdata.ranges])
    near = np.all(np.abs(pts[1:] - pts[0]) <= s.agree * span + 1e-12, axis=1)
    p = expit(eta[np.arange(len(eta)), idx])
    # the fitted optimum itself, refined off the grid as `stoop analyze` refines it
    pts[0] = refine(fs.basis, fs.fit.beta, pts[0], fs.box)
    real = fs.scales.inverse(pts)
    Xhat = fs.basis.matrix(pts[:1])
    phat, lo, hi = predict_interval(Xhat, fs.fit, logit=True)
    return Posterior(data.n_rows, real[0], float(phat[0]), float(lo[0]), float(hi[0]), p[1:],
                     real[1:], float(near.mean()),
                     _median_regret(fs, axes, eta[1:], pts[0], Xhat, betas[1:]))


def _median_regret(fs: SurfaceFit, axes: list[np.ndarray], eta: np.ndarray, x_hat: np.ndarray,
                   Xhat: sps.csr_matrix, betas: np.ndarray) -> float:
    """Median over draws of (best P over the supported grid − P at the fitted optimum).

    `eta` (draws, grid) are the draws' linear predictors on the grid `axes`, `x_hat` the
    fitted optimum and `Xhat` its model row, `betas` the draws' coefficients (all model
    coordinates); nan when no grid point, or the optimum itself, is supported.

    Each draw's best is taken only where the rows can check a fit (`supported_points`):
    over the whole box the draws' maxima sit in sparse corners, where the posterior is
    wide, and the statistic never falls (the cliff surface: 0.11 at 18 000 rows while the
    true regret was 0.001).
    """
    grid = np.stack(np.meshgrid(*axes, indexing="ij"), axis=-1).reshape(-1, 3)
    bins = len(fs.cells.centres[0])
    mask = supported_points(fs.cells, fs.mdata.ranges, bins, grid)
    # an optimum the rows cannot check is not agreed on, however its draws compare
    if not mask.any() or not supported_points(fs.cells, fs.mdata.ranges, bins, x_hat[None])[0]:
        return float("nan")
    best = expit(eta[:, mask].max(axis=1))
    at_hat = expit(np.asarray(Xhat @ betas.T).ravel())
    return float(np.median(np.maximum(best - at_hat, 0.0)))


def focus(r: int, base: Scenario, post: Posterior | None, s: AdaptiveSettings) -> Focus:
    """Round r's focus: none for round 0, else around the previous posterior's argmax draws."""
    points = () if post is None else tuple(tuple(map(float, p)) for p in post.argmax)
    return Focus(round=r, base_seed=base.seed, points=points, fraction=s.fraction,
                 half_width=s.half_width, log_N=s.analysis.N_scale == "log")


def round_scenario(base: Scenario, f: Focus) -> Scenario:
    """The ordinary scenario that round `f.round` of `base` runs."""
    design = Design(base.design.N_scale, f)
    return dataclasses.replace(base, seed=round_seed(base.seed, f.round), design=design)


def recorded_round(base: Scenario, r: int) -> Scenario | None:
    """Round r of `base` as its directory records it (a started round), else None.

    Only the recorded plan (the focus) is taken, and only when `base` with that plan has
    the recorded config hash: a directory of another config is planned afresh (and then
    refused by the sweep, or wiped by --fresh), never resumed under the old config.
    """
    probe = round_scenario(base, Focus(round=r, base_seed=base.seed))
    store = ParquetStore(base.out / probe.partition)
    ident = store.read_identity() if (store.dir / SCENARIO_FILE).exists() else None
    if ident is None:
        return None
    try:
        sc = round_scenario(base, Focus.from_table(ident["config"]["sampling"]["adaptive"]))
    except (KeyError, TypeError, ConfigError):
        return None
    return sc if sc.config_hash() == ident.get("config_hash") else None


def rounds_data(base: Scenario, upto: int) -> ScenarioData:
    """The pooled rows of rounds 0..upto (each a finished sub-dataset)."""
    res = open_results(base.out / base.partition)
    files = [f for f in res.files if int(dict(f.labels)[ROUND_KEY]) <= upto]
    return load_scenario({"scenario": base.name}, files)


def plan(base: Scenario, r: int, post: Posterior | None, s: AdaptiveSettings) -> Scenario:
    """Round r: its record if it was started before, else planned from `post`."""
    if base.design.adaptive is not None:
        raise ConfigError("sampling.adaptive", "...", "set by --adaptive, not in a config")
    rec = recorded_round(base, r)
    return rec if rec is not None else round_scenario(base, focus(r, base, post, s))


def check_no_plain_sweep(base: Scenario) -> None:
    """Refuse an output directory whose scenario partition holds a plain (non-adaptive) sweep.

    Its rows would sit beside the rounds' ``round=r/`` directories, so round 0 would run
    the same engagements again and the pooled read would then fail on the mixed depths.
    Not adopted as round 0: round 0's config (and hash) records its `[sampling.adaptive]`
    plan and its own n, so the plain sweep's files would fail the round's resume check.
    """
    d = base.out / base.partition
    if (d / SCENARIO_FILE).exists() or any(d.glob("*.parquet")):
        raise DataError(
            f"results directory '{d}' holds a plain sweep of this scenario; an adaptive sweep "
            "writes its rounds under it and cannot adopt it: use another --out"
        )


def run(
    base: Scenario,
    s: AdaptiveSettings,
    run_round: Callable[[Scenario], bool],
) -> Iterator[tuple[int, Scenario, Posterior]]:
    """Drive the rounds; `run_round(scenario)` runs one to completion (False: stopped).

    Yields (round, its scenario, the posterior after it) and returns after the round that
    converged, after `s.rounds` rounds, or when `run_round` returns False.
    """
    check_no_plain_sweep(base)
    post = None
    for r in range(s.rounds):
        sc = plan(base, r, post, s)
        if not run_round(sc):
            return
        post = posterior(rounds_data(base, r), s, round_seed(base.seed, r + 1))
        yield r, sc, post
        if post.converged(s):
            return


#: An engine without the kernel: (strategies, seed) -> (catch, falcon speed at minimum).
Outcome = Callable[[np.ndarray, int], tuple[np.ndarray, np.ndarray]]


def simulate(base: Scenario, s: AdaptiveSettings, outcome: Outcome, rounds: int | None = None
             ) -> Iterator[tuple[int, ScenarioData, Posterior]]:
    """The same rounds as `run` with `outcome` in place of the kernel and the store (tests,
    benchmarks/bench_adaptive.py): yields (round, pooled rows so far, posterior after it)
    for every round, without stopping early."""
    post, parts = None, []
    for r in range(s.rounds if rounds is None else rounds):
        sc = round_scenario(base, focus(r, base, post, s))
        st = draw(sc.ranges, sc.design, sc.seed, 0, sc.n)
        catch, speed = outcome(st, sc.seed)
        parts.append((np.column_stack([st["N"], st["altitude"], st["distance"]]), catch, speed))
        data = ScenarioData(
            {"scenario": base.name}, np.concatenate([p[0] for p in parts]),
            np.concatenate([p[1] for p in parts]), np.concatenate([p[2] for p in parts]),
            [base.ranges.N, base.ranges.altitude, base.ranges.distance], "config",
        )
        post = posterior(data, s, round_seed(base.seed, r + 1))
        yield r, data, post
