"""Engagement i is the same whatever threads, chunking, batch split, shards (MODEL §9)."""

from __future__ import annotations

import pyarrow as pa
import pytest

from stoop.config import scenario_from_dict
from stoop.plan import Shard
from stoop.store import MemoryStore
from stoop.sweep import Sweep

N = 48


def scenario(chunk: int, out: str = "results"):
    return scenario_from_dict({
        "name": "det", "n": N, "seed": 2024, "chunk": chunk, "out": out,
        "sampling": {"altitude": [0.0, 40.0], "distance": [0.0, 40.0]},
        "integration": {"t_max": 1.5},
    })


def data(sw: Sweep) -> pa.Table:
    """All rows, index order (chunk size decides the files, not the data)."""
    for _ in sw.run():
        pass
    return sw.store.read()


@pytest.fixture(scope="module")
def reference() -> pa.Table:
    t = data(Sweep(scenario(N), MemoryStore(), threads=1))
    assert t.column("index").to_pylist() == list(range(N))
    assert len(set(t.column("outcome").to_pylist())) >= 2  # not a degenerate check
    return t


@pytest.mark.parametrize("threads", [1, 2])
@pytest.mark.parametrize("chunk", [7, 48])
def test_threads_and_chunk_sizes(reference, threads, chunk):
    assert data(Sweep(scenario(chunk), MemoryStore(), threads=threads)).equals(reference)


def test_tiny_batches(reference):
    # target_batch_s ~ 0 gives kernel calls of 8 engagements that cross no chunk boundary.
    sw = Sweep(scenario(10), MemoryStore(), threads=2, target_batch_s=1e-9)
    assert data(sw).equals(reference)


def test_union_of_shards_equals_the_unsharded_run(tmp_path, reference):
    sc = scenario(5, out=str(tmp_path))  # 10 chunks over 3 shards: 4 + 3 + 3
    parts = []
    for i in range(3):
        sw = Sweep(sc, shard=Shard(i, 3), threads=1)
        for _ in sw.run():
            pass
        assert sw.complete == (i == 2)  # only the last shard completes the dataset
        parts.append({c.id for c in sw.chunks})
    assert set().union(*parts) == set(range(10)) and sum(map(len, parts)) == 10
    assert Sweep(sc).store.read().equals(reference)
