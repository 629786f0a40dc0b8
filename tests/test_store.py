"""Stores: the same semantics in memory and on disk; Parquet layout, footers, refusals."""

from __future__ import annotations

import json
import os
from pathlib import Path

import numpy as np
import pyarrow as pa
import pyarrow.dataset as ds
import pyarrow.parquet as pq
import pytest

from stoop.config import scenario_from_dict
from stoop.errors import DataError
from stoop.plan import chunk_of
from stoop.schema import OUTCOMES, RESULT_DTYPE, UNITS
from stoop.store import (
    COLUMNS,
    MANIFEST_FILE,
    SCENARIO_FILE,
    MemoryStore,
    ParquetStore,
    find_scenarios,
    results_to_table,
)
from stoop.sweep import identity

N, CHUNK = 25, 10  # three chunks: 10, 10, 5


def scenario(**run):
    return scenario_from_dict({"name": "s", "n": N, "seed": 3, "chunk": CHUNK, **run})


def fake_rows(start: int, stop: int, seed: int = 0) -> np.ndarray:
    """Synthetic RESULT_DTYPE rows (store tests need data, not physics)."""
    rng = np.random.default_rng([seed, start])
    r = np.zeros(stop - start, RESULT_DTYPE)
    r["index"] = np.arange(start, stop)
    for name in RESULT_DTYPE.names:
        if RESULT_DTYPE[name] == np.float64:
            r[name] = rng.random(stop - start)
    r["outcome"] = rng.integers(0, len(OUTCOMES), stop - start)
    r["n_steps"] = rng.integers(1, 10**5, stop - start)
    return r


def prov(c: int, ident: dict) -> dict:
    ch = chunk_of(c, ident["n"], ident["chunk"])
    return {"config_hash": ident["config_hash"], "index_start": ch.start, "index_stop": ch.stop}


@pytest.fixture(params=["memory", "parquet"])
def store(request, tmp_path):
    sc = scenario()
    return MemoryStore() if request.param == "memory" else ParquetStore(tmp_path / sc.partition)


def fill(store, ident, chunks):
    for c in chunks:
        ch = chunk_of(c, ident["n"], ident["chunk"])
        store.write_chunk(c, results_to_table(fake_rows(ch.start, ch.stop)), prov(c, ident))


def test_write_read_finished_missing_finalize(store):
    ident = identity(scenario())
    store.open(ident)
    assert store.finished() == set() and store.missing() == [0, 1, 2]
    fill(store, ident, [2, 0])
    assert store.finished() == {0, 2} and store.missing() == [1]
    assert store.finalize() is False
    fill(store, ident, [1])
    assert store.finalize() is True
    t = store.read()
    assert t.column("index").to_pylist() == list(range(N))
    expected = np.concatenate([fake_rows(0, 10), fake_rows(10, 20), fake_rows(20, 25)])
    np.testing.assert_array_equal(t.column("t_end").to_numpy(), expected["t_end"])
    table, p = store.read_chunk(1)
    assert p["index_start"] == 10 and p["config"]["run"]["n"] == N


def test_reopen_same_identity_resumes_and_other_config_is_refused(store):
    ident = identity(scenario())
    store.open(ident)
    fill(store, ident, [0])
    store.open(identity(scenario()))  # same config: fine, keeps the chunk
    assert store.finished() == {0}
    other = identity(scenario(seed=4))
    with pytest.raises(
        DataError, match=r"different config: config_hash .*run\.seed: 3 -> 4.*--fresh"
    ):
        store.open(other)
    with pytest.raises(DataError, match=r"different config"):
        store.peek(other)
    store.open(other, fresh=True)
    assert store.finished() == set()


def test_kernel_change_is_refused(store):
    ident = identity(scenario())
    store.open(ident)
    fill(store, ident, [0])  # with no chunk there, another plan would simply replace it
    changed = dict(ident, kernel_id="scalar-" + "0" * 16)
    with pytest.raises(DataError, match=r"different kernel \(its results differ\): kernel "
                                        r"lanes-\w+ there, scalar-0{16} here"):
        store.open(changed)


def test_a_plan_with_no_chunk_is_replanned_and_says_so(store):
    """An interrupted first run (identity written, no chunk finished) may be re-planned
    with another config or kernel without --fresh: nothing finished is discarded."""
    ident = identity(scenario())
    store.open(ident)
    other = dict(ident, kernel_id="scalar-" + "0" * 16, config_hash="e" * 64)
    store.open(other)
    assert store.identity["config_hash"] == "e" * 64
    assert any("re-planned" in n and "no finished chunk" in n for n in store.notes)


def test_table_schema_units_outcome_and_catch():
    rows = fake_rows(0, 50)
    t = results_to_table(rows)
    assert tuple(t.column_names) == COLUMNS
    assert t.schema.field("outcome").type == pa.dictionary(pa.int8(), pa.string())
    names = [OUTCOMES[c] for c in rows["outcome"]]
    assert t.column("outcome").to_pylist() == names
    assert t.column("catch").to_pylist() == [x == "catch" for x in names]
    for c in ("altitude", "t_end", "falcon_speed_at_min"):
        assert t.schema.field(c).metadata[b"unit"].decode() == UNITS[c]
    assert UNITS["falcon_speed_at_min"] == "m/s"
    bad = rows.copy()
    bad["outcome"][0] = 7
    with pytest.raises(DataError, match=r"outcome codes outside 0\.\.3"):
        results_to_table(bad)


def test_parquet_layout_dataset_and_manifest(tmp_path):
    sc = scenario()
    ident = identity(sc)
    st = ParquetStore(tmp_path / sc.partition)
    st.open(ident)
    fill(st, ident, [0, 1, 2])
    assert st.finalize()
    names = sorted(os.listdir(st.dir))
    assert names == [MANIFEST_FILE, SCENARIO_FILE] + [f"chunk-{c:06d}.parquet" for c in range(3)]
    man = json.loads((st.dir / MANIFEST_FILE).read_text())
    assert [f["rows"] for f in man["files"]] == [10, 10, 5] and man["complete"]
    d = ds.dataset(tmp_path, format="parquet", partitioning="hive")
    t = d.to_table()
    assert t.num_rows == N
    assert set(t.column("scenario").to_pylist()) == {"s"}
    assert set(t.column("prey").to_pylist()) == {"jinking"}
    assert set(t.column("tau").to_pylist()) == {"0.05"}
    meta = pq.read_metadata(st.chunk_path(1)).metadata
    assert json.loads(meta[b"stoop.config"]) == sc.resolved()


def test_temporaries_are_invisible_and_only_own_chunks_are_removed(tmp_path):
    sc = scenario()
    ident = identity(sc)
    st = ParquetStore(tmp_path / sc.partition)
    st.open(ident)
    fill(st, ident, [0])
    (st.dir / ".chunk-000001.123.tmp").write_bytes(b"half a parquet file")
    (st.dir / ".chunk-000002.456.tmp").write_bytes(b"another shard's file")
    assert ds.dataset(tmp_path, format="parquet", partitioning="hive").to_table().num_rows == 10
    assert st.finished() == {0}
    removed = st.remove_temporaries([1])
    assert [Path(p).name for p in removed] == [".chunk-000001.123.tmp"]
    assert st.temporaries() == [".chunk-000002.456.tmp"]


def test_footer_mismatch_and_unknown_format_are_refused(tmp_path):
    sc = scenario()
    ident = identity(sc)
    st = ParquetStore(tmp_path / sc.partition)
    st.open(ident)
    # A file of the wrong index range under chunk 1's name.
    st.write_chunk(1, results_to_table(fake_rows(0, 10)), prov(0, ident))
    with pytest.raises(DataError, match=r"chunk-000001\.parquet: footer says .*indices \[0, 10\)"):
        st.finished()
    t = results_to_table(fake_rows(10, 20)).replace_schema_metadata(
        {b"stoop.format": b"99", b"stoop.config": b"{}", b"stoop.provenance": b"{}"}
    )
    pq.write_table(t, st.chunk_path(1))
    with pytest.raises(DataError, match=r"results format 99, this stoop reads format 1"):
        st.finished()


def test_chunks_without_scenario_file_are_refused(tmp_path):
    sc = scenario()
    d = tmp_path / sc.partition
    d.mkdir(parents=True)
    pq.write_table(results_to_table(fake_rows(0, 10)), d / "chunk-000000.parquet")
    with pytest.raises(DataError, match=r"holds chunk files but no _scenario\.json"):
        ParquetStore(d).open(identity(sc))


def test_describe_and_find(tmp_path):
    sc = scenario()
    ident = identity(sc)
    st = ParquetStore(tmp_path / sc.partition)
    st.open(ident)
    fill(st, ident, [0, 2])
    found = find_scenarios(tmp_path)
    assert [f.dir for f in found] == [st.dir]
    d = found[0].describe()
    assert (d["rows"], d["finished"], d["missing"], d["manifest"]) == (15, [0, 2], [1], False)
    with pytest.raises(DataError, match=r"no such directory"):
        find_scenarios(tmp_path / "nothing")


def test_directory_of_the_old_baseline_is_refused_naming_the_reading(store):
    """A directory made before the readings existed (no [flight], no vision_noise) ran the old
    baseline; opening it under the new one names the readings that changed and offers --fresh."""
    old = identity(scenario())
    cfg = json.loads(json.dumps(old["config"]))
    del cfg["flight"]
    del cfg["guidance"]["vision_noise"]
    del cfg["guidance"]["xi_time"]
    old = dict(old, config=cfg, config_hash="f" * 64)
    store.open(old)
    fill(store, old, [0])  # a directory with results of the old baseline
    msg = r"flight\.mode_rule: 'paper_text' \(before the key existed\) -> 'code'"
    with pytest.raises(DataError, match=msg) as exc:
        store.open(identity(scenario()))
    text = str(exc.value)
    assert "guidance.vision_noise: 'per_sample' (before the key existed) -> 'rate_bounded'" in text
    assert "xi_time" not in text  # same value as before: not a change
    assert "--fresh" in text


def test_prefix_rows_are_the_kernel_rows_of_the_first_n_engagements(tmp_path):
    """stoop.store.prefix_rows: rows 0..n-1 across chunks, outcome codes, refused past n."""
    from stoop.kernel import run_batch
    from stoop.sampling import draw_strategies
    from stoop.store import prefix_rows
    from stoop.sweep import Sweep

    sc = scenario_from_dict({"name": "p", "n": 30, "seed": 5, "chunk": 10, "out": str(tmp_path),
                             "integration": {"t_max": 0.5}})
    for _ in Sweep(sc).run():
        pass
    rows, ident, wall = prefix_rows(tmp_path / "scenario=p", 25)
    want = run_batch(sc.model, draw_strategies(sc.ranges, sc.seed, 0, 25), sc.seed,
                     kernel=sc.kernel)
    assert rows.tobytes() == want.tobytes()
    assert ident["name"] == "p" and wall > 0.0
    with pytest.raises(DataError, match="only 30 of engagements 0..30"):
        prefix_rows(tmp_path / "scenario=p", 31)


def test_extension_keeps_full_chunks_and_reruns_the_short_one(store):
    ident = identity(scenario())  # n 25: chunks 10, 10, 5
    store.open(ident)
    fill(store, ident, [0, 1, 2])
    assert store.finalize() is True
    bigger = identity(scenario(n=40))
    assert store.peek(bigger) == {0, 1}  # the short chunk 2 is rerun at full size
    store.open(bigger)
    assert store.finished() == {0, 1} and store.missing() == [2, 3]
    assert store.identity["n"] == 40 and [e["n"] for e in store.identity["extended"]] == [N]
    fill(store, store.identity, [2, 3])
    assert store.finalize() is True
    assert store.read().column("index").to_pylist() == list(range(40))
    with pytest.raises(DataError, match=r"n = 30 would shrink it.*--n 40"):
        store.open(identity(scenario(n=30)))
    with pytest.raises(DataError, match=r"chunk = 10; here chunk = 5.*--chunk 10"):
        store.open(identity(scenario(n=80, chunk=5)))


def test_json_temporaries_of_dead_writers_are_removed(tmp_path):
    import socket
    import subprocess
    import sys

    st = ParquetStore(tmp_path / "p")
    st.open(identity(scenario()))
    dead = subprocess.run([sys.executable, "-c", "import os; print(os.getpid())"],
                          capture_output=True, text=True).stdout.strip()
    host = socket.gethostname()
    names = {
        f"._manifest.json.{host}.{dead}.tmp": True,  # killed while writing the manifest
        f"._manifest.json.{dead}.tmp": True,  # the same, named before hosts were
        f"._manifest.json.{host}.1.tmp": False,  # pid 1 is alive: a writer at work
        f"._manifest.json.other-node.{dead}.tmp": False,  # another host's: cannot tell
    }
    for n in names:
        (st.dir / n).write_text("{")
    old = st.dir / "._scenario.json.other-node.7.tmp"
    old.write_text("{")
    os.utime(old, (0, 0))  # over an hour old: dead whatever its host
    removed = {Path(p).name for p in st.remove_temporaries([])}
    assert removed == {n for n, gone in names.items() if gone} | {old.name}
    assert set(st.temporaries()) == {n for n, gone in names.items() if not gone}
