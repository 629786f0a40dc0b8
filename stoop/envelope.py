"""Flight-performance curves of the paper's Fig 3 and their summary (MODEL §10).

Each curve evaluates the kernel's own @njit physics functions, so the envelope is
the model the sweeps fly, not a re-derivation. The load factor and roll acceleration
at one speed (Fig 3c-d) are `stoop.limits`'s, imported here.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.optimize import brentq

from stoop.limits import max_load_factor, max_roll_acceleration, mode_rule_code, packed
from stoop.physics import aero, libm
from stoop.species import S_G, S_M, Atmosphere, Species

#: Units of the `summary` keys (the paper's values of them: stoop.paper.ENVELOPE).
UNITS = {
    "level_top_speed": "m/s", "level_min_speed": "m/s", "dive_terminal_speed": "m/s",
    "max_level_accel": "m/s²", "load_factor_21": "L/W", "roll_acc_3": "rad/s²",
    "roll_acc_6": "rad/s²", "roll_acc_100": "rad/s²", "stall_speed": "m/s",
}


def level_acceleration(
    species: Species, v: float, air: Atmosphere | None = None, mode_rule: str = "code"
) -> float:
    """Forward acceleration in level flight with lift = weight (Fig 3a); NaN if unattainable."""
    p = packed(species, air)
    w = p[S_M] * p[S_G]
    lift, forward, _, _, _ = aero.lift_controller(p, v, w, mode_rule_code(mode_rule), libm.cbrt)
    return forward / p[S_M] if lift >= w * (1 - 1e-12) else math.nan


def dive_acceleration(
    species: Species, v: float, air: Atmosphere | None = None, mode_rule: str = "code"
) -> float:
    """Acceleration in a vertical dive, gravity included, zero lift (Fig 3b)."""
    p = packed(species, air)
    _, forward, _, _, _ = aero.lift_controller(p, v, 0.0, mode_rule_code(mode_rule), libm.cbrt)
    return p[S_G] + forward / p[S_M]


def turning_radius(
    species: Species, v: float, air: Atmosphere | None = None, mode_rule: str = "code"
) -> float:
    """v² / a_n,max with a_n,max = sqrt((L_max/m)² - g²), a level turn (Fig 3e)."""
    p = packed(species, air)
    a = aero.max_lift(p, v, mode_rule_code(mode_rule)) / p[S_M]
    an2 = a * a - p[S_G] ** 2
    return v * v / math.sqrt(an2) if an2 > 0 else math.nan


def stall_speed(species: Species, air: Atmosphere | None = None) -> float:
    """Speed where q S_w c_l,max = m g (lowest speed that can carry the weight)."""
    air = air or Atmosphere()
    return math.sqrt(2 * species.m * air.g / (air.rho * species.S_w * species.cl_max))


@dataclass(frozen=True)
class Curves:
    """Fig 3 curves of one species on a speed grid (NaN where a curve is undefined)."""

    speed: np.ndarray
    level_accel: np.ndarray
    dive_accel: np.ndarray
    load_factor: np.ndarray
    roll_accel: np.ndarray
    turn_radius: np.ndarray


def curves(
    species: Species, v_max: float = 130.0, n: int = 1300, roll_moment: str = "span"
) -> Curves:
    """All Fig 3 curves on n speeds in (0, v_max], roll under `roll_moment`."""
    v = np.linspace(v_max / n, v_max, n)
    return Curves(
        speed=v,
        level_accel=np.array([level_acceleration(species, x) for x in v]),
        dive_accel=np.array([dive_acceleration(species, x) for x in v]),
        load_factor=np.array([max_load_factor(species, x) for x in v]),
        roll_accel=np.array([max_roll_acceleration(species, x, None, roll_moment) for x in v]),
        turn_radius=np.array([turning_radius(species, x) for x in v]),
    )


def _roots(f, lo: float, hi: float, n: int = 2000) -> list[float]:
    xs = np.linspace(lo, hi, n)
    ys = np.array([f(x) for x in xs])
    out = []
    for a, b, fa, fb in zip(xs[:-1], xs[1:], ys[:-1], ys[1:], strict=True):
        if np.isfinite(fa) and np.isfinite(fb) and fa * fb < 0:
            out.append(brentq(f, a, b, xtol=1e-10))
    return out


def summary(
    species: Species, air: Atmosphere | None = None, mode_rule: str = "code",
    roll_moment: str = "span",
) -> dict[str, float]:
    """The numbers of MODEL §10 for one species (keys as `stoop envelope --json`); roll
    accelerations under `roll_moment` (`flight.roll_moment`, docs/model.md §5)."""
    vs = stall_speed(species, air)
    level = np.vectorize(lambda v: level_acceleration(species, v, air, mode_rule))
    grid = np.linspace(vs, 200.0, 4000)
    acc = level(grid)
    positive = np.flatnonzero(np.nan_to_num(acc, nan=-1.0) > 0)
    if positive.size:
        lo_i, hi_i = positive[0], positive[-1]
        # the region starts at the stall speed when acceleration is already > 0 there
        v_min = grid[lo_i] if lo_i == 0 else brentq(level, grid[lo_i - 1], grid[lo_i])
        v_top = brentq(level, grid[hi_i], grid[hi_i + 1])
        best = grid[np.nanargmax(acc)]
        v_best = _golden_max(level, max(vs, best - 0.2), best + 0.2)
        max_acc = float(level(v_best))
    else:
        v_min = v_top = max_acc = math.nan
    dive = _roots(lambda v: dive_acceleration(species, v, air, mode_rule), 1.0, 400.0)
    return {
        "level_top_speed": float(v_top),
        "level_min_speed": float(v_min),
        "dive_terminal_speed": float(dive[-1]) if dive else math.nan,
        "max_level_accel": max_acc,
        "load_factor_21": max_load_factor(species, 21.0, air, mode_rule),
        "roll_acc_3": max_roll_acceleration(species, 3.0, air, roll_moment),
        "roll_acc_6": max_roll_acceleration(species, 6.0, air, roll_moment),
        "roll_acc_100": max_roll_acceleration(species, 100.0, air, roll_moment),
        "stall_speed": vs,
    }


def _golden_max(f, a: float, b: float, tol: float = 1e-8) -> float:
    g = (math.sqrt(5) - 1) / 2
    c, d = b - g * (b - a), a + g * (b - a)
    while abs(b - a) > tol:
        if f(c) > f(d):
            b = d
        else:
            a = c
        c, d = b - g * (b - a), a + g * (b - a)
    return 0.5 * (a + b)


def plot_envelope(species: list[Species], path, roll_moment: str = "span") -> None:
    """The five Fig 3 panels for the given species, written to a PNG."""
    import matplotlib

    matplotlib.use("Agg")
    from pathlib import Path

    import matplotlib.pyplot as plt

    colours = {"falcon": "#1f3b73", "starling": "#5aa9e6"}
    fig, axes = plt.subplots(1, 5, figsize=(20, 4))
    panels = (
        ("level_accel", "level acceleration (m/s²)", "a"),
        ("dive_accel", "vertical dive acceleration (m/s²)", "b"),
        ("load_factor", "maximum load factor L/W", "c"),
        ("roll_accel", "maximum roll acceleration (rad/s²)", "d"),
        ("turn_radius", "turning radius (m)", "e"),
    )
    for s in species:
        cv = curves(s, roll_moment=roll_moment)
        for ax, (key, label, letter) in zip(axes, panels, strict=True):
            ax.plot(cv.speed, getattr(cv, key), color=colours.get(s.name), label=s.name)
            ax.set_xlabel("airspeed (m/s)")
            ax.set_ylabel(label)
            ax.set_title(f"({letter})")
    axes[0].axhline(0, color="0.6", lw=0.8)
    axes[1].axhline(0, color="0.6", lw=0.8)
    axes[3].set_yscale("log")
    axes[4].set_yscale("log")
    axes[0].legend()
    fig.tight_layout()
    Path(path).parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)
    plt.close(fig)
