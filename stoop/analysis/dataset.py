"""The analysis' view of a results directory: scenarios grouped by label, binned rows.

Files are found and read through the one reader, `stoop.store.open_results` (layout,
format version and labels from stoop.schema and stoop.store); this module only picks
the analysis columns, drops error rows and pools rows into cells.
"""

from __future__ import annotations

import os
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np
import pyarrow.compute as pc

from stoop.errors import DataError
from stoop.schema import decode_config
from stoop.store import DataFile, Results, file_columns, open_results, read_file

#: The strategy axes in model order (MODEL §8).
AXES = ("N", "altitude", "distance")
#: Columns the catch model cannot do without.
REQUIRED_COLUMNS = (*AXES, "catch")
#: Falcon speed at the closest approach: the paper's "speed at intercept" for catches.
SPEED_COLUMN = "falcon_speed_at_min"
#: The partition key of an adaptive sweep's rounds (stoop.adaptive).
ROUND_KEY = "round"
#: What `scan_dataset` returns (the reader's `Results`).
Dataset = Results


def scenario_name(labels: dict[str, str]) -> str:
    """How messages name a scenario: ``quick (prey=smooth, tau=0.05)``, the `scenario` label
    once and the other labels after it; ``prey=smooth, tau=0.05`` without one."""
    rest = ", ".join(f"{k}={v}" for k, v in labels.items() if k != "scenario")
    if "scenario" in labels:
        return f"{labels['scenario']}" + (f" ({rest})" if rest else "")
    return rest or "(all rows)"


@dataclass
class ScenarioData:
    """The rows of one scenario that the analysis needs, as float arrays."""

    labels: dict[str, str]
    X: np.ndarray  # (n, 3): N, altitude, distance
    catch: np.ndarray  # bool (n,)
    speed: np.ndarray | None  # falcon speed at closest approach (n,), or None
    ranges: list[tuple[float, float]]
    ranges_source: str
    n_error: int = 0
    warnings: list[str] = field(default_factory=list)
    #: The resolved config the rows were run with (from the files), when known.
    config: dict | None = None

    @property
    def n_rows(self) -> int:
        return int(len(self.catch))

    @property
    def n_catch(self) -> int:
        return int(self.catch.sum())


@dataclass
class Cells:
    """Rows pooled on a regular grid: counts per cell, cells in C order over the centres."""

    centres: list[np.ndarray]  # per axis, the cell centres
    k: np.ndarray  # catches per cell (flat, C order: N slowest)
    m: np.ndarray  # rows per cell
    speed_mean: np.ndarray  # mean catch speed (0 where there is none)
    k_speed: np.ndarray  # catches with a finite speed, the speed model's weights
    speed_ss: float  # within-cell sum of squares of catch speeds, all cells
    n_rows: int

    @property
    def points(self) -> np.ndarray:
        """(cells, 3) centre coordinates in the same order as ``k`` and ``m``."""
        g = np.meshgrid(*self.centres, indexing="ij")
        return np.column_stack([a.ravel() for a in g])


def scan_dataset(root: str | os.PathLike) -> Results:
    """The finished Parquet files under ``root`` and their labels (`stoop.store.open_results`)."""
    return open_results(root)


def group_files(ds: Dataset, by: Sequence[str] | None = None) -> dict[tuple, list[DataFile]]:
    """Group the files into scenarios by all partition labels, or by the ``by`` subset.

    Parameters
    ----------
    ds : Dataset
    by : sequence of str, optional
        Partition keys to group by; files that differ only in other keys are pooled.

    Returns
    -------
    dict
        ``((key, value), ...) -> files``, in sorted label order.

    Raises
    ------
    DataError
        If a key in ``by`` is not a partition key of the dataset.
    """
    # the rounds of an adaptive sweep are one scenario (stoop.adaptive): pooled by default
    keys = [k for k in ds.label_keys if k != ROUND_KEY] if not by else list(by)
    unknown = [k for k in keys if k not in ds.label_keys]
    if unknown:
        raise DataError(
            f"--by {','.join(keys)}: {', '.join(map(repr, unknown))} not a partition key; "
            f"allowed: {', '.join(ds.label_keys) or '(dataset has no partition keys)'}"
        )
    groups: dict[tuple, list[DataFile]] = {}
    for f in ds.files:
        d = dict(f.labels)
        groups.setdefault(tuple((k, d[k]) for k in keys), []).append(f)
    return dict(sorted(groups.items()))


def _config_ranges(meta: dict | None) -> list[tuple[float, float]] | None:
    try:
        sampling = (decode_config(meta) or {})["sampling"]
        ranges = [(float(sampling[a][0]), float(sampling[a][1])) for a in AXES]
    except (ValueError, KeyError, TypeError, IndexError):
        return None  # metadata is optional: fall back to the data's own range
    return ranges if all(lo < hi for lo, hi in ranges) else None


def load_scenario(labels: dict[str, str], files: Sequence[DataFile]) -> ScenarioData:
    """Read the analysis columns of one scenario's files.

    Rows with outcome ``error`` (non-finite state, MODEL §8) and rows with non-finite
    strategy values are dropped with a warning: they are not attack outcomes.

    Parameters
    ----------
    labels : dict
        The scenario's labels (for messages).
    files : sequence of DataFile

    Returns
    -------
    ScenarioData

    Raises
    ------
    DataError
        On an unreadable file, a missing required column, or no usable rows.
    """
    warnings: list[str] = []
    cols_x, cols_c, cols_s = [], [], []
    have_speed = True
    n_error = 0
    ranges = None
    config = None
    for f in files:
        names, meta = file_columns(f.path)
        missing = [c for c in REQUIRED_COLUMNS if c not in names]
        if missing:
            raise DataError(
                f"{f.path}: missing column(s) {', '.join(missing)}; "
                f"required: {', '.join(REQUIRED_COLUMNS)}"
            )
        have_speed = have_speed and SPEED_COLUMN in names
        ranges = ranges or _config_ranges(meta)
        if config is None and meta:
            config = decode_config(meta)
        want = [*REQUIRED_COLUMNS, *([SPEED_COLUMN] if SPEED_COLUMN in names else [])]
        if "outcome" in names:
            want.append("outcome")
        table = read_file(f.path, want)
        if "outcome" in names:
            is_err = pc.fill_null(pc.equal(pc.cast(table["outcome"], "string"), "error"), False)
            n_err_file = int(pc.sum(is_err).as_py() or 0)
            if n_err_file:
                n_error += n_err_file
                table = table.filter(pc.invert(is_err))
        X = np.column_stack([table[a].to_numpy(zero_copy_only=False) for a in AXES])
        cols_x.append(X.astype(float, copy=False))
        cols_c.append(np.asarray(table["catch"].to_numpy(zero_copy_only=False), dtype=bool))
        if SPEED_COLUMN in names:
            cols_s.append(table[SPEED_COLUMN].to_numpy(zero_copy_only=False).astype(float))
    X = np.concatenate(cols_x)
    catch = np.concatenate(cols_c)
    speed = np.concatenate(cols_s) if have_speed else None
    name = scenario_name(labels)
    if n_error:
        warnings.append(f"scenario {name}: dropped {n_error} row(s) with outcome 'error'")
    finite = np.isfinite(X).all(axis=1)
    if not finite.all():
        warnings.append(
            f"scenario {name}: dropped {int((~finite).sum())} row(s) with non-finite N/h/d")
        X, catch = X[finite], catch[finite]
        speed = None if speed is None else speed[finite]
    if not have_speed:
        warnings.append(
            f"scenario {name}: no column {SPEED_COLUMN!r}; intercept speed and Fig 5 are skipped"
        )
    if len(catch) == 0:
        raise DataError(f"scenario {name}: no usable rows")
    source = "stoop.config metadata"
    if ranges is None:
        ranges = [(float(X[:, i].min()), float(X[:, i].max())) for i in range(3)]
        source = "data min/max"
        for a, (lo, hi) in zip(AXES, ranges, strict=True):
            if not hi > lo:
                raise DataError(
                    f"scenario {name}: column {a!r} takes the single value {lo}; "
                    "a catch surface needs a range of strategies"
                )
    return ScenarioData(labels, X, catch, speed, ranges, source, n_error, warnings, config)


def bin_rows(data: ScenarioData, bins: int) -> Cells:
    """Pool rows into a regular ``bins³`` grid over the axis ranges.

    Each row is counted at its cell's centre: that keeps the design a Kronecker product
    of marginal bases (see ``gam.GridDesign``); the price is rounding each strategy by at
    most half a cell, measured in docs/analysis.md.

    Parameters
    ----------
    data : ScenarioData
    bins : int
        Cells per axis.

    Returns
    -------
    Cells
    """
    lo = np.array([r[0] for r in data.ranges])
    hi = np.array([r[1] for r in data.ranges])
    idx = np.floor((data.X - lo) / (hi - lo) * bins).astype(np.int64)
    np.clip(idx, 0, bins - 1, out=idx)  # hi itself and metadata-range stragglers
    flat = (idx[:, 0] * bins + idx[:, 1]) * bins + idx[:, 2]
    c = bins**3
    m = np.bincount(flat, minlength=c).astype(float)
    k = np.bincount(flat, weights=data.catch, minlength=c)
    speed_mean = np.zeros(c)
    ss = 0.0
    k_speed = k
    if data.speed is not None:
        sc = data.catch & np.isfinite(data.speed)
        s = np.where(sc, data.speed, 0.0)
        k_speed = np.bincount(flat, weights=sc, minlength=c)
        s1 = np.bincount(flat, weights=s, minlength=c)
        s2 = np.bincount(flat, weights=s * s, minlength=c)
        np.divide(s1, k_speed, out=speed_mean, where=k_speed > 0)
        ss = max(float(np.sum(s2 - k_speed * speed_mean**2)), 0.0)
    width = (hi - lo) / bins
    centres = [lo[i] + width[i] * (np.arange(bins) + 0.5) for i in range(3)]
    return Cells(centres, k, m, speed_mean, k_speed, ss, data.n_rows)


def data_from_results(
    rows: np.ndarray, ranges: Sequence[tuple[float, float]], labels: dict[str, str]
) -> ScenarioData:
    """ScenarioData of in-memory RESULT_DTYPE rows (e.g. a resample or an index prefix).

    Rows with outcome ``error`` are dropped, as `load_scenario` drops them.
    """
    from stoop.codes import CATCH, ERROR

    ok = rows["outcome"] != ERROR
    X = np.column_stack([rows[a][ok] for a in AXES]).astype(float)
    return ScenarioData(labels, X, rows["outcome"][ok] == CATCH,
                        rows["falcon_speed_at_min"][ok].astype(float), list(ranges),
                        "config", int((~ok).sum()))
