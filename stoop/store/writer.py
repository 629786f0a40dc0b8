"""Result storage behind a small interface: `ParquetStore` on disk, `MemoryStore` for tests.

On disk one scenario lives in its Hive partition directory::

    OUT/scenario=<name>/prey=<motion>/tau=<tau>/xi=<xi>/chi=<chi>/
        _scenario.json          identity: config, hashes, n, chunking (written first)
        chunk-000000.parquet    one file per finished chunk (the commit record)
        .chunk-000001.<pid>-<token>.tmp a chunk being written (never read; removed on resume)
        _manifest.json          every file, rows, index range and checksum (written last,
                                once every chunk is there and verified; removed first
                                when n is extended or a chunk is set aside)
        _claims/chunk-000003.claim  the live process computing chunk 3 (`stoop.store.claims`)
        _quarantine/            chunk files set aside, never deleted: damaged ones
                                (unreadable, or failing their checksum), an extension's
                                superseded short chunk

A chunk is written under a temporary name, fsynced and given its name by a hard link (an
exclusive create, so a finished chunk file is never replaced), so a chunk file exists only
complete. Each records a content checksum (`stoop.store.checksum`) that `verify` checks.
Files starting with "." or "_" are skipped by `pyarrow.dataset`. Which chunks are
finished is read from the file names and checked against each footer (config hash, index
range, rows), never from modification times.
What may resume or extend a directory is decided in `stoop.store.identity`.
"""

from __future__ import annotations

import errno
import json
import os
import re
import secrets
import socket
import time
from abc import ABC, abstractmethod
from collections.abc import Iterable, Mapping
from datetime import datetime, timezone
from pathlib import Path
from typing import Any

import pyarrow as pa
import pyarrow.parquet as pq

from stoop import compat
from stoop.errors import DataError
from stoop.plan import chunk_of, ranges_text
from stoop.schema import (
    CHECKSUM_KEY,
    FORMAT_VERSION,
    arrow_schema,
    decode_metadata,
    file_metadata,
)
from stoop.store import checksum
from stoop.store.claims import Claims, owner_gone
from stoop.store.identity import check_identity, extended_identity, kernel_status, plan_hashes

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
    def recorded(self) -> dict[str, Any] | None:
        """The identity the store holds (written by an earlier run), or None; reads only."""

    @abstractmethod
    def has_chunks(self) -> bool:
        """Whether any chunk file is there, readable or not (a plan with none may be
        re-planned: nothing finished would be discarded)."""

    def _replan(self, old: Mapping[str, Any] | None, new: Mapping[str, Any],
                where: str) -> bool:
        """True if `old` is another plan with no chunk of it there: `new` replaces it
        (an interrupted first run re-planned with another kernel, step or config)."""
        if old is None or old.get("config_hash") == new.get("config_hash") or self.has_chunks():
            return False
        line = (f"re-planned {where}: it held the plan of an interrupted run "
                f"({compat.recorded_identity(old)}, config_hash {old.get('config_hash')}) "
                "with no finished chunk, so nothing is discarded")
        if line not in self.notes:
            self.notes.append(line)
        return True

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

    def set_aside_damaged(self, chunks: Iterable[int] | None = None) -> list[str]:
        """Move damaged chunk files (of `chunks`, default all) out of the way; say which."""
        return []

    def claims(self) -> Claims:
        """This process's claims on the store's chunks (`stoop.store.claims`)."""
        return Claims(None)

    def is_finished(self, c: int) -> bool:
        """Whether chunk `c` is committed (another process may have done it meanwhile)."""
        return c in self.finished()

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
        """Refuse `new` where `old` is stored; True when `new` extends `old` (`check_identity`)."""
        return check_identity(old, new, where, self.notes)


class DamagedChunk(DataError):
    """A chunk file whose footer cannot be read (truncated, overwritten, garbage)."""

    def __init__(self, message: str, reason: str) -> None:
        super().__init__(message)
        self.reason = f"unreadable Parquet footer: {reason}"


class MemoryStore(Store):
    """In-memory store with the same semantics (tests, notebooks)."""

    def __init__(self) -> None:
        self.identity: dict[str, Any] = {}
        self.notes: list[str] = []
        self.chunks: dict[int, tuple[pa.Table, dict[str, Any]]] = {}
        self.manifest: dict[str, Any] | None = None

    def recorded(self) -> dict[str, Any] | None:
        return dict(self.identity) if self.identity else None

    def has_chunks(self) -> bool:
        return bool(self.chunks)

    def open(self, identity: Mapping[str, Any], fresh: bool = False) -> None:
        if not fresh and self._replan(self.recorded(), identity, "the memory store"):
            self.identity = dict(identity)
            return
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
        if self._replan(self.recorded(), identity, "the memory store"):
            return set()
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
        #: lines for damaged chunks `finalize` set aside
        self.finalize_set_aside: list[str] = []
        #: chunk -> (file stat key, provenance, rows): footers read, valid while unchanged
        self._footers: dict[int, tuple[tuple[int, int, int], dict[str, Any], int]] = {}
        #: chunk -> (file stat key, recorded checksum, problem or None): content checks
        #: done by this process, valid while the file is the same file
        self._verdicts: dict[int, tuple[tuple[int, int, int], str | None, str | None]] = {}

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

    def recorded(self) -> dict[str, Any] | None:
        return self.read_identity()

    def has_chunks(self) -> bool:
        # a live claim counts: its owner is computing a chunk of the plan there now
        return (any(CHUNK_RE.match(n) for n in self._names())
                or any(not c["gone"] for c in Claims(self.dir).active()))

    def open(self, identity: Mapping[str, Any], fresh: bool = False) -> None:
        old = self.read_identity()
        if not fresh and self._replan(old, identity, str(self.dir)):
            write_json_atomic(self.dir / SCENARIO_FILE, dict(identity))
            self.identity = dict(identity)
            return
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
        if old is None or self._replan(old, identity, str(self.dir)):
            self.identity = dict(identity)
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

    def claims(self) -> Claims:
        return Claims(self.dir, on_claim=lambda c: self.remove_temporaries([c]))

    def is_finished(self, c: int) -> bool:
        if not self.chunk_path(c).exists():
            return False
        try:
            self._check_footer(c)
        except (DamagedChunk, FileNotFoundError):
            return False
        return not self._known_problem(c)

    def set_aside(self, c: int, reason: str) -> str:
        """Move chunk `c`'s file into ``_quarantine/`` (never deleted); return its new path.

        Readers skip ``_*`` directories; ``_quarantine/log.jsonl`` records why. The
        manifest is removed first.
        """
        src = self.chunk_path(c)
        # the dataset is no longer complete: the manifest goes first (it also pins the
        # old file's checksum, which the recomputed chunk's provenance will not match)
        (self.dir / MANIFEST_FILE).unlink(missing_ok=True)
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
                                "at": stamp, "pid": os.getpid()}) + "\n")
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
            problem = self._known_problem(c)
            if problem:
                self.damaged[c] = problem
                continue
            done.add(c)
        return done

    def _stat_key(self, c: int) -> tuple[int, int, int] | None:
        try:
            st = os.stat(self.chunk_path(c))
        except FileNotFoundError:
            return None
        return (st.st_ino, st.st_size, st.st_mtime_ns)

    def _known_problem(self, c: int) -> str | None:
        """The content problem this process found in chunk `c`'s current file, if any."""
        v = self._verdicts.get(c)
        return v[2] if v is not None and v[0] == self._stat_key(c) else None

    def verify(self, chunks: Iterable[int] | None = None) -> dict[int, str]:
        """Check the content checksum of these chunk files (default all finished ones).

        Reads every page (`stoop.store.checksum.verify_file`); a file this process has
        already checked or written, and that has not changed since, is not read again.
        Returns chunk -> problem for the damaged ones (they then count as not finished).
        """
        done = self.finished()
        want = done if chunks is None else done & set(chunks)
        try:
            manifest = self.read_manifest() if want else None
        except DataError:  # an unreadable manifest pins nothing (finalize rewrites it)
            manifest = None
        pinned = {f["chunk"]: f.get("checksum") for f in (manifest or {}).get("files", [])}
        for c in sorted(want):
            key = self._stat_key(c)
            v = self._verdicts.get(c)
            if key is None or (v is not None and v[0] == key):
                continue
            try:
                rec, problem = checksum.verify_file(self.chunk_path(c))
            except FileNotFoundError:
                continue
            if problem is None and pinned.get(c) and pinned[c] != rec:
                problem = f"checksum differs from {MANIFEST_FILE}'s ({pinned[c][:24]}...)"
            self._verdicts[c] = (key, rec, problem)
        self.finished()
        return {c: r for c, r in self.damaged.items() if chunks is None or c in set(want)}

    def recorded_checksum(self, c: int) -> str | None:
        """The content checksum in chunk `c`'s footer (None: written before checksums)."""
        v = self._verdicts.get(c)
        if v is not None and v[0] == self._stat_key(c):
            return v[1]
        return checksum.recorded(pq.read_metadata(self.chunk_path(c)).metadata)

    def set_aside_damaged(self, chunks: Iterable[int] | None = None) -> list[str]:
        """Move damaged chunk files into ``_quarantine/`` (the sweep then reruns them).

        Damaged: an unreadable footer, or (for `chunks`, default every chunk) contents
        that fail their checksum (`verify`), so a resume never takes a corrupt file for
        finished.
        """
        self.verify(chunks)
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

    def _read_footer(self, c: int) -> tuple[dict[str, Any], int]:
        """Provenance and row count in chunk `c`'s footer, read once per file version."""
        path = self.chunk_path(c)
        key = self._stat_key(c)
        if key is None:
            raise FileNotFoundError(path)
        hit = self._footers.get(c)
        if hit is not None and hit[0] == key:
            return dict(hit[1]), hit[2]
        try:
            meta = pq.read_metadata(path)
        except FileNotFoundError:
            raise
        except (OSError, pa.ArrowException) as exc:
            raise DamagedChunk(f"{path}: unreadable Parquet footer ({exc})", str(exc)) from None
        prov = decode_metadata(meta.metadata, str(path))
        self._footers[c] = (key, prov, meta.num_rows)
        return dict(prov), meta.num_rows

    def _check_footer(self, c: int) -> dict[str, Any]:
        path = self.chunk_path(c)
        prov, num_rows = self._read_footer(c)
        want = chunk_of(c, self.identity["n"], self.identity["chunk"])
        got = (prov.get("config_hash"), prov.get("index_start"), prov.get("index_stop"),
               num_rows)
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
        meta = file_metadata(config_json, provenance)
        digest = checksum.content_digest(table, meta)
        table = table.replace_schema_metadata({**meta, CHECKSUM_KEY: digest.encode()})
        final = self.chunk_path(c)
        # pid plus a random token: two hosts' workers with the same pid (Dask retrying a
        # chunk it wrongly thinks lost) never share a temporary
        tmp = self.dir / f".{final.stem}.{os.getpid()}-{secrets.token_hex(4)}.tmp"
        try:
            with open(tmp, "wb") as f:
                pq.write_table(table, f, compression=self.compression,
                               write_page_checksum=True)
                f.flush()
                os.fsync(f.fileno())
            self._commit(c, tmp, final)
        except OSError as exc:  # pyarrow's write errors carry no file name: name the chunk
            tmp.unlink(missing_ok=True)
            if exc.filename or exc.errno is None:
                raise
            raise OSError(exc.errno, exc.strerror or str(exc), str(final)) from None
        except BaseException:
            tmp.unlink(missing_ok=True)
            raise
        _fsync_dir(self.dir)
        key = self._stat_key(c)
        if key is not None and checksum.recorded(
                pq.read_metadata(final).metadata) == digest:  # ours (or the same rows)
            self._verdicts[c] = (key, digest, None)
        return str(final)

    def _commit(self, c: int, tmp: Path, final: Path) -> None:
        """Give `tmp` the chunk's name, never replacing a finished chunk file.

        A hard link is an exclusive create: if another process finished the chunk first
        its file stays as it is (same rows, bit for bit) and ours is dropped. A file there
        that is not a finished chunk of this plan (damaged, an old plan's short chunk) is
        set aside first. File systems without hard links fall back to a rename.
        """
        for _ in range(3):
            try:
                os.link(tmp, final)
            except FileExistsError:
                try:
                    self._check_footer(c)
                    if not self._known_problem(c):
                        tmp.unlink(missing_ok=True)
                        return  # finished by another process: kept, not rewritten
                except FileNotFoundError:
                    continue
                except (DamagedChunk, DataError):
                    pass
                self.set_aside(c, "replaced: not a finished chunk of this plan")
                continue
            except OSError as exc:
                if exc.errno not in (errno.EPERM, errno.ENOTSUP, errno.EOPNOTSUPP,
                                     errno.EXDEV, errno.EMLINK, errno.ENOSYS):
                    raise
                os.replace(tmp, final)  # no hard links here
                return
            tmp.unlink()
            return
        os.replace(tmp, final)

    def remove_temporaries(self, chunks: Iterable[int]) -> list[str]:
        """Temporaries of these chunks, and JSON temporaries of killed writers.

        A chunk's temporary is left alone while another live process holds the chunk's
        claim (a concurrent sweep writing it, `stoop.store.claims`). A ``_manifest.json``
        / ``_scenario.json`` temporary is removed when its writer is dead: a pid of this
        host that no longer runs, or any host's after an hour (a JSON write takes
        milliseconds); a live writer's is left alone.
        """
        mine = set(chunks)
        removed = []
        host = socket.gethostname()
        claims = self.claims()
        for name in self._names():
            m = TMP_RE.match(name)
            j = JSON_TMP_RE.match(name)
            ours = (bool(m) and int(m.group(1)) in mine
                    and not claims.live_elsewhere(int(m.group(1))))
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
        """Write the manifest if every chunk is there and passes its checksum.

        Chunks this process has not checked or written are verified first (the Dask
        client, the last SLURM shard); a damaged one is set aside and the dataset stays
        incomplete (the next run recomputes it).
        """
        if len(self.finished()) != self.identity["n_chunks"]:
            return False
        if self.verify():
            self.finalize_set_aside = self.set_aside_damaged()
            return False
        done = self.finished()
        if len(done) != self.identity["n_chunks"]:
            return False
        files = []
        for c in sorted(done):
            ch = chunk_of(c, self.identity["n"], self.identity["chunk"])
            files.append({"chunk": c, "path": self.chunk_path(c).name, "index_start": ch.start,
                          "index_stop": ch.stop, "rows": ch.size,
                          "checksum": self.recorded_checksum(c)})
        manifest = {
            "format": FORMAT_VERSION, "complete": True, "rows": self.identity["n"],
            "config_hash": self.identity["config_hash"],
            "kernel_id": compat.recorded_identity(self.identity), "files": files,
        }
        write_json_atomic(self.dir / MANIFEST_FILE, manifest)
        return True

    def read_manifest(self) -> dict[str, Any] | None:
        """The `_manifest.json` of the directory, or None."""
        try:
            return json.loads((self.dir / MANIFEST_FILE).read_text())
        except FileNotFoundError:
            return None
        except (OSError, json.JSONDecodeError) as exc:
            raise DataError(f"{self.dir / MANIFEST_FILE}: unreadable ({exc})") from None

    def describe(self, verify: bool = True) -> dict[str, Any]:
        """What the directory holds (for `stoop info`).

        With `verify` every finished chunk's contents are checked against its checksum
        (and the manifest's, when there is one); a failing chunk is listed as damaged and
        counted missing. Without it only the footers are read.
        """
        ident = self.read_identity()
        if ident is None:
            raise DataError(f"{self.dir}: no {SCENARIO_FILE}; not a stoop results directory")
        self.identity = ident
        done = self.finished()
        if verify:
            self.verify()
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
                   for c, r in sorted(self.damaged.items())]
        return {
            "damaged": damaged, "quarantined": self.quarantined(),
            "kernel": kernel_status(
                ident,
                ident.get("config", {}).get("run", {}).get("kernel", "scalar"),
            ),
            "directory": str(self.dir), "identity": ident, "rows": rows,
            "finished": sorted(done), "missing": missing,
            "finished_text": ranges_text(done), "missing_text": ranges_text(missing),
            "temporaries": self.temporaries(),
            "claims": self.claims().active(),
            "verified": verify,
            "manifest": (self.dir / MANIFEST_FILE).is_file(),
            "hosts": sorted(h for h in hosts if h),
            "stoop_versions": sorted(v for v in versions if v),
            "git_commits": sorted(g for g in commits if g),
        }


def _dead_writer(path: Path, host: str | None, pid: int, this_host: str) -> bool:
    """Whether the process that owns temporary `path` can no longer finish it."""
    try:
        age = time.time() - path.stat().st_mtime
    except FileNotFoundError:
        return False
    return owner_gone(host, pid, age, STALE_JSON_TMP_S, this_host)
