"""Which kernels exist and what the lanes kernel computes: plain Python, no numba.

Kept apart from the drivers so that a scenario is checked (stoop.config) without
importing, let alone compiling, a kernel.
"""

from __future__ import annotations

from stoop.errors import ConfigError
from stoop.model import Model

#: The batch kernels (`[run] kernel`): the scalar reference and the lanes kernel.
KERNELS = ("scalar", "lanes")


def check_kernel(kernel: str) -> None:
    """Raise ValueError for a kernel name that is not one of KERNELS."""
    if kernel not in KERNELS:
        raise ValueError(f"kernel = {kernel!r}: must be one of {', '.join(KERNELS)}")


def check_lanes_model(model: Model) -> None:
    """Raise ConfigError, naming the key, for what the lanes kernel does not compute."""
    g, f = model.guidance, model.flight
    refuse = (
        ("guidance.delay", g.delay, g.delay != "sample_hold", "sample_hold"),
        ("guidance.tau", g.tau, not g.tau > 0.0, "> 0"),
        ("guidance.chi", g.chi, g.chi != 0.0, "0 (the control error draws per step)"),
        ("flight.mode_rule", f.mode_rule, f.mode_rule != "code", "code"),
        ("dynamics", model.dynamics, model.dynamics != "full", "full"),
        ("target", model.target, model.target != "prey", "prey"),
    )
    for key, value, bad, allowed in refuse:
        if bad:
            raise ConfigError(key, value, f"the lanes kernel supports only {allowed}")
    for name, sp in zip(("falcon", "prey"), model.flown_species(), strict=True):
        if sp.friction != "constant" or not sp.c_fric > 0.0:
            allowed = "the lanes kernel supports only constant, with c_fric > 0"
            raise ConfigError(f"species.{name}.friction", sp.friction, allowed)


def in_lanes_scope(model: Model) -> bool:
    """Whether the lanes kernel computes `model`."""
    try:
        check_lanes_model(model)
    except ConfigError:
        return False
    return True
