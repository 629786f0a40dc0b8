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
    f = model.flight
    refuse = (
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


def lanes_refusal(model: Model) -> str | None:
    """Why the lanes kernel does not compute `model` (the refusal's message), or None."""
    try:
        check_lanes_model(model)
    except ConfigError as exc:
        return str(exc)
    return None


def in_lanes_scope(model: Model) -> bool:
    """Whether the lanes kernel computes `model`."""
    return lanes_refusal(model) is None


def default_kernel(model: Model) -> tuple[str, str | None]:
    """The kernel a scenario runs without `[run] kernel`: lanes where it computes the
    model (the fast one, agreeing statistically, docs/kernels.md), else the scalar
    reference, with the one line that says why."""
    why = lanes_refusal(model)
    if why is None:
        return "lanes", None
    return "scalar", f"scalar kernel (the lanes kernel does not compute this scenario: {why})"
