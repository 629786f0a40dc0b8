"""Convergence of the integration in dt (paper Section L, Table 5, Eq 100).

e_dt = (1/k) Σ_n |f_{dt/10}(t_n) - f_dt(t_n)| over the coarse steps t_n = n dt up to
the earliest end of all runs. Runs record every max(dt, 1 ms): for dt < 1 ms the
mean is taken over a 1 ms grid, an unbiased subsample of Eq 100's sum that keeps
memory flat.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, replace

import numpy as np

from stoop.kernel import CATCH, REC_COLUMNS, run_batch, trace
from stoop.model import Integration, Model
from stoop.sampling import Ranges, draw_strategies, strategies_from_arrays
from stoop.stats import paired_difference, wilson

MEASURES = {
    "distance predator to prey (m)": "distance",
    "speed predator (m/s)": "falcon_speed",
    "acceleration predator (m/s²)": "falcon_accel",
    "speed prey (m/s)": "prey_speed",
    "acceleration prey (m/s²)": "prey_accel",
}
# The paper's values of these measures: stoop.paper.TABLE5.
GRID = 1e-3  # s, comparison grid for small dt


def _col(name: str) -> int:
    return REC_COLUMNS.index(name)


def _series(rec: np.ndarray) -> dict[str, np.ndarray]:
    def mag(prefix: str, cols: tuple[str, str, str]) -> np.ndarray:
        return np.linalg.norm(rec[:, [_col(prefix + c) for c in cols]], axis=1)

    xf = rec[:, [_col("falcon_x"), _col("falcon_y"), _col("falcon_z")]]
    xp = rec[:, [_col("prey_x"), _col("prey_y"), _col("prey_z")]]
    return {
        "t": rec[:, 0],
        "distance": np.linalg.norm(xf - xp, axis=1),
        "falcon_speed": mag("falcon_", ("vx", "vy", "vz")),
        "falcon_accel": mag("falcon_", ("ax", "ay", "az")),
        "prey_speed": mag("prey_", ("vx", "vy", "vz")),
        "prey_accel": mag("prey_", ("ax", "ay", "az")),
    }


def _with_dt(model: Model, dt: float) -> Model:
    return replace(model, integration=Integration(dt=dt, t_max=model.integration.t_max))


def convergence_table(
    model: Model,
    dts: tuple[float, ...] = (1e-1, 1e-2, 1e-3, 1e-4, 1e-5),
    N: float = 2.8,
    altitude: float = 800.0,
    distance: float = 600.0,
    azimuth: float = 0.0,
    seed: int = 1,
    catch_n: int = 0,
    horizon: float = float("inf"),
) -> dict[str, dict[float, float]]:
    """e_dt of each Table 5 measure for every dt in `dts` (dt against dt/10).

    `horizon` (s) limits the comparison to t <= horizon as well as to the earliest
    end. With catch_n > 0, also the catch success (%) over catch_n engagements at the
    same geometry with azimuths spread over the circle (same seed for every dt).
    """
    all_dts = sorted(set(dts) | {d / 10 for d in dts}, reverse=True)
    runs = {}
    t_end = horizon
    for dt in all_dts:
        every = max(1, round(GRID / dt))
        res, rec = trace(_with_dt(model, dt), N, altitude, distance, azimuth, seed, 0, every)
        runs[dt] = _series(rec[:-1])  # the last row is the end state, off the grid
        t_end = min(t_end, float(res["t_end"][0]))
    table: dict[str, dict[float, float]] = {m: {} for m in MEASURES}
    for dt in dts:
        coarse, fine = runs[dt], runs[dt / 10]
        step = max(1, round(max(dt, GRID) / max(dt / 10, GRID)))
        fine_on_coarse = {k: v[::step] for k, v in fine.items()}
        k = min(len(coarse["t"]), len(fine_on_coarse["t"]))
        keep = coarse["t"][:k] <= t_end
        for label, key in MEASURES.items():
            diff = np.abs(fine_on_coarse[key][:k] - coarse[key][:k])[keep]
            table[label][dt] = float(diff.mean()) if diff.size else float("nan")
    if catch_n > 0:
        table["catch success (%)"] = {}
        az = np.linspace(0, 2 * np.pi, catch_n, endpoint=False)
        strat = strategies_from_arrays(np.full(catch_n, N), altitude, distance, az)
        rate = {}
        for dt in all_dts:
            r = run_batch(_with_dt(model, dt), strat, seed)
            rate[dt] = 100.0 * float(np.mean(r["outcome"] == CATCH))
        for dt in dts:
            table["catch success (%)"][dt] = abs(rate[dt / 10] - rate[dt])
    return table


#: The dt of the catch-success row (each divides the baseline τ = 0.05 s).
CATCH_DTS = (1e-2, 5e-3, 2e-3, 1e-3, 5e-4, 2e-4, 1e-4)


@dataclass(frozen=True)
class CatchRow:
    """Catch success at one dt on M paired strategies, against the finest dt of the row."""

    dt: float
    m: int
    rate: float
    rate_lo: float
    rate_hi: float
    diff: float  # rate(dt) - rate(finest)
    diff_lo: float
    diff_hi: float
    same_outcome: float  # fraction of engagements with the same outcome as at the finest dt
    steps_mean: float  # steps per engagement
    wall_s: float

    def as_dict(self) -> dict[str, float]:
        """Plain dict (JSON)."""
        return dict(self.__dict__)


def catch_row(
    model: Model,
    m: int,
    seed: int = 1,
    dts: tuple[float, ...] = CATCH_DTS,
    ranges: Ranges | None = None,
    threads: int | None = None,
    finest: np.ndarray | None = None,
    finest_wall_s: float = math.nan,
) -> list[CatchRow]:
    """Table 5's catch-success row as a batch statistic (paper Section L).

    The same `m` strategies, drawn uniformly from `ranges` (default: the paper's box),
    with the same seeds, run at every dt; each dt is compared with the finest one by the
    paired difference of catch rates (McNemar) and the fraction of identical outcomes.
    Single jinking paths do not converge in dt, but the rate the paper optimises does.

    `finest` may give the results at min(dts) already computed (RESULT_DTYPE rows of
    engagements 0..m-1 of this model, seed and ranges, e.g. from a sweep's directory):
    they are used instead of running them again, with `finest_wall_s` as their cost.
    """
    if m < 1:
        raise ValueError(f"m = {m}: must be >= 1")
    strat = draw_strategies(ranges or Ranges(), seed, 0, m)
    runs = {}
    if finest is not None:
        if len(finest) != m or not np.array_equal(finest["index"], strat["index"]):
            raise ValueError("finest: rows must be engagements 0..m-1, in order")
        for k in ("N", "altitude", "distance", "azimuth"):
            if not np.array_equal(finest[k], strat[k]):
                raise ValueError(f"finest: column {k} is not this seed's strategies")
        runs[min(dts)] = (finest, finest_wall_s)
    for dt in sorted(dts):
        if dt in runs:
            continue
        t0 = time.perf_counter()
        r = run_batch(_with_dt(model, dt), strat, seed, threads=threads)
        runs[dt] = (r, time.perf_counter() - t0)
    finest = min(dts)
    ref = runs[finest][0]
    ref_catch = ref["outcome"] == CATCH
    rows = []
    for dt in dts:
        r, wall = runs[dt]
        caught = r["outcome"] == CATCH
        p, lo, hi = wilson(int(caught.sum()), m)
        d, dlo, dhi = paired_difference(caught, ref_catch)
        rows.append(CatchRow(dt, m, p, lo, hi, d, dlo, dhi,
                             float(np.mean(r["outcome"] == ref["outcome"])),
                             float(r["n_steps"].mean()), wall))
    return rows
