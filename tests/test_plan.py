"""stoop.plan: chunk boundaries, shards covering every chunk once, and their text."""

from __future__ import annotations

import pytest

from stoop.errors import ConfigError
from stoop.plan import Chunk, Shard, chunk_of, n_chunks, plan, ranges_text


@pytest.mark.parametrize("n, k, want", [(25, 10, 3), (30, 10, 3), (1, 10, 1), (10, 1, 10)])
def test_n_chunks(n, k, want) -> None:
    assert n_chunks(n, k) == want


def test_chunk_boundaries_tile_the_index_space() -> None:
    chunks = plan(25, 10)
    assert chunks == [Chunk(0, 0, 10), Chunk(1, 10, 20), Chunk(2, 20, 25)]
    assert [c.size for c in chunks] == [10, 10, 5]
    for n, k in ((1, 1), (7, 3), (1000, 7), (999_999, 5000)):
        cs = plan(n, k)
        assert cs[0].start == 0 and cs[-1].stop == n
        assert all(a.stop == b.start for a, b in zip(cs, cs[1:], strict=False))
        assert all(0 < c.size <= k for c in cs)


def test_chunk_of_outside_the_plan() -> None:
    assert chunk_of(2, 25, 10) == Chunk(2, 20, 25)
    with pytest.raises(ValueError, match="outside"):
        chunk_of(3, 25, 10)


@pytest.mark.parametrize("m", [1, 2, 3, 7, 40])
def test_shards_cover_every_chunk_once(m) -> None:
    ids = [c.id for i in range(m) for c in plan(103, 4, Shard(i, m))]
    assert sorted(ids) == list(range(n_chunks(103, 4)))
    if m > 1:
        assert all(c.id % m == 1 for c in plan(103, 4, Shard(1, m)))


def test_shard_parse_and_errors() -> None:
    assert Shard.parse(" 3 / 16 ") == Shard(3, 16) and str(Shard(3, 16)) == "3/16"
    for bad in ("3", "a/b", "4/4", "-1/4", ""):
        with pytest.raises(ConfigError, match="--shard"):
            Shard.parse(bad)


def test_ranges_text() -> None:
    assert ranges_text([0, 1, 2, 3, 4, 7, 9, 10]) == "0-4, 7, 9-10"
    assert ranges_text({5}) == "5" and ranges_text([]) == "none"
