"""A chunk's content checksum: what `ParquetStore` records and every verifier recomputes.

The digest is SHA-256 over the decoded rows (every column, in schema order: name, type,
length, null mask, values) and over the stoop metadata the file carries besides it (the
resolved config and the provenance). It is stored in the file's own key-value metadata
(``stoop.checksum``) and in ``_manifest.json``, so `stoop info`, a resumed sweep, the
SLURM verify job, the Dask client and the analysis all check the same thing.

Why our own digest and not only Parquet's page CRCs (measured with pyarrow 26, see
docs/sweep.md, "Checksums"): a page CRC covers a page's bytes but not the footer's
key-value metadata (a flipped digit in the config or provenance goes unseen), is checked
only by readers that ask for it (pandas and `pyarrow.dataset` do not by default), and
cannot be pinned in the manifest. The files also carry page CRCs, so any Parquet reader
that enables verification finds a damaged page too; ours is the check stoop relies on.
"""

from __future__ import annotations

import hashlib
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq

from stoop.schema import CHECKSUM_KEY, CONFIG_KEY, PROVENANCE_KEY

#: The digest's name and version, the prefix of every recorded checksum: a change to what
#: is hashed gets a new prefix, so old files are never misjudged.
ALGORITHM = "sha256-rows-1"


def _u64(x: int) -> bytes:
    return int(x).to_bytes(8, "little")


def _column_bytes(h: Any, name: str, arr: pa.Array) -> None:
    if pa.types.is_dictionary(arr.type):  # the values, not how the writer encoded them
        arr = arr.dictionary_decode()
    h.update(_u64(len(name)) + name.encode() + str(arr.type).encode() + b"\0" + _u64(len(arr)))
    if arr.null_count:
        h.update(b"N" + np.packbits(arr.is_null().to_numpy(zero_copy_only=False)).tobytes())
        arr = arr.fill_null(pa.scalar("" if pa.types.is_string(arr.type) else 0, arr.type))
    if pa.types.is_string(arr.type) or pa.types.is_binary(arr.type):
        offs = np.frombuffer(arr.buffers()[1], np.int32)[arr.offset:arr.offset + len(arr) + 1]
        data = arr.buffers()[2]
        h.update((offs - offs[0]).tobytes())
        if data is not None:
            h.update(memoryview(data)[int(offs[0]):int(offs[-1])])
    else:
        h.update(np.ascontiguousarray(arr.to_numpy(zero_copy_only=False)).tobytes())


def content_digest(table: pa.Table, meta: Mapping[bytes, bytes] | None) -> str:
    """``sha256-rows-1:<hex>`` of `table`'s rows and the config/provenance in `meta`."""
    h = hashlib.sha256()
    for key in (CONFIG_KEY, PROVENANCE_KEY):
        v = (meta or {}).get(key, b"")
        h.update(_u64(len(key)) + key + _u64(len(v)) + v)
    for name, col in zip(table.column_names, table.columns, strict=True):
        arr = col.combine_chunks() if col.num_chunks != 1 else col.chunk(0)
        _column_bytes(h, name, arr)
    return f"{ALGORITHM}:{h.hexdigest()}"


def recorded(meta: Mapping[bytes, bytes] | None) -> str | None:
    """The checksum a file's footer records (None: written before checksums)."""
    raw = (meta or {}).get(CHECKSUM_KEY)
    return raw.decode() if raw is not None else None


def verify_file(path: str | Path) -> tuple[str | None, str | None]:
    """Read every page of `path` and check its content against the recorded checksum.

    Returns
    -------
    (checksum, problem)
        The recorded checksum (None if the file has none: nothing to compare, the footer
        checks stand) and None when the file is sound, else a short reason.

    Raises
    ------
    FileNotFoundError
        The file is gone (set aside by another process since it was listed).
    """
    try:
        # page CRCs too: a damaged page is named as such, before the digest
        pf = pq.ParquetFile(path, page_checksum_verification=True)
        meta = pf.schema_arrow.metadata
        table = pf.read()
    except FileNotFoundError:
        raise
    except Exception as exc:  # pyarrow raises OSError, ArrowException and others here
        first = (str(exc).strip().splitlines() or [""])[0][:160]
        return None, f"unreadable data: {first}"
    want = recorded(meta)
    if want is None:
        return None, None
    if not want.startswith(ALGORITHM + ":"):
        return want, None  # a newer digest this stoop cannot recompute: not judged
    got = content_digest(table, meta)
    if got != want:
        return want, (f"content checksum mismatch: the file records {want[:24]}..., "
                      f"its contents give {got[:24]}...")
    return want, None
