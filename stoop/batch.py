"""`run_batch` through the batch kernel a scenario names (`[run] kernel`, issue #13).

"scalar" is stoop.kernel (the default); "lanes" is stoop.lanes, imported on first use so
that the scalar path never compiles it. Kept out of stoop/kernel.py so that the scalar
kernel's sources, and with them its kernel hash, stay as they were.
"""

from __future__ import annotations

import numpy as np

from stoop._cache import KERNELS
from stoop.errors import ConfigError
from stoop.model import Model


def check_lanes_model(model: Model) -> None:
    """Raise ConfigError for what the lanes kernel does not compute (stoop.lanes docstring).

    Here, not in stoop.lanes, so that a scenario can be checked without compiling it."""
    g, f = model.guidance, model.flight
    refuse = (
        ("guidance.delay", g.delay, g.delay != "sample_hold", "sample_hold"),
        ("guidance.tau", g.tau, not g.tau > 0.0, "> 0"),
        ("guidance.chi", g.chi, g.chi != 0.0, "0 (the control error draws per step)"),
        ("flight.mode_rule", f.mode_rule, f.mode_rule != "code", "code"),
        ("dynamics", model.dynamics, model.dynamics != "full", "full"),
        ("target", model.target, model.target != "prey", "prey"),
    )  # fmt: skip
    for key, value, bad, allowed in refuse:
        if bad:
            raise ConfigError(key, value, f"the lanes kernel supports only {allowed}")
    for name, sp in zip(("falcon", "prey"), model.flown_species(), strict=True):
        if sp.friction != "constant" or not sp.c_fric > 0.0:
            allowed = "the lanes kernel supports only constant, with c_fric > 0"
            raise ConfigError(f"species.{name}.friction", sp.friction, allowed)


def run_batch(
    model: Model,
    strategies: np.ndarray,
    seed: int,
    threads: int | None = None,
    parallel: bool = True,
    kernel: str = "scalar",
) -> np.ndarray:
    """stoop.kernel.run_batch (kernel="scalar") or stoop.lanes.run_batch ("lanes").

    The lanes kernel's rows agree with the scalar kernel's to rounding, not bit for bit
    (tests/test_lanes.py); each kernel's rows are bit-identical for any threads and splits.
    """
    if kernel not in KERNELS:
        raise ValueError(f"kernel = {kernel!r}: must be one of {', '.join(KERNELS)}")
    if kernel == "lanes":
        from stoop import lanes

        return lanes.run_batch(model, strategies, seed, threads=threads, parallel=parallel)
    from stoop.kernel import run_batch as scalar_run_batch

    return scalar_run_batch(model, strategies, seed, threads=threads, parallel=parallel)
