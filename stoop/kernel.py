"""One engagement kernel, two drivers: `run_batch` through the kernel a scenario names.

"scalar" (stoop.kernels.scalar) is the reference: every reading and variant; "lanes"
(stoop.kernels.lanes) advances W engagements per thread side by side, within the scope of
stoop.kernels.scope. Both string together the same engagement stages
(stoop.physics.engagement) and physics; each is imported on first use, so a run never
compiles the kernel it does not use.
"""

from __future__ import annotations

import numpy as np

from stoop.codes import CATCH, ERROR, NEAR_MISS, OUTCOME_CODES, TIMEOUT
from stoop.kernels.contract import REC_COLUMNS
from stoop.kernels.scope import KERNELS, check_kernel, check_lanes_model
from stoop.model import Model
from stoop.schema import OUTCOMES, RESULT_DTYPE


def run_batch(
    model: Model,
    strategies: np.ndarray,
    seed: int,
    threads: int | None = None,
    parallel: bool = True,
    kernel: str = "scalar",
) -> np.ndarray:
    """Run a batch of engagements; one RESULT_DTYPE row per strategy.

    Parameters
    ----------
    model : Model
        The scenario's physics and guidance.
    strategies : ndarray of STRATEGY_DTYPE
        Index, N, altitude, distance, azimuth of each engagement (stoop.sampling).
    seed : int
        Scenario seed; engagement i draws from streams keyed (seed, index_i, stream).
    threads : int, optional
        Numba threads for this call (restored afterwards); default all.
    parallel : bool
        False runs one thread (tests, profiling).
    kernel : str
        "scalar" or "lanes" (`[run] kernel`).

    Notes
    -----
    Row i depends only on (model, strategy i, seed, kernel): bit-identical for any thread
    count and any split of the batch (MODEL §9). The two kernels' rows agree to rounding,
    not bit for bit (tests/test_lanes.py).
    """
    check_kernel(kernel)
    if kernel == "lanes":
        from stoop.kernels import lanes

        return lanes.run_batch(model, strategies, seed, threads=threads, parallel=parallel)
    from stoop.kernels import scalar

    return scalar.run_batch(model, strategies, seed, threads=threads, parallel=parallel)


def trace(model: Model, N: float, altitude: float, distance: float, azimuth: float = 0.0,
          seed: int = 0, index: int = 0, every: int = 100, events: bool = False):
    """One engagement through the scalar kernel with its trajectory recorded every `every`
    steps: (RESULT_DTYPE row, shape (1,); rows of REC_COLUMNS), and with `events=True` a
    third item, {"t_detect", "t_evade"}: the prey's detection and evasion onset (inf:
    never; docs/model.md §7)."""
    from stoop.kernels import scalar

    return scalar.trace(model, N, altitude, distance, azimuth, seed, index, every, events)


__all__ = [
    "CATCH", "ERROR", "KERNELS", "NEAR_MISS", "OUTCOMES", "OUTCOME_CODES", "RESULT_DTYPE",
    "REC_COLUMNS", "TIMEOUT", "check_lanes_model", "run_batch", "trace",
]
