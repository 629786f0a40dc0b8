"""The one reader of a results tree: `open_results` (`stoop analyze`, `stoop info`,
`stoop reproduce`, a notebook) and `prefix_rows`.

The file layout comes from stoop.schema, and it refuses unknown format versions. A
directory written by a kernel that stoop.compat records as proven equivalent to this one
is read with a one-line note naming both (`stoop.store.identity.kernel_status`).
"""

from __future__ import annotations

import json
import os
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import pyarrow as pa
import pyarrow.parquet as pq

from stoop.errors import DataError
from stoop.plan import chunk_of
from stoop.schema import COLUMNS, FORMAT_VERSION, arrow_schema, check_format
from stoop.store.writer import MANIFEST_FILE, SCENARIO_FILE, ParquetStore


def find_scenarios(root: str | Path) -> list[ParquetStore]:
    """Every scenario directory (holding a `_scenario.json`) under `root`, sorted."""
    root = Path(root)
    if not root.is_dir():
        raise DataError(f"{root}: no such directory")
    found = []
    for dirpath, dirnames, filenames in os.walk(root):
        dirnames.sort()
        if SCENARIO_FILE in filenames:
            found.append(ParquetStore(dirpath))
    return found


@dataclass(frozen=True)
class DataFile:
    """One finished Parquet chunk and the labels its directory path carries."""

    path: Path
    labels: tuple[tuple[str, str], ...]


@dataclass
class ScenarioDir:
    """A scenario directory (one with a `_scenario.json`) as the reader found it."""

    directory: Path
    labels: dict[str, str]
    identity: dict[str, Any]
    finished: list[int]
    missing: list[int]
    manifest: dict[str, Any] | None
    kernel: dict[str, Any]
    #: `ParquetStore.describe()` of the directory (what `stoop info` shows).
    description: dict[str, Any] = field(default_factory=dict)

    @property
    def complete(self) -> bool:
        """Every chunk of the plan is there."""
        return not self.missing

    @property
    def rows(self) -> int:
        """Engagements in the finished chunks."""
        ident = self.identity
        return sum(chunk_of(c, ident["n"], ident["chunk"]).size for c in self.finished)

    def provenance(self) -> list[dict[str, Any]]:
        """The footer provenance of every finished chunk, in chunk order (no row data)."""
        st = ParquetStore(self.directory)
        st.identity = self.identity
        return [st.read_provenance(c) for c in self.finished]


@dataclass
class Results:
    """What `open_results` found under a results directory.

    Attributes
    ----------
    root : Path
    files : list of DataFile
        Every finished ``*.parquet`` file, in path order, with its ``key=value`` labels.
    label_keys : list of str
        The partition keys (the same for every file).
    temporary : list of Path
        Files and directories being written (``.*``, ``*.tmp``, ``_temporary``); never
        ``_scenario.json``, ``_manifest.json`` or ``_quarantine/``.
    scenarios : list of ScenarioDir
        The stoop scenario directories among them (files without a `_scenario.json`
        above them are foreign Parquet: read, format-checked if they carry stoop metadata).
    warnings, notes : list of str
        Problems worth a warning; facts worth a line (an equivalent kernel).
    """

    root: Path
    files: list[DataFile]
    label_keys: list[str]
    temporary: list[Path]
    scenarios: list[ScenarioDir] = field(default_factory=list)
    warnings: list[str] = field(default_factory=list)
    notes: list[str] = field(default_factory=list)

    def read(self, columns: Sequence[str] | None = None,
             files: Sequence[DataFile] | None = None) -> pa.Table:
        """The rows of `files` (default all) as one table, refusing unknown formats."""
        tables = [read_file(f.path, columns) for f in (self.files if files is None else files)]
        if not tables:
            return arrow_schema().empty_table().select(list(columns or COLUMNS))
        return pa.concat_tables(tables)


def file_columns(path: Path) -> tuple[set[str], dict[bytes, bytes] | None]:
    """Column names and key-value metadata of a results file (its footer only)."""
    try:
        sch = pq.read_schema(path)
    except Exception as exc:  # pyarrow raises several types for a damaged file
        raise DataError(f"{path}: cannot read as Parquet ({exc})") from None
    check_format(sch.metadata, str(path))
    return set(sch.names), sch.metadata


def read_file(path: Path, columns: Sequence[str] | None = None) -> pa.Table:
    """One results file's columns, without metadata; DataError if unreadable or unknown."""
    try:
        pf = pq.ParquetFile(path)
    except Exception as exc:  # pyarrow raises several types for a damaged file
        raise DataError(f"{path}: cannot read as Parquet ({exc})") from None
    check_format(pf.schema_arrow.metadata, str(path))
    names = set(pf.schema_arrow.names)
    missing = [c for c in columns or () if c not in names]
    if missing:
        raise DataError(f"{path}: missing column(s) {', '.join(missing)}")
    try:
        table = pf.read(columns=list(columns) if columns is not None else None)
    except Exception as exc:
        raise DataError(f"{path}: cannot read columns ({exc})") from None
    return table.replace_schema_metadata(None)


#: Names a writer is still working on: hidden files (a chunk or JSON file before its
#: atomic rename), ``*.tmp``, and Hadoop/Spark's ``_temporary`` directory.
def _is_temporary(name: str) -> bool:
    return name.endswith(".tmp") or name.startswith(".") or name == "_temporary"


#: Names that are not data but no sign of a running writer either: stoop's own
#: ``_scenario.json``, ``_manifest.json``, ``_quarantine/``, and other tools' ``_SUCCESS``,
#: ``_common_metadata`` (pyarrow skips every ``_*`` name too).
def _is_metadata(name: str) -> bool:
    return name.startswith("_") and not _is_temporary(name)


def _parse_labels(rel_dir: Path, where: Path) -> tuple[tuple[str, str], ...]:
    labels = []
    for part in rel_dir.parts:
        if "=" not in part:
            raise DataError(
                f"{where}: directory level {part!r} is not a Hive partition "
                "'key=value'; expected DIR/scenario=<name>/prey=<...>/.../chunk-*.parquet"
            )
        key, value = part.split("=", 1)
        labels.append((key, value))
    return tuple(labels)


def open_results(root: str | os.PathLike, require_files: bool = True,
                 verify: bool = True) -> Results:
    """Open a results directory: the one reader behind `analyze`, `info` and `reproduce`.

    Walks ``root`` for finished Parquet files (``key=value`` directory levels are labels;
    ``.*`` and ``*.tmp`` are a writer's scratch space, warned about; ``_*`` names are
    metadata such as ``_manifest.json``, skipped silently), checks every stoop
    scenario directory (identity, chunk footers, format version) and records how its
    kernel relates to this one.

    Parameters
    ----------
    root : path
        A results directory written by ``stoop sweep`` (any level), or any Hive-partitioned
        Parquet dataset with the analysis columns.

    require_files : bool
        Refuse a tree without finished Parquet files (the analysis); False for `info`,
        which also describes scenario directories whose first chunk is still running.
    verify : bool
        Check every chunk's contents against its checksum (reads every page once); a
        failing chunk is left out with a warning naming it and counts as missing. False
        reads the footers only (`stoop info --quick`).

    Returns
    -------
    Results

    Raises
    ------
    DataError
        If ``root`` is missing, not a directory, empty, holds no finished Parquet file,
        its files disagree on the partition keys, or a file has an unknown format.
    """
    root = Path(root)
    if not root.exists():
        raise DataError(f"results directory {str(root)!r} does not exist")
    if not root.is_dir():
        raise DataError(f"results directory {str(root)!r} is not a directory")
    files: list[DataFile] = []
    temporary: list[Path] = []
    scenarios: list[ScenarioDir] = []
    notes: list[str] = []
    for dirpath, dirnames, filenames in os.walk(root):
        # hidden directories are a writer's scratch space; _* ones (_quarantine) are not data
        temporary.extend(Path(dirpath, d) for d in dirnames if _is_temporary(d))
        dirnames[:] = sorted(d for d in dirnames if not (_is_temporary(d) or _is_metadata(d)))
        rel = Path(dirpath).relative_to(root)
        if SCENARIO_FILE in filenames:
            sd = _scenario_dir(Path(dirpath), dict(_parse_labels(rel, Path(dirpath))), verify)
            scenarios.append(sd)
            if sd.kernel["note"] and sd.kernel["note"] not in notes:
                notes.append(sd.kernel["note"])
        for name in sorted(filenames):
            path = Path(dirpath, name)
            if _is_temporary(name):
                temporary.append(path)
            elif _is_metadata(name):
                continue
            elif name.endswith(".parquet"):
                files.append(DataFile(path, _parse_labels(rel, path)))
    damaged_warnings = []
    for sd in scenarios:
        for d in sd.description.get("damaged", []):
            files = [f for f in files if str(f.path) != d["path"]]
            damaged_warnings.append(
                f"skipped damaged chunk {d['path']} ({d['reason']}); `stoop info` lists it "
                "and rerunning the sweep moves it to _quarantine/ and recomputes it"
            )
    if not files and not require_files:
        return Results(root, files, [], temporary, scenarios, damaged_warnings, notes)
    if not files and not temporary and not any(root.iterdir()):
        raise DataError(f"results directory {str(root)!r} is empty")
    if not files:
        if temporary:
            raise DataError(
                f"results directory {str(root)!r} has no finished Parquet file, only "
                f"{len(temporary)} temporary file(s) such as {temporary[0].name!r}: "
                "is a sweep still writing it?"
            )
        raise DataError(
            f"results directory {str(root)!r} holds no Parquet files (*.parquet); "
            "expected DIR/scenario=<name>/.../chunk-*.parquet"
        )
    keysets = {tuple(k for k, _ in f.labels) for f in files}
    if len(keysets) > 1:
        shown = ", ".join("/".join(ks) or "(none)" for ks in sorted(keysets))
        raise DataError(
            f"results directory {str(root)!r}: files disagree on partition keys ({shown}); "
            "every chunk must sit at the same depth of key=value directories"
        )
    res = Results(root, files, list(next(iter(keysets))), temporary, scenarios,
                  damaged_warnings, notes)
    if temporary:
        res.warnings.append(
            f"{len(temporary)} temporary file(s) in {str(root)!r} (e.g. "
            f"{temporary[0].name!r}): a sweep may still be running; analysing the "
            f"{len(files)} finished file(s) only"
        )
    return res


def _scenario_dir(directory: Path, labels: dict[str, str], verify: bool = True) -> ScenarioDir:
    st = ParquetStore(directory)
    ident = st.read_identity()
    assert ident is not None
    if ident.get("format") is None:  # a damaged or foreign file, not another version
        raise DataError(
            f"{directory / SCENARIO_FILE}: damaged: it records no results format (this stoop "
            f"reads format {FORMAT_VERSION}); restore it or rerun the sweep into another --out"
        )
    if ident.get("format") != FORMAT_VERSION:
        raise DataError(
            f"{directory / SCENARIO_FILE}: results format {ident.get('format')!r}, this stoop "
            f"reads format {FORMAT_VERSION}"
        )
    desc = st.describe(verify)  # checks every footer against the plan (and the contents)
    done = desc["finished"]
    manifest = None
    if (directory / MANIFEST_FILE).is_file():
        try:
            manifest = json.loads((directory / MANIFEST_FILE).read_text())
        except (OSError, json.JSONDecodeError) as exc:
            raise DataError(f"{directory / MANIFEST_FILE}: unreadable ({exc})") from None
    return ScenarioDir(directory, labels, ident, done, desc["missing"], manifest, desc["kernel"],
                       desc)


def prefix_rows(root: str | os.PathLike, n: int) -> tuple[Any, dict[str, Any], float]:
    """Engagements 0..n-1 of the one scenario directory under `root`, in index order.

    Returns (RESULT_DTYPE rows with outcome codes, the scenario's identity, the compute
    seconds behind those rows: chunk footers' wall_s, pro rata within a chunk). For pairing
    a finished sweep with another run of the same strategies and seeds.

    Raises
    ------
    DataError
        If `root` holds not exactly one scenario, or not every index below n.
    """
    import numpy as np

    from stoop.codes import OUTCOME_CODES
    from stoop.schema import RESULT_DTYPE

    res = open_results(root)
    if len(res.scenarios) != 1:
        raise DataError(f"{root}: {len(res.scenarios)} scenario directories; expected one")
    sd = res.scenarios[0]
    t = res.read()
    idx = t["index"].to_numpy()
    keep = np.flatnonzero(idx < n)
    keep = keep[np.argsort(idx[keep])]
    if not np.array_equal(idx[keep], np.arange(n)):
        raise DataError(f"{root}: only {len(keep)} of engagements 0..{n - 1} are there")
    out = np.empty(n, RESULT_DTYPE)
    for name in RESULT_DTYPE.names:
        if name == "outcome":
            col = np.array([OUTCOME_CODES[x] for x in t[name].to_pylist()], np.int8)
        else:
            col = np.asarray(t[name].to_numpy(zero_copy_only=False))
        out[name] = col[keep]
    wall = 0.0
    for p in sd.provenance():
        a, b = int(p["index_start"]), int(p["index_stop"])
        wall += float(p.get("wall_s", 0.0)) * min(1.0, max(0.0, (n - a) / (b - a)))
    return out, sd.identity, wall
