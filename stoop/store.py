"""Result storage behind a small interface: `ParquetStore` on disk, `MemoryStore` for tests.

On disk one scenario lives in its Hive partition directory::

    OUT/scenario=<name>/prey=<motion>/tau=<tau>/xi=<xi>/chi=<chi>/
        _scenario.json          identity: config, hashes, n, chunking (written first)
        chunk-000000.parquet    one file per finished chunk (the commit record)
        .chunk-000001.<pid>-<token>.tmp a chunk being written (never read; removed on resume)
        _manifest.json          every file, rows and index range (written last, once the
                                dataset is complete; removed first when n is extended)
        _quarantine/            chunk files set aside, never deleted: unreadable ones
                                (`damaged`), an extension's superseded short chunk

A chunk is written under a temporary name, fsynced and atomically renamed, so a chunk
file exists only complete. Files starting with "." or "_" are skipped by
`pyarrow.dataset`. Which chunks are finished is read from the file names and checked
against each footer (config hash, index range, rows), never from modification times.

`open_results` is the one reader of a results tree (`stoop analyze`, `stoop info`,
`stoop reproduce`, a notebook): the file layout comes from stoop.schema, and it refuses
unknown format versions. A directory written by a kernel that stoop.compat records as
proven equivalent to this one is resumed and read with a one-line note naming both.
"""

from __future__ import annotations

import json
import os
import re
import secrets
import socket
import time
from abc import ABC, abstractmethod
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass, field
from datetime import datetime, timezone
from pathlib import Path
from typing import Any

import pyarrow as pa
import pyarrow.parquet as pq

from stoop import _cache, compat
from stoop.config import rows_hash
from stoop.errors import DataError
from stoop.model import ADDED_KEYS, READINGS
from stoop.plan import chunk_of, n_chunks, ranges_text
from stoop.schema import (
    COLUMNS,
    FORMAT_VERSION,
    arrow_schema,
    check_format,
    decode_metadata,
    file_metadata,
    results_to_table,
)  # fmt: skip

SCENARIO_FILE = "_scenario.json"
MANIFEST_FILE = "_manifest.json"
#: Chunk files set aside, never deleted: damaged ones, and a short last chunk that an
#: extension reruns at full size.
QUARANTINE_DIR = "_quarantine"
CHUNK_RE = re.compile(r"^chunk-(\d{6,})\.parquet$")
TMP_RE = re.compile(r"^\.chunk-(\d{6,})\.(\d+)(?:-[0-9a-f]+)?\.tmp$")
#: ``._manifest.json.<host>.<pid>.tmp`` (``._x.json.<pid>.tmp`` before hosts were named)
JSON_TMP_RE = re.compile(r"^\.(_[a-z]+\.json)\.(?:(.+)\.)?(\d+)\.tmp$")
#: A JSON temporary older than this is a killed write whatever its host (one takes ms).
STALE_JSON_TMP_S = 3600.0


def schema() -> pa.Schema:
    """Arrow schema of a results file (`stoop.schema.arrow_schema`)."""
    return arrow_schema()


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
    #: Lines worth showing the user about what was accepted (e.g. an equivalent kernel).
    notes: list[str]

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

    def set_aside_damaged(self) -> list[str]:
        """Move chunk files that cannot be read out of the way; return lines saying which."""
        return []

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

    def _check_identity(self, old: Mapping[str, Any], new: Mapping[str, Any], where: str) -> bool:
        """Refuse `new` where `old` is stored; return True when `new` extends `old`.

        Extending means the same rows (`stoop.config.rows_hash`: everything but run.out,
        run.n and run.chunk), the same chunk size and a larger n: row i depends on
        (config, seed, i) alone and chunk c is [cK, (c+1)K) whatever n, so every full chunk
        already written is a chunk of the larger plan too.
        """
        if old.get("format") != FORMAT_VERSION:
            raise DataError(
                f"{where} holds results format {old.get('format')!r}; this stoop writes format "
                f"{FORMAT_VERSION}. Use another --out, or --fresh to discard them."
            )
        extend = False
        for key, what in (("kernel_hash", "kernel (physics code)"), ("config_hash", "config")):
            if old.get(key) == new.get(key):
                continue
            if key == "kernel_hash":
                line = compat.note(str(old.get(key)), str(new.get(key)))
                if line is not None:  # proven bit-identical: resumable (stoop.compat)
                    if line not in self.notes:
                        self.notes.append(line)
                    continue
            elif self._extends(old, new, where):
                extend = True
                continue
            diff = describe_difference(old.get("config", {}), new.get("config", {}))
            raise DataError(
                f"{where} holds a run of a different {what}: {key} {old.get(key)} there, "
                f"{new.get(key)} here ({diff}). Results of both cannot be mixed: use "
                "another --out, or --fresh to discard the old results and start afresh."
            )
        return extend

    @staticmethod
    def _extends(old: Mapping[str, Any], new: Mapping[str, Any], where: str) -> bool:
        """True if `new` is `old` with a larger n; refuse a smaller n or another chunk size."""
        if rows_hash(old.get("config", {})) != rows_hash(new.get("config", {})):
            return False
        if old.get("chunk") != new.get("chunk"):
            raise DataError(
                f"{where} holds the same config with chunk = {old.get('chunk')}; here chunk = "
                f"{new.get('chunk')}. A dataset grows only with the chunk size it was started "
                f"with (its chunk files are cut at it): use --chunk {old.get('chunk')}, or "
                "another --out."
            )
        if new["n"] < old["n"]:
            raise DataError(
                f"{where} holds {old['n']:,} planned engagements of this config; --n/n = "
                f"{new['n']:,} would shrink it, which stoop never does (finished rows are not "
                f"discarded): use --n {old['n']} or larger to resume or extend it, or another "
                "--out. To analyse fewer rows, use stoop.store.prefix_rows."
            )
        return new["n"] > old["n"]


class DamagedChunk(DataError):
    """A chunk file whose footer cannot be read (truncated, overwritten, garbage)."""

    def __init__(self, message: str, reason: str) -> None:
        super().__init__(message)
        self.reason = f"unreadable Parquet footer: {reason}"


def extended_identity(old: Mapping[str, Any], new: Mapping[str, Any]) -> dict[str, Any]:
    """The identity of `old` grown to `new`'s n: `new`'s plan, `old`'s creation, the history.

    ``extended`` lists every earlier plan ({n, config_hash, at, stoop_version}); chunk
    footers written under an earlier plan carry its config_hash and stay valid.
    """
    ident = dict(new)
    for key in ("created", "stoop_version", "git_commit"):
        if key in old:
            ident[key] = old[key]
    step = {"n": old["n"], "config_hash": old["config_hash"], "at": new.get("created"),
            "stoop_version": new.get("stoop_version")}  # fmt: skip
    ident["extended"] = [*old.get("extended", []), step]
    return ident


def plan_hashes(ident: Mapping[str, Any]) -> set[str]:
    """Config hashes a chunk footer of this directory may carry (current and earlier plans)."""
    return {ident["config_hash"], *(e["config_hash"] for e in ident.get("extended", []))}


class MemoryStore(Store):
    """In-memory store with the same semantics (tests, notebooks)."""

    def __init__(self) -> None:
        self.identity: dict[str, Any] = {}
        self.notes: list[str] = []
        self.chunks: dict[int, tuple[pa.Table, dict[str, Any]]] = {}
        self.manifest: dict[str, Any] | None = None

    def open(self, identity: Mapping[str, Any], fresh: bool = False) -> None:
        if (self.identity and not fresh
                and self._check_identity(self.identity, identity, "the memory store")):
            old = self.identity
            if old["n"] % old["chunk"]:  # the short last chunk is rerun at full size
                self.chunks.pop(old["n"] // old["chunk"], None)
            self.manifest = None
            self.identity = extended_identity(old, identity)
            return
        if fresh:
            self.chunks.clear()
            self.manifest = None
        self.identity = dict(identity)

    def peek(self, identity: Mapping[str, Any]) -> set[int]:
        if self.identity:
            if self._check_identity(self.identity, identity, "the memory store"):
                old = self.identity
                short = old["n"] // old["chunk"] if old["n"] % old["chunk"] else None
                return {c for c in self.chunks if c != short}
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
    # host and pid in the name: a later run can tell a killed write of this host from a
    # live one (`ParquetStore.remove_temporaries`)
    tmp = path.with_name(f".{path.name}.{socket.gethostname()}.{os.getpid()}.tmp")
    try:
        with open(tmp, "w") as f:
            json.dump(obj, f, indent=1, sort_keys=True)
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp, path)
    except BaseException:  # e.g. a full disk: leave no half-written temporary behind
        tmp.unlink(missing_ok=True)
        raise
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
        self.notes = []
        self.damaged: dict[int, str] = {}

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
            if self._check_identity(old, identity, str(self.dir)):
                self._extend(old, identity)
                return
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
        extend = self._check_identity(old, identity, str(self.dir))
        self.identity = extended_identity(old, identity) if extend else old
        return self.finished()

    def _extend(self, old: dict[str, Any], new: Mapping[str, Any]) -> None:
        """Grow the directory's plan from old["n"] to new["n"], crash-safe at every step.

        The manifest goes first (from then on no reader takes the directory for complete
        at the larger n), then the old plan's short last chunk is set aside (the new plan
        reruns it at full size), then the new identity is written atomically. A crash
        between steps leaves the old plan, honestly complete or incomplete.
        """
        (self.dir / MANIFEST_FILE).unlink(missing_ok=True)
        _fsync_dir(self.dir)
        k, n0 = int(old["chunk"]), int(old["n"])
        kept = n0 // k
        if n0 % k and self._footer_stop(kept) == n0:  # another shard may have rerun it
            self.set_aside(kept, f"superseded: short last chunk of n = {n0}")
        ident = extended_identity(old, new)
        write_json_atomic(self.dir / SCENARIO_FILE, ident)
        self.identity = ident
        self.notes.append(
            f"extending {self.dir}: n {n0:,} -> {int(new['n']):,} (same config, chunk size "
            f"{k:,}); the {kept} full chunk(s) already there are kept"
            + (f", the short chunk {kept} is rerun at full size" if n0 % k else "")
        )

    def _footer_stop(self, c: int) -> int | None:
        """index_stop in chunk `c`'s footer; None if the file is missing or unreadable."""
        try:
            meta = pq.read_metadata(self.chunk_path(c))
            return decode_metadata(meta.metadata, str(self.chunk_path(c))).get("index_stop")
        except Exception:  # missing or damaged: nothing to supersede
            return None

    def set_aside(self, c: int, reason: str) -> str:
        """Move chunk `c`'s file into ``_quarantine/`` (never deleted); return its new path.

        Readers skip ``_*`` directories; ``_quarantine/log.jsonl`` records why.
        """
        src = self.chunk_path(c)
        qdir = self.dir / QUARANTINE_DIR
        qdir.mkdir(exist_ok=True)
        stamp = datetime.now(timezone.utc).strftime("%Y%m%dT%H%M%SZ")
        dst = qdir / f"{src.stem}.{stamp}.{os.getpid()}.parquet"
        try:
            os.replace(src, dst)
        except FileNotFoundError:  # another process set it aside first
            return ""
        with open(qdir / "log.jsonl", "a") as f:
            f.write(json.dumps({"chunk": c, "file": dst.name, "reason": reason,
                                "at": stamp, "pid": os.getpid()}) + "\n")  # fmt: skip
            f.flush()
            os.fsync(f.fileno())
        _fsync_dir(self.dir)
        _fsync_dir(qdir)
        return str(dst)

    def quarantined(self) -> list[dict[str, Any]]:
        """Entries of ``_quarantine/log.jsonl`` (chunk, file, reason, at, pid)."""
        try:
            lines = (self.dir / QUARANTINE_DIR / "log.jsonl").read_text().splitlines()
        except FileNotFoundError:
            return []
        out = []
        for line in lines:
            try:
                out.append(json.loads(line))
            except json.JSONDecodeError:  # a line cut by a crash
                continue
        return out

    def _wipe(self) -> None:
        for name in self._names():
            if CHUNK_RE.match(name) or TMP_RE.match(name) or name in (SCENARIO_FILE, MANIFEST_FILE):
                (self.dir / name).unlink()

    def finished(self) -> set[int]:
        """Chunks whose file is there and whose footer matches the plan.

        A file whose footer cannot be read (truncated, garbage) is not finished: it is
        recorded in `damaged` (chunk -> reason) for `info`, the reader and the next sweep.
        A readable footer that contradicts the plan (another config or index range) is
        an error: that is a mixed directory, not a damaged file.
        """
        done = set()
        self.damaged = {}
        total = self.identity["n_chunks"]
        k = self.identity["chunk"]
        # short last chunks of earlier plans (before an extension set them aside)
        short = {e["n"]: e["n"] // k for e in self.identity.get("extended", []) if e["n"] % k}
        for name in self._names():
            m = CHUNK_RE.match(name)
            if not m:
                continue
            c = int(m.group(1))
            if c >= total:
                raise DataError(f"{self.dir / name}: chunk {c} outside the plan [0, {total})")
            if c in short.values() and self._footer_stop(c) in short:
                continue  # to be rerun at full size
            try:
                self._check_footer(c)
            except DamagedChunk as exc:
                self.damaged[c] = exc.reason
                continue
            except FileNotFoundError:  # set aside by another process since the listing
                continue
            done.add(c)
        return done

    def set_aside_damaged(self) -> list[str]:
        """Move every damaged chunk file into ``_quarantine/`` (the sweep then reruns it)."""
        self.finished()
        lines = []
        for c, reason in sorted(self.damaged.items()):
            dst = self.set_aside(c, f"damaged: {reason}")
            if dst:
                lines.append(f"{self.chunk_path(c).name} -> {dst} ({reason})")
        self.damaged = {}
        return lines

    def read_provenance(self, c: int) -> dict[str, Any]:
        """The provenance in chunk `c`'s footer, checked against the plan (no row data)."""
        return self._check_footer(c)

    def _check_footer(self, c: int) -> dict[str, Any]:
        path = self.chunk_path(c)
        try:
            meta = pq.read_metadata(path)
        except FileNotFoundError:
            raise
        except (OSError, pa.ArrowException) as exc:
            raise DamagedChunk(f"{path}: unreadable Parquet footer ({exc})", str(exc)) from None
        prov = decode_metadata(meta.metadata, str(path))
        want = chunk_of(c, self.identity["n"], self.identity["chunk"])
        got = (prov.get("config_hash"), prov.get("index_start"), prov.get("index_stop"),
               meta.num_rows)  # fmt: skip
        plan = (want.start, want.stop, want.size)
        if got[0] not in plan_hashes(self.identity) or got[1:] != plan:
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
        except OSError as exc:  # pyarrow's write errors carry no file name: name the chunk
            tmp.unlink(missing_ok=True)
            if exc.filename or exc.errno is None:
                raise
            raise OSError(exc.errno, exc.strerror or str(exc), str(final)) from None
        except BaseException:
            tmp.unlink(missing_ok=True)
            raise
        _fsync_dir(self.dir)
        return str(final)

    def remove_temporaries(self, chunks: Iterable[int]) -> list[str]:
        """Temporaries of these chunks, and JSON temporaries of killed writers.

        A ``_manifest.json`` / ``_scenario.json`` temporary is removed when its writer is
        dead: a pid of this host that no longer runs, or any host's after an hour (a JSON
        write takes milliseconds); a live writer's is left alone.
        """
        mine = set(chunks)
        removed = []
        host = socket.gethostname()
        for name in self._names():
            m = TMP_RE.match(name)
            j = JSON_TMP_RE.match(name)
            ours = bool(m) and int(m.group(1)) in mine
            dead = bool(j) and _dead_writer(self.dir / name, j.group(2), int(j.group(3)), host)
            if ours or dead:
                (self.dir / name).unlink(missing_ok=True)
                removed.append(str(self.dir / name))
        return removed

    def temporaries(self) -> list[str]:
        """Leftover temporary chunk and JSON files (any shard)."""
        return [n for n in self._names() if TMP_RE.match(n) or JSON_TMP_RE.match(n)]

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
        damaged = [{"chunk": c, "path": str(self.chunk_path(c)), "reason": r}
                   for c, r in sorted(self.damaged.items())]  # fmt: skip
        return {
            "damaged": damaged, "quarantined": self.quarantined(),
            "kernel": kernel_status(
                str(ident.get("kernel_hash")),
                ident.get("config", {}).get("run", {}).get("kernel", "scalar"),
            ),
            "directory": str(self.dir), "identity": ident, "rows": rows,
            "finished": sorted(done), "missing": missing,
            "finished_text": ranges_text(done), "missing_text": ranges_text(missing),
            "temporaries": self.temporaries(),
            "manifest": (self.dir / MANIFEST_FILE).is_file(),
            "hosts": sorted(h for h in hosts if h),
            "stoop_versions": sorted(v for v in versions if v),
            "git_commits": sorted(g for g in commits if g),
        }  # fmt: skip


def _dead_writer(path: Path, host: str | None, pid: int, this_host: str) -> bool:
    """Whether the process that owns temporary `path` can no longer finish it."""
    try:
        age = time.time() - path.stat().st_mtime
    except FileNotFoundError:
        return False
    if age > STALE_JSON_TMP_S:
        return True
    if host != this_host and host is not None:
        return False
    if pid == os.getpid():
        return False
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return True
    except PermissionError:  # alive, another user's
        return False
    return False


def kernel_status(found: str, kernel: str = "scalar") -> dict[str, Any]:
    """How a directory's kernel hash relates to this checkout's kernel (for `info`, `analyze`).

    `kernel` is the batch kernel the directory's config names (`[run] kernel`).

    Returns ``{"hash", "current", "same", "equivalent", "note"}``; `note` is the one line
    of `stoop.compat.note` when the two differ but are proven equivalent, else None.
    """
    current = _cache.kernel_hash(kernel)
    return {
        "hash": found, "current": current, "same": found == current,
        "equivalent": compat.equivalent(found, current), "note": compat.note(found, current),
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


# ----------------------------------------------------------------------------- the reader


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
             files: Sequence[DataFile] | None = None) -> pa.Table:  # fmt: skip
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


def open_results(root: str | os.PathLike, require_files: bool = True) -> Results:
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
            sd = _scenario_dir(Path(dirpath), dict(_parse_labels(rel, Path(dirpath))))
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
                  damaged_warnings, notes)  # fmt: skip
    if temporary:
        res.warnings.append(
            f"{len(temporary)} temporary file(s) in {str(root)!r} (e.g. "
            f"{temporary[0].name!r}): a sweep may still be running; analysing the "
            f"{len(files)} finished file(s) only"
        )
    return res


def _scenario_dir(directory: Path, labels: dict[str, str]) -> ScenarioDir:
    st = ParquetStore(directory)
    ident = st.read_identity()
    assert ident is not None
    if ident.get("format") != FORMAT_VERSION:
        raise DataError(
            f"{directory / SCENARIO_FILE}: results format {ident.get('format')!r}, this stoop "
            f"reads format {FORMAT_VERSION}"
        )
    desc = st.describe()  # checks every footer against the plan
    done = desc["finished"]
    manifest = None
    if (directory / MANIFEST_FILE).is_file():
        try:
            manifest = json.loads((directory / MANIFEST_FILE).read_text())
        except (OSError, json.JSONDecodeError) as exc:
            raise DataError(f"{directory / MANIFEST_FILE}: unreadable ({exc})") from None
    return ScenarioDir(directory, labels, ident, done, desc["missing"], manifest, desc["kernel"],
                       desc)  # fmt: skip


__all__ = [
    "COLUMNS", "FORMAT_VERSION", "MANIFEST_FILE", "SCENARIO_FILE", "DataFile", "MemoryStore",
    "ParquetStore", "Results", "ScenarioDir", "Store", "decode_metadata", "file_metadata",
    "file_columns", "find_scenarios", "kernel_status", "n_chunks", "open_results", "read_file",
    "results_to_table", "schema",
]  # fmt: skip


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
