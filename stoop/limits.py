"""A bird's limits at one airspeed, from the kernel's own @njit physics functions.

`stoop.config` resolves a cap given at a speed (``load_factor_cap_at_speed``,
``roll_acc_cap_at_speed``: the uncapped bird's value there) with these, and
`stoop.envelope` draws them as Fig 3c-d. They sit below both so that config imports
nothing of the tools built on top of it.
"""

from __future__ import annotations

import numpy as np

from stoop.codes import MODE_RULE_CODES
from stoop.physics import aero, roll
from stoop.species import S_G, S_M, Atmosphere, Species, pack_species


def packed(
    species: Species, air: Atmosphere | None, roll_moment: str = "span"
) -> np.ndarray:
    """The species as the physics functions take it (`stoop.species.pack_species`)."""
    return pack_species(species, air, roll_moment)


def mode_rule_code(mode_rule: str) -> int:
    """The kernel's code of a flight mode rule; ValueError naming the allowed ones."""
    if mode_rule not in MODE_RULE_CODES:
        raise ValueError(f"mode_rule = {mode_rule!r}: one of {', '.join(MODE_RULE_CODES)}")
    return MODE_RULE_CODES[mode_rule]


def max_load_factor(
    species: Species, v: float, air: Atmosphere | None = None, mode_rule: str = "code"
) -> float:
    """Largest attainable lift / weight at airspeed v (Fig 3c), gravity not subtracted."""
    p = packed(species, air)
    return aero.max_lift(p, v, mode_rule_code(mode_rule)) / (p[S_M] * p[S_G])


def max_roll_acceleration(
    species: Species, v: float, air: Atmosphere | None = None, roll_moment: str = "span"
) -> float:
    """Maximum roll acceleration (rad/s²) at airspeed v (Fig 3d, Section I) under the
    roll-moment reading `roll_moment` (`flight.roll_moment`, docs/model.md §5)."""
    return roll.max_roll_acceleration(packed(species, air, roll_moment), v)
