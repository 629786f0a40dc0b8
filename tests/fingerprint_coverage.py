"""Run one kernel's part of the fingerprint set as plain Python, for coverage.

    NUMBA_DISABLE_JIT=1 python -m coverage run --branch tests/fingerprint_coverage.py KERNEL

tests/test_fingerprint.py runs it for both kernels side by side and checks that every
line and branch of the jitted code was reached. The scalar part adds what the set's
batches do not call: the serial driver and `trace` (its recording path), one per motion.
"""

from __future__ import annotations

import sys
import warnings

from stoop import fingerprint


def main(kernel: str) -> None:
    # SplitMix64 wraps around uint64 on purpose; numpy warns about it in plain Python
    warnings.filterwarnings("ignore", "overflow", RuntimeWarning)
    fingerprint.results(kernel, parallel=True)
    if kernel == "scalar":
        from stoop.kernel import run_batch, trace

        _, model, s = fingerprint.engagement_set()[0]
        run_batch(model, s[:1], seed=fingerprint.SEED, parallel=False)
        for _name, model, _ in fingerprint.engagement_set()[:3]:  # straight, smooth, jinking
            trace(model, N=3.0, altitude=2.0, distance=3.0, seed=fingerprint.SEED, every=40)


if __name__ == "__main__":
    main(sys.argv[1])
