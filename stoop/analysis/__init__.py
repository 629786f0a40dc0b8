"""Analysis of sweep results: binned logit te-GAMs, optima (Table 1, Figs 4-6), plots.

The entry point is :func:`analyze_path`; the CLI (`stoop analyze`) only renders its result.
"""

from __future__ import annotations

import os
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path

from stoop.analysis.dataset import ROUND_KEY, group_files, load_scenario, scan_dataset
from stoop.analysis.gam import single_threaded_blas
from stoop.analysis.optima import ScenarioResult, Settings, analyze_scenario
from stoop.errors import DataError

__all__ = ["AnalysisRun", "Settings", "analyze_path"]


@dataclass
class AnalysisRun:
    """Results of every scenario of a dataset, plus dataset-level warnings."""

    root: Path
    by: list[str]
    settings: Settings
    scenarios: list[ScenarioResult]
    warnings: list[str] = field(default_factory=list)
    #: Lines about what was accepted, e.g. a proven-equivalent kernel (stoop.compat).
    notes: list[str] = field(default_factory=list)


def analyze_path(
    root: str | os.PathLike, by: Sequence[str] | None = None, settings: Settings | None = None
) -> AnalysisRun:
    """Read a results directory and analyse each scenario.

    Parameters
    ----------
    root : path
        Hive-partitioned Parquet results of ``stoop sweep``.
    by : sequence of str, optional
        Partition keys that define a scenario (default: all of them).
    settings : Settings, optional
        Resolution; default ``Settings()``.

    Returns
    -------
    AnalysisRun

    Raises
    ------
    DataError
        For an unusable directory or file (missing, empty, no Parquet, missing columns),
        or when no scenario has both catches and misses. A scenario without catches (or
        without misses) among others that are fine is skipped with a warning.
    """
    settings = Settings() if settings is None else settings
    ds = scan_dataset(root)
    groups = group_files(ds, by)
    warnings = list(ds.warnings)
    results: list[ScenarioResult] = []
    skipped: list[str] = []
    for key, files in groups.items():
        data = load_scenario(dict(key), files)  # file problems are fatal: exit 2
        try:
            with single_threaded_blas():
                results.append(analyze_scenario(data, settings))
        except DataError as exc:
            skipped.append(str(exc))
    if not results:
        raise DataError("; ".join(skipped))
    warnings.extend(f"skipped {s}" for s in skipped)
    keys = list(by) if by else [k for k in ds.label_keys if k != ROUND_KEY]
    return AnalysisRun(Path(root), keys, settings, results, warnings, list(ds.notes))
