"""Result storage: the writer, the one reader, and the text of a config difference.

* `stoop.store.writer`: the `Store` interface, `ParquetStore` (one scenario's Hive
  partition directory of Parquet chunk files, written atomically) and `MemoryStore`.
* `stoop.store.reader`: `open_results`, the one reader of a results tree (`stoop analyze`,
  `stoop info`, `stoop reproduce`, a notebook), and `prefix_rows`.
* `stoop.store.identity`: what may resume or extend a directory, and how its kernel
  relates to this checkout's (every kernel-identity check, in one place).
* `stoop.store.difference`: `describe_difference`, the keys where two configs differ.

The names below are the package's interface (``from stoop.store import open_results``).
A test that patches a function patches it where it is used, in its submodule.
"""

from __future__ import annotations

from stoop.plan import n_chunks
from stoop.schema import (
    COLUMNS,
    FORMAT_VERSION,
    decode_metadata,
    file_metadata,
    results_to_table,
)
from stoop.store.difference import IMPLICIT_BEFORE, describe_difference
from stoop.store.identity import check_identity, extended_identity, kernel_status, plan_hashes
from stoop.store.reader import (
    DataFile,
    Results,
    ScenarioDir,
    file_columns,
    find_scenarios,
    open_results,
    prefix_rows,
    read_file,
)
from stoop.store.writer import (
    CHUNK_RE,
    JSON_TMP_RE,
    MANIFEST_FILE,
    QUARANTINE_DIR,
    SCENARIO_FILE,
    STALE_JSON_TMP_S,
    TMP_RE,
    DamagedChunk,
    MemoryStore,
    ParquetStore,
    Store,
    schema,
    write_json_atomic,
)

__all__ = [
    "CHUNK_RE", "COLUMNS", "FORMAT_VERSION", "IMPLICIT_BEFORE", "JSON_TMP_RE", "MANIFEST_FILE",
    "QUARANTINE_DIR", "SCENARIO_FILE", "STALE_JSON_TMP_S", "TMP_RE", "DamagedChunk", "DataFile",
    "MemoryStore", "ParquetStore", "Results", "ScenarioDir", "Store", "check_identity",
    "decode_metadata", "describe_difference", "extended_identity", "file_columns",
    "file_metadata", "find_scenarios", "kernel_status", "n_chunks", "open_results",
    "plan_hashes", "prefix_rows", "read_file", "results_to_table", "schema",
    "write_json_atomic",
]
