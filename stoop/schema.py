"""The results format, defined once: outcomes, columns, units, version, file metadata.

Every producer (the kernel's `RESULT_DTYPE` rows, `stoop.store` chunk files,
`stoop.analysis.synthetic`) and every reader (`stoop.store.open_results`, and through it
`stoop analyze`, `stoop info`, `stoop reproduce`) takes the layout from here, as OpenMC's
statepoint format lives in one module.

A results file is a Parquet table of `COLUMNS` (`arrow_schema()`, units and
descriptions in the field metadata) whose key-value metadata holds ``stoop.format``
(`FORMAT_VERSION`), ``stoop.config`` (the resolved config, JSON) and
``stoop.provenance`` (JSON). Readers refuse a format they do not know.
"""

from __future__ import annotations

import json
from collections.abc import Mapping
from typing import Any

import numpy as np
import pyarrow as pa

from stoop.codes import CATCH, OUTCOME_CODES
from stoop.errors import DataError

#: Version of the file layout; bump it when a reader of the old layout would misread.
FORMAT_VERSION = 1

#: Outcome names, indexed by the kernel's outcome codes (stoop.codes).
OUTCOMES = tuple(sorted(OUTCOME_CODES, key=OUTCOME_CODES.__getitem__))

#: One engagement as the kernel returns it (MODEL §8 record plus `n_steps`).
RESULT_DTYPE = np.dtype(
    [
        ("index", np.int64),
        ("N", np.float64),
        ("altitude", np.float64),
        ("distance", np.float64),
        ("azimuth", np.float64),
        ("outcome", np.int8),
        ("t_end", np.float64),
        ("min_distance", np.float64),
        ("t_min_distance", np.float64),
        ("falcon_speed_at_min", np.float64),
        ("prey_speed_at_min", np.float64),
        ("falcon_max_speed", np.float64),
        ("n_steps", np.int64),
    ]
)

#: Column order of a results file: the RESULT_DTYPE fields plus `catch` after `outcome`.
COLUMNS = (
    "index", "N", "altitude", "distance", "azimuth", "outcome", "catch", "t_end",
    "min_distance", "t_min_distance", "falcon_speed_at_min", "prey_speed_at_min",
    "falcon_max_speed", "n_steps",
)
UNITS = {
    "index": "", "N": "1", "altitude": "m", "distance": "m", "azimuth": "rad", "outcome": "",
    "catch": "", "t_end": "s", "min_distance": "m", "t_min_distance": "s",
    "falcon_speed_at_min": "m/s", "prey_speed_at_min": "m/s", "falcon_max_speed": "m/s",
    "n_steps": "1",
}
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
_TYPES = {"index": pa.int64(), "outcome": OUTCOME_TYPE, "catch": pa.bool_(), "n_steps": pa.int64()}

#: Key-value metadata keys of a results file.
FORMAT_KEY = b"stoop.format"
CONFIG_KEY = b"stoop.config"
PROVENANCE_KEY = b"stoop.provenance"
#: The content checksum (stoop.store.checksum): rows, config and provenance.
CHECKSUM_KEY = b"stoop.checksum"


def _field(name: str, typ: pa.DataType) -> pa.Field:
    return pa.field(
        name, typ, nullable=False,
        metadata={"unit": UNITS.get(name, ""), "description": DESCRIPTIONS[name]},
    )


def arrow_schema() -> pa.Schema:
    """Arrow schema of a results file, units in the field metadata."""
    return pa.schema([_field(c, _TYPES.get(c, pa.float64())) for c in COLUMNS])


#: The Hive partition levels of a results directory, in order, with their types
#: (stoop.config.Scenario.labels). The directory names carry `repr` of the floats.
PARTITION_FIELDS = (("scenario", pa.string()), ("prey", pa.string()), ("tau", pa.float64()),
                    ("xi", pa.float64()), ("chi", pa.float64()))


def partitioning() -> Any:
    """A typed Hive partitioning for reading a results directory with pandas or pyarrow.

    pyarrow infers partition values only as int32 or string, so a bare
    ``pd.read_parquet("results")`` returns tau, xi and chi as categorical strings; with
    this they are float64::

        pd.read_parquet("results", partitioning=stoop.schema.partitioning())
        pyarrow.dataset.dataset("results", partitioning=stoop.schema.partitioning())
    """
    import pyarrow.dataset as ds

    return ds.partitioning(pa.schema(list(PARTITION_FIELDS)), flavor="hive")


def outcome_array(codes: np.ndarray) -> pa.DictionaryArray:
    """Outcome codes as the file's dictionary column (names in `OUTCOMES` order)."""
    codes = np.ascontiguousarray(codes, dtype=np.int8)
    if codes.size and (codes.min() < 0 or codes.max() >= len(OUTCOMES)):
        raise DataError(f"kernel returned outcome codes outside 0..{len(OUTCOMES) - 1}")
    return pa.DictionaryArray.from_arrays(pa.array(codes), pa.array(OUTCOMES))


def results_to_table(results: np.ndarray) -> pa.Table:
    """RESULT_DTYPE rows -> an Arrow table of `arrow_schema()` (outcome as a dictionary)."""
    cols = {}
    for c in COLUMNS:
        if c == "outcome":
            cols[c] = outcome_array(results["outcome"])
        elif c == "catch":
            cols[c] = pa.array(np.asarray(results["outcome"]) == CATCH)
        else:
            cols[c] = pa.array(np.ascontiguousarray(results[c]))
    return pa.Table.from_pydict(cols, schema=arrow_schema())


def file_metadata(config_json: str, provenance: Mapping[str, Any]) -> dict[bytes, bytes]:
    """Key-value metadata of a results file: format, resolved config, provenance."""
    return {
        FORMAT_KEY: str(FORMAT_VERSION).encode(),
        CONFIG_KEY: config_json.encode(),
        PROVENANCE_KEY: json.dumps(dict(provenance), sort_keys=True).encode(),
    }


def check_format(meta: Mapping[bytes, bytes] | None, where: str) -> bool:
    """True for a stoop results file of this format, False for a file without stoop metadata.

    Raises
    ------
    DataError
        For a stoop file of another format version (openmc statepoint: refuse, never guess).
    """
    fmt = (meta or {}).get(FORMAT_KEY)
    if fmt is None:
        return False
    if fmt.decode() != str(FORMAT_VERSION):
        raise DataError(
            f"{where}: results format {fmt.decode()}, this stoop reads format {FORMAT_VERSION}"
        )
    return True


def decode_metadata(meta: Mapping[bytes, bytes] | None, where: str) -> dict[str, Any]:
    """Provenance (with its "config") of a results file, refusing unknown format versions."""
    if not check_format(meta, where):
        raise DataError(f"{where}: not a stoop results file (no stoop.format metadata)")
    assert meta is not None
    prov = json.loads(meta[PROVENANCE_KEY])
    prov["config"] = json.loads(meta[CONFIG_KEY])
    return prov


def decode_config(meta: Mapping[bytes, bytes] | None) -> dict[str, Any] | None:
    """The resolved config of a file's metadata, or None (absent or unreadable)."""
    raw = (meta or {}).get(CONFIG_KEY)
    if raw is None:
        return None
    try:
        cfg = json.loads(raw)
    except (ValueError, TypeError):
        return None
    return cfg if isinstance(cfg, dict) else None
