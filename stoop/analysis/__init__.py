"""Analysis of sweep results: binned logit te-GAMs, optima (Table 1, Figs 4-6), plots.

The entry point is :func:`analyze_path`; the CLI (`stoop analyze`) only renders its result.
"""

from __future__ import annotations

import os
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path

from stoop.analysis.dataset import (
    ROUND_KEY,
    Dataset,
    group_files,
    load_scenario,
    scan_dataset,
    scenario_name,
)
from stoop.analysis.gam import single_threaded_blas
from stoop.analysis.optima import ScenarioResult, Settings, analyze_scenario
from stoop.errors import DataError
from stoop.store import DataFile

__all__ = ["AnalysisRun", "Settings", "analyze_path", "completeness"]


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
                r = analyze_scenario(data, settings)
        except DataError as exc:
            skipped.append(str(exc))
            continue
        r.completeness = completeness(ds, files)
        if r.completeness is not None and not r.completeness["complete"]:
            r.warnings.insert(0, incomplete_text(r.labels, r.completeness))
        results.append(r)
    if not results:
        raise DataError("; ".join(skipped))
    warnings.extend(f"skipped {s}" for s in skipped)
    warnings.extend(_empty_scenarios(ds))
    keys = list(by) if by else [k for k in ds.label_keys if k != ROUND_KEY]
    return AnalysisRun(Path(root), keys, settings, results, warnings, list(ds.notes))


def _empty_scenarios(ds: Dataset) -> list[str]:
    """Name each scenario directory that has no finished rows: it has no file to group, so
    without this it would vanish from the output without a word."""
    with_files = {f.path.parent for f in ds.files}
    return [
        f"skipped scenario {scenario_name(sd.labels)}: 0 of {int(sd.identity['n']):,} planned "
        f"engagements finished ({sd.directory}); rerun its sweep to fill it"
        for sd in ds.scenarios if sd.directory not in with_files and not sd.finished
    ]


def completeness(ds: Dataset, files: Sequence[DataFile]) -> dict | None:
    """Planned vs finished engagements of the stoop scenario directories behind `files`.

    Returns ``{"complete", "rows_planned", "rows_finished", "chunks_missing",
    "chunks_planned", "directories"}``, or None when no file lies in a stoop scenario
    directory (foreign Parquet says nothing about what was planned).
    """
    parents = {f.path.parent for f in files}
    dirs = [sd for sd in ds.scenarios if sd.directory in parents]
    if not dirs:
        return None
    planned = sum(int(sd.identity["n"]) for sd in dirs)
    finished = sum(sd.rows for sd in dirs)
    missing = sum(len(sd.missing) for sd in dirs)
    return {
        "complete": missing == 0, "rows_planned": planned, "rows_finished": finished,
        "chunks_missing": missing,
        "chunks_planned": sum(int(sd.identity["n_chunks"]) for sd in dirs),
        "directories": [str(sd.directory) for sd in dirs],
    }


def incomplete_text(labels: dict[str, str], c: dict) -> str:
    """The warning for a scenario whose sweep has not finished."""
    name = scenario_name(labels)
    return (
        f"scenario {name}: incomplete dataset: {c['rows_finished']:,} of "
        f"{c['rows_planned']:,} planned engagements ({c['chunks_missing']} of "
        f"{c['chunks_planned']} chunks missing); the fit uses the finished rows only. "
        "Rerun the sweep's command to finish it (`stoop info` shows what is missing)"
    )
