"""Result storage behind a small interface: `ParquetStore` on disk, `MemoryStore` for tests.

On disk one scenario lives in its Hive partition directory::

    OUT/scenario=<name>/prey=<motion>/tau=<tau>/xi=<xi>/chi=<chi>/
        _scenario.json          identity: config, hashes, n, chunking (written first)
        chunk-000000.parquet    one file per finished chunk (the commit record)
        .chunk-000001.<pid>-<token>.tmp a chunk being written (never read; removed on resume)
        _manifest.json          every file, rows and index range (written last, once the
                                dataset is complete)

A chunk is written under a temporary name, fsynced and atomically renamed, so a chunk
file exists only complete. Files starting with "." or "_" are skipped by
`pyarrow.dataset`. Which chunks are finished is read from the file names and checked
against each footer (config hash, index range, rows), never from modification times.
"""

from __future__ import annotations

import json
import os
import re
import secrets
from abc import ABC, abstractmethod
from collections.abc import Iterable, Mapping
from pathlib import Path
from typing import Any

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq

from stoop.errors import DataError
from stoop.kernel import OUTCOMES, UNITS
from stoop.model import ADDED_KEYS, READINGS
from stoop.plan import chunk_of, n_chunks, ranges_text

FORMAT_VERSION = 1
SCENARIO_FILE = "_scenario.json"
MANIFEST_FILE = "_manifest.json"
CHUNK_RE = re.compile(r"^chunk-(\d{6,})\.parquet$")
TMP_RE = re.compile(r"^\.chunk-(\d{6,})\.(\d+)(?:-[0-9a-f]+)?\.tmp$")

#: Column order of a results file (MODEL §8 record).
COLUMNS = (
    "index", "N", "altitude", "distance", "azimuth", "outcome", "catch", "t_end",
    "min_distance", "t_min_distance", "falcon_speed_at_min", "prey_speed_at_min",
    "falcon_max_speed", "n_steps",
)  # fmt: skip
DESCRIPTIONS = {
    "index": "engagement index i in [0, n)",
    "N": "navigation constant",
    "altitude": "initial falcon height above the prey",
    "distance": "initial horizontal distance",
    "azimuth": "initial azimuth of the falcon about the prey",
    "outcome": "catch | near_miss | timeout | error",
    "catch": "outcome == catch",
    "t_end": "time the engagement ended",
    "min_distance": "minimum falcon-prey distance",
    "t_min_distance": "time of the minimum distance",
    "falcon_speed_at_min": "falcon speed at the minimum distance (speed at intercept)",
    "prey_speed_at_min": "prey speed at the minimum distance",
    "falcon_max_speed": "falcon maximum speed",
    "n_steps": "integration steps taken",
}
OUTCOME_TYPE = pa.dictionary(pa.int8(), pa.string())


def _field(name: str, typ: pa.DataType) -> pa.Field:
    return pa.field(
        name, typ, nullable=False,
        metadata={"unit": UNITS.get(name, ""), "description": DESCRIPTIONS[name]},
    )  # fmt: skip


def schema() -> pa.Schema:
    """Arrow schema of a results file, units in the field metadata."""
    types = {"index": pa.int64(), "outcome": OUTCOME_TYPE, "catch": pa.bool_(),
             "n_steps": pa.int64()}  # fmt: skip
    return pa.schema([_field(c, types.get(c, pa.float64())) for c in COLUMNS])


def results_to_table(results: np.ndarray) -> pa.Table:
    """RESULT_DTYPE rows -> an Arrow table of `schema()` (outcome as a dictionary column)."""
    codes = np.ascontiguousarray(results["outcome"], dtype=np.int8)
    if codes.size and (codes.min() < 0 or codes.max() >= len(OUTCOMES)):
        raise DataError(f"kernel returned outcome codes outside 0..{len(OUTCOMES) - 1}")
    cols = {}
    for c in COLUMNS:
        if c == "outcome":
            cols[c] = pa.DictionaryArray.from_arrays(pa.array(codes), pa.array(OUTCOMES))
        elif c == "catch":
            cols[c] = pa.array(codes == OUTCOMES.index("catch"))
        else:
            cols[c] = pa.array(np.ascontiguousarray(results[c]))
    return pa.Table.from_pydict(cols, schema=schema())


def file_metadata(config_json: str, provenance: Mapping[str, Any]) -> dict[bytes, bytes]:
    """Key-value metadata of a results file: format, resolved config, provenance."""
    return {
        b"stoop.format": str(FORMAT_VERSION).encode(),
        b"stoop.config": config_json.encode(),
        b"stoop.provenance": json.dumps(dict(provenance), sort_keys=True).encode(),
    }


def decode_metadata(meta: Mapping[bytes, bytes] | None, where: str) -> dict[str, Any]:
    """Provenance of a results file, refusing unknown format versions (openmc statepoint)."""
    meta = meta or {}
    fmt = meta.get(b"stoop.format")
    if fmt is None:
        raise DataError(f"{where}: not a stoop results file (no stoop.format metadata)")
    if fmt.decode() != str(FORMAT_VERSION):
        raise DataError(
            f"{where}: results format {fmt.decode()}, this stoop reads format {FORMAT_VERSION}"
        )
    prov = json.loads(meta[b"stoop.provenance"])
    prov["config"] = json.loads(meta[b"stoop.config"])
    return prov


#: Keys added after results directories existed, with the value a config without the key
#: ran (docs/model.md, "Readings"), so a refusal can name the reading that changed.
IMPLICIT_BEFORE = {
    **{k: v for k, v in READINGS.items() if v is not None},
    **ADDED_KEYS,
}


def describe_difference(old: Mapping[str, Any], new: Mapping[str, Any], limit: int = 6) -> str:
    """The first few dotted keys where two resolved configs differ, as text.

    A key that the older config lacks is shown with the value it implicitly ran
    (`IMPLICIT_BEFORE`), e.g. ``flight.mode_rule: 'paper_text' (before the key existed)
    -> 'code'``.
    """

    def flat(d: Any, prefix: str = "") -> dict[str, Any]:
        if isinstance(d, Mapping):
            out: dict[str, Any] = {}
            for k, v in d.items():
                out.update(flat(v, f"{prefix}{k}."))
            return out
        return {prefix[:-1]: d}

    a, b = flat(old), flat(new)
    if a:  # an empty old config says nothing about which readings it ran
        for k, v in IMPLICIT_BEFORE.items():
            if k not in a and k in b:
                a[k] = _Implicit(v)
    diffs = [f"{k}: {a.get(k)!r} -> {b.get(k)!r}" for k in sorted(set(a) | set(b))
             if a.get(k) != b.get(k) and k != "run.out"]  # fmt: skip
    more = f" (+{len(diffs) - limit} more)" if len(diffs) > limit else ""
    return "; ".join(diffs[:limit]) + more if diffs else "only in hashes"


class _Implicit:
    """A value a config ran without naming it (shown as such in differences)."""

    def __init__(self, value: Any) -> None:
        self.value = value

    def __eq__(self, other: object) -> bool:
        return self.value == (other.value if isinstance(other, _Implicit) else other)

    def __repr__(self) -> str:
        return f"{self.value!r} (before the key existed)"


class Store(ABC):
    """Where a sweep's finished chunks go.

    `open` binds the store to a scenario identity (refusing a different one), `finished`
    tells which chunks are done, `write_chunk` commits one chunk atomically, `finalize`
    records a complete dataset.
    """

    identity: dict[str, Any]

    @abstractmethod
    def open(self, identity: Mapping[str, Any], fresh: bool = False) -> None:
        """Bind to `identity`; refuse a store holding another unless `fresh` (then wipe it)."""

    @abstractmethod
    def peek(self, identity: Mapping[str, Any]) -> set[int]:
        """Check `identity` as `open` would and return the finished chunks; write nothing."""

    @abstractmethod
    def finished(self) -> set[int]:
        """Numbers of the chunks already committed."""

    @abstractmethod
    def write_chunk(self, c: int, table: pa.Table, provenance: Mapping[str, Any]) -> str:
        """Commit chunk `c` (all or nothing); return where it went."""

    @abstractmethod
    def remove_temporaries(self, chunks: Iterable[int]) -> list[str]:
        """Remove leftovers of interrupted writes of these chunks; return what was removed."""

    @abstractmethod
    def read_chunk(self, c: int) -> tuple[pa.Table, dict[str, Any]]:
        """Table and provenance of a committed chunk."""

    @abstractmethod
    def finalize(self) -> bool:
        """If every chunk is committed, record the manifest; return whether complete."""

    def read(self) -> pa.Table:
        """Every committed chunk, in index order, as one table."""
        tables = [self.read_chunk(c)[0] for c in sorted(self.finished())]
        if not tables:
            return schema().empty_table()
        return pa.concat_tables(tables)

    def missing(self) -> list[int]:
        """Chunks not yet committed."""
        done = self.finished()
        return [c for c in range(self.identity["n_chunks"]) if c not in done]

    def _check_identity(self, old: Mapping[str, Any], new: Mapping[str, Any], where: str) -> None:
        if old.get("format") != FORMAT_VERSION:
            raise DataError(
                f"{where} holds results format {old.get('format')!r}; this stoop writes format "
                f"{FORMAT_VERSION}. Use another --out, or --fresh to discard them."
            )
        for key, what in (("config_hash", "config"), ("kernel_hash", "kernel (physics code)")):
            if old.get(key) != new.get(key):
                diff = describe_difference(old.get("config", {}), new.get("config", {}))
                raise DataError(
                    f"{where} holds a run of a different {what}: {key} {old.get(key)} there, "
                    f"{new.get(key)} here ({diff}). Results of both cannot be mixed: use "
                    "another --out, or --fresh to discard the old results and start afresh."
                )


class MemoryStore(Store):
    """In-memory store with the same semantics (tests, notebooks)."""

    def __init__(self) -> None:
        self.identity: dict[str, Any] = {}
        self.chunks: dict[int, tuple[pa.Table, dict[str, Any]]] = {}
        self.manifest: dict[str, Any] | None = None

    def open(self, identity: Mapping[str, Any], fresh: bool = False) -> None:
        if self.identity and not fresh:
            self._check_identity(self.identity, identity, "the memory store")
        if fresh:
            self.chunks.clear()
            self.manifest = None
        self.identity = dict(identity)

    def peek(self, identity: Mapping[str, Any]) -> set[int]:
        if self.identity:
            self._check_identity(self.identity, identity, "the memory store")
            return set(self.chunks)
        return set()

    def finished(self) -> set[int]:
        return set(self.chunks)

    def write_chunk(self, c: int, table: pa.Table, provenance: Mapping[str, Any]) -> str:
        self.chunks[c] = (table, dict(provenance, config=self.identity["config"]))
        return f"memory:chunk-{c:06d}"

    def remove_temporaries(self, chunks: Iterable[int]) -> list[str]:
        return []

    def read_chunk(self, c: int) -> tuple[pa.Table, dict[str, Any]]:
        return self.chunks[c]

    def finalize(self) -> bool:
        if self.missing():
            return False
        self.manifest = {"chunks": sorted(self.chunks), "identity": self.identity}
        return True


def _fsync_dir(path: Path) -> None:
    try:
        fd = os.open(path, os.O_RDONLY)
    except OSError:  # pragma: no cover - platforms without directory fds
        return
    try:
        os.fsync(fd)
    finally:
        os.close(fd)


def write_json_atomic(path: Path, obj: Any) -> None:
    """Write JSON to `path` via a temporary file and an atomic rename."""
    tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
    with open(tmp, "w") as f:
        json.dump(obj, f, indent=1, sort_keys=True)
        f.flush()
        os.fsync(f.fileno())
    os.replace(tmp, path)
    _fsync_dir(path.parent)


class ParquetStore(Store):
    """One scenario's Hive partition directory of Parquet chunk files.

    Parameters
    ----------
    directory : Path
        ``OUT/scenario=../prey=../tau=../xi=../chi=..``.
    compression : str
        Parquet codec.
    """

    def __init__(self, directory: str | Path, compression: str = "zstd") -> None:
        self.dir = Path(directory)
        self.compression = compression
        self.identity = {}

    def chunk_path(self, c: int) -> Path:
        """Final path of chunk `c`."""
        return self.dir / f"chunk-{c:06d}.parquet"

    def _names(self) -> list[str]:
        try:
            return sorted(os.listdir(self.dir))
        except FileNotFoundError:
            return []

    def read_identity(self) -> dict[str, Any] | None:
        """The `_scenario.json` of the directory, or None."""
        try:
            return json.loads((self.dir / SCENARIO_FILE).read_text())
        except FileNotFoundError:
            return None
        except (OSError, json.JSONDecodeError) as exc:
            raise DataError(f"{self.dir / SCENARIO_FILE}: unreadable ({exc})") from None

    def open(self, identity: Mapping[str, Any], fresh: bool = False) -> None:
        old = self.read_identity()
        if fresh:
            self._wipe()
        elif old is None and any(CHUNK_RE.match(n) for n in self._names()):
            old = self.read_identity()  # another shard may have just created the directory
        if not fresh and old is not None:
            self._check_identity(old, identity, str(self.dir))
        elif not fresh and any(CHUNK_RE.match(n) for n in self._names()):
            raise DataError(
                f"{self.dir} holds chunk files but no {SCENARIO_FILE}, so they cannot be "
                "checked; use another --out, or --fresh to discard them."
            )
        self.dir.mkdir(parents=True, exist_ok=True)
        if fresh or old is None:
            write_json_atomic(self.dir / SCENARIO_FILE, dict(identity))
        self.identity = dict(identity) if old is None or fresh else old

    def peek(self, identity: Mapping[str, Any]) -> set[int]:
        old = self.read_identity()
        if old is None:
            return set()
        self._check_identity(old, identity, str(self.dir))
        self.identity = old
        return self.finished()

    def _wipe(self) -> None:
        for name in self._names():
            if CHUNK_RE.match(name) or TMP_RE.match(name) or name in (SCENARIO_FILE, MANIFEST_FILE):
                (self.dir / name).unlink()

    def finished(self) -> set[int]:
        done = set()
        total = self.identity["n_chunks"]
        for name in self._names():
            m = CHUNK_RE.match(name)
            if not m:
                continue
            c = int(m.group(1))
            if c >= total:
                raise DataError(f"{self.dir / name}: chunk {c} outside the plan [0, {total})")
            self._check_footer(c)
            done.add(c)
        return done

    def _check_footer(self, c: int) -> dict[str, Any]:
        path = self.chunk_path(c)
        try:
            meta = pq.read_metadata(path)
        except (OSError, pa.ArrowException) as exc:
            raise DataError(f"{path}: unreadable Parquet footer ({exc})") from None
        prov = decode_metadata(meta.metadata, str(path))
        want = chunk_of(c, self.identity["n"], self.identity["chunk"])
        got = (prov.get("config_hash"), prov.get("index_start"), prov.get("index_stop"),
               meta.num_rows)  # fmt: skip
        if got != (self.identity["config_hash"], want.start, want.stop, want.size):
            raise DataError(
                f"{path}: footer says config {got[0]}, indices [{got[1]}, {got[2]}), "
                f"{got[3]} rows; the plan wants {self.identity['config_hash']}, "
                f"[{want.start}, {want.stop}), {want.size} rows. Use --fresh to start afresh."
            )
        return prov

    def write_chunk(self, c: int, table: pa.Table, provenance: Mapping[str, Any]) -> str:
        config_json = json.dumps(self.identity["config"], sort_keys=True)
        table = table.replace_schema_metadata(file_metadata(config_json, provenance))
        final = self.chunk_path(c)
        # pid plus a random token: two hosts' workers with the same pid (Dask retrying a
        # chunk it wrongly thinks lost) never share a temporary
        tmp = self.dir / f".{final.stem}.{os.getpid()}-{secrets.token_hex(4)}.tmp"
        try:
            with open(tmp, "wb") as f:
                pq.write_table(table, f, compression=self.compression)
                f.flush()
                os.fsync(f.fileno())
            os.replace(tmp, final)
        except BaseException:
            tmp.unlink(missing_ok=True)
            raise
        _fsync_dir(self.dir)
        return str(final)

    def remove_temporaries(self, chunks: Iterable[int]) -> list[str]:
        mine = set(chunks)
        removed = []
        for name in self._names():
            m = TMP_RE.match(name)
            if m and int(m.group(1)) in mine:
                (self.dir / name).unlink(missing_ok=True)
                removed.append(str(self.dir / name))
        return removed

    def temporaries(self) -> list[str]:
        """Leftover temporary chunk files (any shard)."""
        return [n for n in self._names() if TMP_RE.match(n)]

    def read_chunk(self, c: int) -> tuple[pa.Table, dict[str, Any]]:
        path = self.chunk_path(c)
        table = pq.read_table(path)
        return table.replace_schema_metadata(None), decode_metadata(
            table.schema.metadata, str(path)
        )

    def finalize(self) -> bool:
        done = self.finished()
        if len(done) != self.identity["n_chunks"]:
            return False
        files = []
        for c in sorted(done):
            ch = chunk_of(c, self.identity["n"], self.identity["chunk"])
            files.append({"chunk": c, "path": self.chunk_path(c).name, "index_start": ch.start,
                          "index_stop": ch.stop, "rows": ch.size})  # fmt: skip
        manifest = {
            "format": FORMAT_VERSION, "complete": True, "rows": self.identity["n"],
            "config_hash": self.identity["config_hash"],
            "kernel_hash": self.identity["kernel_hash"], "files": files,
        }  # fmt: skip
        write_json_atomic(self.dir / MANIFEST_FILE, manifest)
        return True

    def describe(self) -> dict[str, Any]:
        """What the directory holds (for `stoop info`)."""
        ident = self.read_identity()
        if ident is None:
            raise DataError(f"{self.dir}: no {SCENARIO_FILE}; not a stoop results directory")
        self.identity = ident
        done = self.finished()
        hosts, versions, commits = set(), set(), set()
        rows = 0
        for c in sorted(done):
            prov = self._check_footer(c)
            hosts.add(prov.get("host"))
            versions.add(prov.get("stoop_version"))
            commits.add(prov.get("git_commit"))
            rows += chunk_of(c, ident["n"], ident["chunk"]).size
        missing = [c for c in range(ident["n_chunks"]) if c not in done]
        return {
            "directory": str(self.dir), "identity": ident, "rows": rows,
            "finished": sorted(done), "missing": missing,
            "finished_text": ranges_text(done), "missing_text": ranges_text(missing),
            "temporaries": self.temporaries(),
            "manifest": (self.dir / MANIFEST_FILE).is_file(),
            "hosts": sorted(h for h in hosts if h),
            "stoop_versions": sorted(v for v in versions if v),
            "git_commits": sorted(g for g in commits if g),
        }  # fmt: skip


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


__all__ = [
    "COLUMNS", "FORMAT_VERSION", "MANIFEST_FILE", "SCENARIO_FILE", "MemoryStore",
    "ParquetStore", "Store", "decode_metadata", "find_scenarios", "n_chunks",
    "results_to_table", "schema",
]  # fmt: skip
