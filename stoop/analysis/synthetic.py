"""Synthetic sweep results with a known catch surface, in the sweep's exact file format.

`write_synthetic` writes through `stoop.store.ParquetStore` (identity, chunk footers,
`stoop.schema` layout), so the reader and a resume check treat the files as a sweep's;
only the kernel hash says "synthetic". `metadata=False` writes bare Parquet instead, as
a user's own data would be.

Used by the tests and the benchmark: the true optimum and the true catch probability
there are known in closed form, so a fitted optimum can be scored.
"""

from __future__ import annotations

import hashlib
import json
import os
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pyarrow.parquet as pq

from stoop.codes import OUTCOME_CODES
from stoop.schema import FORMAT_VERSION, RESULT_DTYPE, results_to_table
from stoop.store import ParquetStore

#: The kernel hash recorded for synthetic results (no kernel ran).
SYNTHETIC_KERNEL = "synthetic"

DEFAULT_RANGES = {"N": (1.0, 20.0), "altitude": (-200.0, 1500.0), "distance": (0.0, 800.0)}


@dataclass(frozen=True)
class Surface:
    """``logit p = logit p_max − δ'Aδ`` with δ scaled deviations from the optimum.

    N enters through log N, so the peak is narrow at low N and wide at high N, as in the
    paper's Fig 5. ``A`` is positive definite, so the unique maximum is at
    ``(N0, h0, d0)`` with probability ``p_max``.
    """

    N0: float = 4.0
    h0: float = 600.0
    d0: float = 250.0
    p_max: float = 0.35
    sN: float = 0.6  # in log N
    sh: float = 450.0
    sd: float = 220.0
    coupling: tuple[float, float, float] = (0.25, 0.0, 0.2)  # A_Nh, A_Nd, A_hd

    @property
    def optimum(self) -> tuple[float, float, float]:
        return (self.N0, self.h0, self.d0)

    def probability(self, N: np.ndarray, h: np.ndarray, d: np.ndarray) -> np.ndarray:
        """True catch probability at strategies (N, h, d)."""
        u = (np.log(N) - np.log(self.N0)) / self.sN
        v = (np.asarray(h) - self.h0) / self.sh
        w = (np.asarray(d) - self.d0) / self.sd
        a, b, c = self.coupling
        q = u * u + v * v + w * w + 2 * (a * u * v + b * u * w + c * v * w)
        return 1.0 / (1.0 + np.exp(q - np.log(self.p_max / (1.0 - self.p_max))))

    def intercept_speed(self, N: np.ndarray, h: np.ndarray) -> np.ndarray:
        """Mean falcon speed at intercept (m/s): rises with altitude towards ~95 m/s."""
        return 22.0 + 70.0 * (1.0 - np.exp(-np.clip(h, 0.0, None) / 700.0)) - 0.4 * N


@dataclass(frozen=True)
class CliffSurface:
    """A jinking-like surface: a cliff at ``N_cliff`` and a narrow peak just above it.

    Below the cliff P is ``p_low``; above it ``logit p = logit p_max − u² − v² − w²`` with
    u the deviation from ``N0`` in log N. Every engagement above ``N ≈ 4`` is a poor one,
    as on the real jinking sweeps. The maximum is at ``(N0, h0, d0)`` (``N0 > N_cliff``).
    """

    N_cliff: float = 1.15
    N0: float = 1.4
    h0: float = 900.0
    d0: float = 400.0
    p_max: float = 0.9
    p_low: float = 0.6
    sN: float = 0.2  # in log N
    sh: float = 900.0
    sd: float = 500.0

    @property
    def optimum(self) -> tuple[float, float, float]:
        return (self.N0, self.h0, self.d0)

    def probability(self, N: np.ndarray, h: np.ndarray, d: np.ndarray) -> np.ndarray:
        """True catch probability at strategies (N, h, d)."""
        u = (np.log(N) - np.log(self.N0)) / self.sN
        v = (np.asarray(h) - self.h0) / self.sh
        w = (np.asarray(d) - self.d0) / self.sd
        high = 1.0 / (1.0 + np.exp(u * u + v * v + w * w - np.log(self.p_max / (1 - self.p_max))))
        return np.where(np.asarray(N) < self.N_cliff, self.p_low, high)

    def intercept_speed(self, N: np.ndarray, h: np.ndarray) -> np.ndarray:
        """As `Surface.intercept_speed`."""
        return 22.0 + 70.0 * (1.0 - np.exp(-np.clip(h, 0.0, None) / 700.0)) - 0.4 * N


@dataclass(frozen=True)
class ProfileSurface:
    """A separable surface with gentle, possibly asymmetric interior optima and a cliff.

    ``logit p = logit p_max − qN − qh − qd``, each q a quadratic in the scaled deviation
    from its optimum, with its own scale on each side (``s_lo`` below the optimum, ``s_hi``
    above; ``inf`` is flat: a ridge along that axis). N enters through log N. Below
    ``N_cliff`` (0: no cliff) P is ``p_low``. The maximum is at ``(N0, h0, d0)`` with
    probability ``p_max``; with a flat axis every point of the ridge through it shares it.
    """

    N0: float = 1.4
    sN: tuple[float, float] = (0.25, 0.25)  # in log N
    h0: float = 700.0
    sh: tuple[float, float] = (900.0, 900.0)
    d0: float = 300.0
    sd: tuple[float, float] = (250.0, 600.0)
    p_max: float = 0.85
    N_cliff: float = 0.0
    p_low: float = 0.5

    @property
    def optimum(self) -> tuple[float, float, float]:
        return (self.N0, self.h0, self.d0)

    @staticmethod
    def _q(x: np.ndarray, x0: float, s: tuple[float, float]) -> np.ndarray:
        z = np.asarray(x, dtype=float) - x0
        return (z / np.where(z < 0, s[0], s[1])) ** 2

    def probability(self, N: np.ndarray, h: np.ndarray, d: np.ndarray) -> np.ndarray:
        """True catch probability at strategies (N, h, d)."""
        q = (self._q(np.log(N), np.log(self.N0), self.sN) + self._q(h, self.h0, self.sh)
             + self._q(d, self.d0, self.sd))
        high = 1.0 / (1.0 + np.exp(q - np.log(self.p_max / (1 - self.p_max))))
        return np.where(np.asarray(N) < self.N_cliff, self.p_low, high)

    def intercept_speed(self, N: np.ndarray, h: np.ndarray) -> np.ndarray:
        """As `Surface.intercept_speed`."""
        return 22.0 + 70.0 * (1.0 - np.exp(-np.clip(h, 0.0, None) / 700.0)) - 0.4 * N


#: The held-out shapes of issue 21, each a gentle interior optimum next to a sharp axis.
#: CLIFF_INTERIOR: a cliff just above N = 1, a peak at N = 1.4, an asymmetric peak in
#: distance at 300 m of [0, 800] and a gentle one in altitude at 700 m.
CLIFF_INTERIOR = ProfileSurface(N_cliff=1.1, p_low=0.55)
#: RIDGE: a log-quadratic peak in N at 1.6, a quadratic peak in distance at 350 m, and
#: a flat ridge in altitude (every altitude catches as well).
RIDGE = ProfileSurface(N0=1.6, sN=(0.5, 0.5), sh=(np.inf, np.inf), d0=350.0,
                       sd=(400.0, 400.0), p_max=0.7)


def synthetic_columns(
    n_rows: int,
    seed: int,
    surface: Surface | CliffSurface | ProfileSurface = Surface(),
    ranges: Mapping | None = None,
    start: int = 0,
) -> dict[str, np.ndarray]:
    """Draw ``n_rows`` engagements: uniform strategies, Bernoulli catches from ``surface``.

    Parameters
    ----------
    n_rows : int
    seed : int
    surface : Surface
    ranges : mapping, optional
        ``{"N": (lo, hi), "altitude": ..., "distance": ...}``; default MODEL §8 ranges.
    start : int
        First engagement index.

    Returns
    -------
    dict of column name -> array, the sweep's schema (outcome as strings).
    """
    r = dict(DEFAULT_RANGES if ranges is None else ranges)
    rng = np.random.default_rng(seed)
    N = rng.uniform(*r["N"], n_rows)
    h = rng.uniform(*r["altitude"], n_rows)
    d = rng.uniform(*r["distance"], n_rows)
    catch = rng.random(n_rows) < surface.probability(N, h, d)
    other = np.where(rng.random(n_rows) < 0.5, "near_miss", "timeout")
    outcome = np.where(catch, "catch", other)
    v = surface.intercept_speed(N, h) + rng.normal(0.0, 3.0, n_rows)
    t_end = np.where(catch, rng.uniform(5, 30, n_rows), 40.0)
    return {
        "index": np.arange(start, start + n_rows, dtype=np.int64),
        "N": N,
        "altitude": h,
        "distance": d,
        "azimuth": rng.uniform(0, 2 * np.pi, n_rows),
        "outcome": outcome,
        "catch": catch,
        "t_end": t_end,
        "min_distance": np.where(catch, rng.uniform(0, 0.2, n_rows), rng.uniform(0.2, 50, n_rows)),
        "t_min_distance": t_end * rng.uniform(0.8, 1.0, n_rows),
        "falcon_speed_at_min": v,
        "prey_speed_at_min": rng.normal(11.0, 1.0, n_rows),
        "falcon_max_speed": v + rng.uniform(0, 10, n_rows),
        "n_steps": np.rint(t_end / 1e-4).astype(np.int64),
    }


def _rows(cols: Mapping[str, np.ndarray]) -> np.ndarray:
    """Columns of `synthetic_columns` as RESULT_DTYPE rows (outcome names -> codes)."""
    out = np.empty(len(cols["index"]), RESULT_DTYPE)
    for name in RESULT_DTYPE.names:
        if name == "outcome":
            out[name] = [OUTCOME_CODES[o] for o in cols["outcome"]]
        else:
            out[name] = cols[name]
    return out


def write_synthetic(
    root: str | os.PathLike,
    n_rows: int,
    seed: int = 0,
    labels: Mapping[str, str] | None = None,
    surface: Surface | CliffSurface | ProfileSurface = Surface(),
    chunk_rows: int = 250_000,
    metadata: bool = True,
    ranges: Mapping | None = None,
) -> list[Path]:
    """Write one scenario as ``root/k=v/.../chunk-000000.parquet`` files.

    Parameters
    ----------
    root : path
    n_rows : int
    seed : int
    labels : mapping, optional
        Partition labels in directory order; default the baseline-smooth scenario.
    surface : Surface
    chunk_rows : int
        Rows per file.
    metadata : bool
        Write a stoop results directory (identity, manifest, footers with the config and
        its sampling ranges); False: bare Parquet files with the same columns.
    ranges : mapping, optional
        Sampling ranges; default MODEL §8.

    Returns
    -------
    list of Path
        The files written, in order.
    """
    if labels is None:
        labels = {
            "scenario": "baseline-smooth",
            "prey": "smooth",
            "tau": "0.05",
            "xi": "0.007",
            "chi": "0.0",
        }
    r = dict(DEFAULT_RANGES if ranges is None else ranges)
    d = Path(root).joinpath(*[f"{k}={v}" for k, v in labels.items()])
    d.mkdir(parents=True, exist_ok=True)
    config = {"sampling": {k: list(v) for k, v in r.items()}, "seed": seed}
    n_files = -(-n_rows // chunk_rows)
    store = ParquetStore(d)
    if metadata:
        text = json.dumps(config, sort_keys=True)
        store.open({
            "format": FORMAT_VERSION, "name": labels.get("scenario", "synthetic"),
            "labels": dict(labels), "partition": "/".join(f"{k}={v}" for k, v in labels.items()),
            "n": n_rows, "chunk": chunk_rows, "n_chunks": n_files, "seed": seed,
            "config_hash": hashlib.sha256(text.encode()).hexdigest(),
            "kernel_id": SYNTHETIC_KERNEL, "config": config,
        }, fresh=True)
    paths = []
    for i, start in enumerate(range(0, n_rows, chunk_rows)):
        n = min(chunk_rows, n_rows - start)
        cols = synthetic_columns(n, seed * 1_000_003 + i, surface, r, start)
        table = results_to_table(_rows(cols))
        if metadata:
            prov = {"config_hash": store.identity["config_hash"], "index_start": start,
                    "index_stop": start + n, "kernel_id": SYNTHETIC_KERNEL,
                    "chunk": i}
            path = Path(store.write_chunk(i, table, prov))
        else:
            path = d / f"chunk-{i:06d}.parquet"
            pq.write_table(table, path)
        paths.append(path)
    if metadata:
        store.finalize()
    return paths
