"""The longest-first order of a lanes call (stoop.schedule): it predicts from its cells,
and it never changes a row (MODEL §9: a row depends on (config, seed, index) only)."""

from __future__ import annotations

import numpy as np

from stoop.config import load_scenario
from stoop.plan import Chunk
from stoop.sampling import Ranges, draw_strategies
from stoop.schedule import LongestFirst
from stoop.sweep import BatchSizer, chunk_batches
from tests.conftest import REPO, SMALL_JINKING


def test_order_is_index_order_until_it_has_learned():
    s = draw_strategies(Ranges(), 3, 0, 50)
    assert np.array_equal(LongestFirst(Ranges()).order(s), np.arange(50))


def test_order_runs_the_longest_cells_first():
    ranges = Ranges()
    sched = LongestFirst(ranges)
    past = draw_strategies(ranges, 3, 0, 4000)
    sched.learn(past, 1000.0 + past["distance"] - past["altitude"])  # a known cost surface
    now = draw_strategies(ranges, 3, 4000, 4400)
    cost = (now["distance"] - now["altitude"])[sched.order(now)]
    # the cells' means decrease along the order: compare the first and last fifths
    assert cost[:80].mean() > cost[-80:].mean() + 500.0
    # a cell never seen predicts the overall mean: lengths there are unknown, not zero
    fresh = LongestFirst(ranges, cells=2)
    fresh.learn(past[past["distance"] < 400.0], np.full(int((past["distance"] < 400.0).sum()), 7.0))
    assert np.array_equal(fresh.order(now), np.arange(len(now)))


def test_a_reordered_lanes_call_gives_the_same_rows(tmp_path):
    sc = load_scenario(REPO / "configs" / "baseline-jinking.toml",
                       {"n": 96, "chunk": 96, "out": str(tmp_path), **SMALL_JINKING})
    assert sc.kernel == "lanes"
    ch = Chunk(0, 0, 96)
    plain = [r for r, _ in chunk_batches(sc, ch, 2, BatchSizer(3.0, 96))]
    sched = LongestFirst(sc.ranges)
    # teach it the reverse of index order, so that the call runs in another order
    sched.learn(plain[0], plain[0]["n_steps"][::-1].copy())
    assert not np.array_equal(sched.order(plain[0]), np.arange(96))
    ordered = [r for r, _ in chunk_batches(sc, ch, 2, BatchSizer(3.0, 96), order=sched)]
    assert len(plain) == len(ordered) == 1
    assert plain[0].tobytes() == ordered[0].tobytes()
