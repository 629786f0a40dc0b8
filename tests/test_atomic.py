"""stoop.kernels.atomic.fetch_add: the lanes kernel's shared queue of engagements.

2e5 indices taken from one counter by 8 takers over numba's threads must each be taken
exactly once (a counter returning the new value, or not adding, fails it). A plain
load-and-store counter passed the same check on this 2-vCPU VM too (measured): races are
rare here, so the atomicity itself rests on LLVM's atomicrmw, not on this test.
"""

import numpy as np
from numba import njit, prange

from stoop.kernels.atomic import fetch_add


@njit(parallel=True, cache=True)
def _take_all(n, takers):
    queue = np.zeros(1, np.int64)
    taken = np.zeros(n, np.int64)
    for _ in prange(takers):
        while True:
            k = fetch_add(queue, 1)
            if k >= n:
                break
            taken[k] += 1
    return taken


def test_every_index_is_taken_once_across_threads():
    n, takers = 200_000, 8
    taken = _take_all(n, takers)
    assert (taken == 1).all()


def test_interpreted_fallback_returns_the_old_value():
    q = np.zeros(1, np.int64)
    assert [fetch_add(q, 3) for _ in range(3)] == [0, 3, 6]
    assert q[0] == 9
