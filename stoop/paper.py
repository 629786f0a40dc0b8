"""The paper's published numbers, and how a stoop number is set beside them.

The numbers (Mills et al. 2018) are data, in one place: Table 1's optima (`TABLE1`),
Table 5's convergence values (`TABLE5`), the flight envelope of Fig 3 and Section K
(`ENVELOPE`), the prey's forcing targets of Sec C.2-C.3 (`PREY_TARGETS`), the mechanism
comparisons of the Results (`MECHANISM_P`) and the claims the readings study scores
(`READINGS_CLAIMS`). The modules that compare against them keep their own logic.

The paper prints ranges ("1–6", "28.4–29", ">105") or single values. A value inside the
range agrees; outside, the difference is taken from the nearest end of the range, never
from its midpoint, so "inside" and a small difference read the same way everywhere
(`stoop envelope`, REPORT.md, the readings study).
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass

# ----------------------------------------------------------------------- published numbers

#: Table 1, the optimum of each baseline prey motion as printed (text: ranges or values).
TABLE1: dict[str, dict[str, str]] = {
    "straight": {"N": "1–6", "altitude": "150–200", "distance": "70–90", "speed": "35–45"},
    "smooth": {"N": "5.6", "altitude": "350", "distance": "0–200", "speed": "50–55"},
    "jinking": {"N": "2.8", "altitude": "1500", "distance": "641", "speed": ">105"},
}

#: The dt of Table 5's columns (s).
TABLE5_DTS: tuple[float, ...] = (1e-1, 1e-2, 1e-3, 1e-4, 1e-5)
#: Table 5 (Section L, Eq 100): e_dt of dt against dt/10, for each dt of `TABLE5_DTS`.
TABLE5: dict[str, tuple[float, ...]] = {
    "distance predator to prey (m)": (246.4, 11.2, 1.1, 0.12, 4.3),
    "speed predator (m/s)": (23.1, 1.1, 0.1, 0.03, 0.9),
    "acceleration predator (m/s²)": (53.2, 8.1, 0.3, 0.02, 20.2),
    "speed prey (m/s)": (12.7, 2.6, 0.4, 0.02, 1.0),
    "acceleration prey (m/s²)": (22.8, 1.9, 0.2, 0.03, 1.0),
    "catch success (%)": (63.2, 1.2, 0.22, 0.13, 0.14),
}

#: Fig 3 and Section K (docs/model.md §10), keys as `stoop.envelope.summary`: (low, high)
#: or a single value as (v, v); None = not given.
ENVELOPE: dict[str, dict[str, tuple[float, float] | None]] = {
    "falcon": {
        "level_top_speed": (28.4, 29.0),
        "level_min_speed": (7.3, 7.3),
        "dive_terminal_speed": (122.0, 123.0),
        "max_level_accel": None,
        "load_factor_21": (3.5, 3.5),  # paper: 2.5 "excluding gravity", i.e. L/W - 1
        "roll_acc_3": (400.0, 400.0),
        "roll_acc_6": (400.0, 400.0),
        "roll_acc_100": None,
        "stall_speed": None,
    },
    "starling": {
        "level_top_speed": (23.0, 24.0),
        "level_min_speed": (4.5, 4.5),
        "dive_terminal_speed": (52.0, 52.0),
        "max_level_accel": (4.8, 4.8),
        "load_factor_21": None,
        "roll_acc_3": (1200.0, 1200.0),
        "roll_acc_6": (1200.0, 1200.0),
        "roll_acc_100": None,
        "stall_speed": None,
    },
}

#: The targets the paper tuned the prey's forcing functions to (Sec C.2-C.3), by statistic
#: of `stoop.preystats` and prey motion; None: not given.
PREY_TARGETS: dict[str, dict[str, float | None]] = {
    "load_factor": {"straight": None, "smooth": 3.4, "jinking": 3.4},
    "roll_acc_window": {"straight": None, "smooth": 27.0, "jinking": 2012.0},
    "within_20m": {"straight": None, "smooth": 1.0, "jinking": 1.0},
}

#: Max catch probability of the mechanism comparisons (Results, "What mechanisms underlie
#: the increased catch success").
MECHANISM_P: dict[str, float] = {
    "horizontal": 0.61,
    "steep_same_speed": 0.64,
    "cap_roll": 0.51,
    "cap_load": 0.42,
    "cap_both_fast": 0.31,
    "level_flight": 0.26,
}


@dataclass(frozen=True)
class ReadingsClaims:
    """The paper's claims as the readings study scores them (docs/model.md §10; Table 1,
    Fig 6, Sec C): the paper's value, widened where the study allows for it (N* 2.8 ± 0.5,
    the prey's load factor 3.4 ± 1, "always within ±20 m" as ≥ 99 % of the time)."""

    n_star: tuple[float, float] = (2.3, 3.3)  # N* of the jinking optimum
    max_p: float = 0.64  # its catch probability, P ≈ 64 %
    altitude_min: float = 1000.0  # m: a high stoop
    speed_min: float = 105.0  # m/s: intercept speed > 105 (Table 1)
    tau_small_p: float = 0.9  # catch rate from a low stoop at τ = 0.1 ms (Fig 6a/e)
    prey_load_factor: tuple[float, float] = (2.4, 4.4)
    prey_within_20m: float = 0.99  # fraction of the time


READINGS_CLAIMS = ReadingsClaims()


def table5_text(measure: str) -> str:
    """One row of `TABLE5` as text: ``"1e-1 63.2, 1e-2 1.2, ..."``."""
    return ", ".join(f"1e{round(math.log10(dt))} {v:g}"
                     for dt, v in zip(TABLE5_DTS, TABLE5[measure], strict=True))


# ------------------------------------------------------------------------ the comparison


def paper_range(text: str) -> tuple[float, float] | None:
    """``"1–6"`` -> (1, 6); ``"5.6"`` -> (5.6, 5.6); ``">105"`` -> (105, inf); else None."""
    t = text.replace("−", "-").strip()
    m = re.fullmatch(r">\s*([\d.]+)", t)
    if m:
        return float(m.group(1)), math.inf
    m = re.fullmatch(r"([\d.]+)\s*[–-]\s*([\d.]+)", t)
    if m:
        return float(m.group(1)), float(m.group(2))
    try:
        v = float(t)
    except ValueError:
        return None
    return v, v


def nearest_end(value: float, lo: float, hi: float) -> float | None:
    """The end of [lo, hi] nearest to `value`, or None when `value` lies inside."""
    if lo <= value <= hi:
        return None
    return lo if value < lo else hi


def paper_difference(value: float, lo: float, hi: float) -> float:
    """Ours minus the nearest end of the paper's range [lo, hi]; 0 inside it."""
    end = nearest_end(value, lo, hi)
    return 0.0 if end is None else value - end


def relative_difference(value: float, lo: float, hi: float) -> float:
    """`paper_difference` as a fraction of that nearest end; 0 inside the range."""
    end = nearest_end(value, lo, hi)
    return 0.0 if end is None else (value - end) / end


def difference_text(value: float | None, lo: float, hi: float, relative: bool = False) -> str:
    """"inside", the signed difference (``+1.4``, or ``-7.3 %`` if `relative`), or "—"."""
    if value is None or not math.isfinite(value):
        return "—"
    if nearest_end(value, lo, hi) is None:
        return "inside"
    if relative:
        return f"{100 * relative_difference(value, lo, hi):+.1f} %"
    return f"{paper_difference(value, lo, hi):+.3g}"
