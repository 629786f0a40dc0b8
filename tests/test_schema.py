"""stoop.schema: the results format, defined once; every producer and reader agrees."""

from __future__ import annotations

import numpy as np
import pyarrow as pa
import pytest

from stoop import codes, schema
from stoop.errors import DataError
from stoop.kernel import CATCH, ERROR, NEAR_MISS, OUTCOMES, RESULT_DTYPE, TIMEOUT


def test_outcome_names_indexed_by_kernel_codes() -> None:
    assert OUTCOMES is schema.OUTCOMES and RESULT_DTYPE is schema.RESULT_DTYPE
    for name, code in codes.OUTCOME_CODES.items():
        assert OUTCOMES[code] == name
    assert (OUTCOMES[CATCH], OUTCOMES[NEAR_MISS], OUTCOMES[TIMEOUT], OUTCOMES[ERROR]) == (
        "catch", "near_miss", "timeout", "error")


def test_columns_are_the_dtype_plus_catch_with_units_and_descriptions() -> None:
    assert [c for c in schema.COLUMNS if c != "catch"] == list(RESULT_DTYPE.names)
    assert set(schema.UNITS) == set(schema.DESCRIPTIONS) == set(schema.COLUMNS)
    f = schema.arrow_schema().field("falcon_speed_at_min")
    assert f.metadata[b"unit"] == b"m/s"


def test_table_from_rows() -> None:
    rows = np.zeros(4, RESULT_DTYPE)
    rows["outcome"] = [CATCH, TIMEOUT, NEAR_MISS, ERROR]
    t = schema.results_to_table(rows)
    assert t.schema.equals(schema.arrow_schema())
    assert t["outcome"].to_pylist() == ["catch", "timeout", "near_miss", "error"]
    assert t["catch"].to_pylist() == [True, False, False, False]
    rows["outcome"][0] = 9
    with pytest.raises(DataError, match="outcome codes outside 0..3"):
        schema.results_to_table(rows)


def test_metadata_round_trip_and_version_check() -> None:
    meta = schema.file_metadata('{"seed": 1}', {"kernel_hash": "abc"})
    prov = schema.decode_metadata(meta, "f")
    assert prov == {"kernel_hash": "abc", "config": {"seed": 1}}
    assert schema.check_format(meta, "f") and not schema.check_format({}, "f")
    assert schema.decode_config(meta) == {"seed": 1} and schema.decode_config(None) is None
    with pytest.raises(DataError, match="results format 99, this stoop reads format 1"):
        schema.check_format({schema.FORMAT_KEY: b"99"}, "f")
    with pytest.raises(DataError, match="not a stoop results file"):
        schema.decode_metadata({}, "f")


def test_outcome_array_dictionary() -> None:
    a = schema.outcome_array(np.array([0, 3], np.int8))
    assert a.type == schema.OUTCOME_TYPE and isinstance(a, pa.DictionaryArray)


def test_synthetic_data_is_a_valid_results_directory(tmp_path) -> None:
    from stoop.analysis.synthetic import SYNTHETIC_KERNEL, write_synthetic
    from stoop.store import ParquetStore, open_results

    paths = write_synthetic(tmp_path, 2500, seed=1, chunk_rows=1000)
    assert len(paths) == 3
    res = open_results(tmp_path)
    (sd,) = res.scenarios
    assert sd.complete and sd.rows == 2500 and sd.manifest is not None
    assert sd.identity["kernel_id"] == SYNTHETIC_KERNEL and not res.notes
    desc = ParquetStore(sd.directory).describe()  # a store reads (and checks) its footers
    assert desc["rows"] == 2500 and desc["missing"] == []
    t = res.read(["outcome", "catch", "n_steps"])
    assert t.num_rows == 2500 and t.schema.field("outcome").type == schema.OUTCOME_TYPE
    assert t["catch"].to_pylist() == [o == "catch" for o in t["outcome"].to_pylist()]
