"""The paper's three Fig 3 statements on roll and load, scored per roll-moment reading.

The Results (Fig 3c-d) make three statements about the falcon's and the starling's
maximum load factor and roll acceleration; `score` tests each on the model's own curves
(stoop.limits, the kernel's physics) under one roll-moment reading
(`flight.roll_moment`, docs/model.md §5):

(a) at the same speed the starling's roll acceleration and load factor exceed the
    falcon's: on every speed both birds can fly (from the falcon's stall speed to the
    starling's dive terminal speed);
(b) the falcon matches the starling's maximum roll acceleration only close to its
    terminal speed: the lowest speed at which the falcon's roll acceleration reaches the
    starling's maximum is at least `CLOSE` of the falcon's dive terminal speed;
(c) at > 100 m/s the falcon exceeds the starling's maximum load factor and roll
    acceleration: on every speed from 100 m/s to the falcon's terminal speed.

"The starling's maximum" is its largest value over the speeds it sustains in level flight
(its level minimum to top speed, `stoop.envelope.summary`): the model-starling flies level
(docs/model.md §7), and the paper's statement sets a diving falcon against it.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass
from typing import Any

import numpy as np

from stoop.envelope import summary
from stoop.limits import max_load_factor, max_roll_acceleration
from stoop.species import ROLL_MOMENTS, Atmosphere, Species

#: (b): "close to terminal velocity" read as at least this fraction of it.
CLOSE = 0.8
#: (c): the paper's "> 100 m/s".
STOOP_SPEED = 100.0
#: Speed grid step, m/s.
STEP = 0.05


@dataclass(frozen=True)
class Fig3Claims:
    """The three statements under one roll-moment reading, with the numbers behind them.

    Speeds in m/s, roll accelerations in rad/s², load factors L/W. `*_crossover`: the
    lowest speed of the (a) range where the falcon's value reaches the starling's (NaN:
    nowhere, (a) holds). `match_speed`: (b)'s lowest falcon speed at the starling's
    maximum roll acceleration (NaN: not below its terminal speed).
    """

    roll_moment: str
    a: bool
    b: bool
    c: bool
    a_range: tuple[float, float]
    roll_crossover: float
    load_crossover: float
    starling_max_roll: float
    starling_max_roll_speed: float
    starling_max_load: float
    falcon_terminal_speed: float
    match_speed: float
    falcon_roll_at_100: float
    falcon_load_at_100: float

    @property
    def met(self) -> int:
        """How many of the three statements hold."""
        return int(self.a) + int(self.b) + int(self.c)

    def to_dict(self) -> dict[str, Any]:
        """Plain dict (JSON), `met` included."""
        return {**asdict(self), "met": self.met}


def _first(speeds: np.ndarray, mask: np.ndarray) -> float:
    hit = np.flatnonzero(mask)
    return float(speeds[hit[0]]) if hit.size else math.nan


def score(
    falcon: Species,
    starling: Species,
    roll_moment: str,
    air: Atmosphere | None = None,
    mode_rule: str = "code",
) -> Fig3Claims:
    """Statements (a), (b), (c) on the curves of `falcon` and `starling` (module doc)."""
    if roll_moment not in ROLL_MOMENTS:
        raise ValueError(f"roll_moment = {roll_moment!r}: one of {', '.join(ROLL_MOMENTS)}")

    def roll(sp: Species, v: np.ndarray) -> np.ndarray:
        return np.array([max_roll_acceleration(sp, float(x), air, roll_moment) for x in v])

    def load(sp: Species, v: np.ndarray) -> np.ndarray:
        return np.array([max_load_factor(sp, float(x), air, mode_rule) for x in v])

    fs, ss = summary(falcon, air, mode_rule), summary(starling, air, mode_rule)
    v_term = fs["dive_terminal_speed"]
    # (a) every speed both fly
    lo, hi = fs["stall_speed"], ss["dive_terminal_speed"]
    va = np.arange(lo, hi + STEP / 2, STEP)
    roll_x = _first(va, roll(falcon, va) >= roll(starling, va))
    load_x = _first(va, load(falcon, va) >= load(starling, va))
    # the starling's maxima over its level-flight speeds
    vl = np.arange(ss["level_min_speed"], ss["level_top_speed"] + STEP / 2, STEP)
    s_roll, s_load = roll(starling, vl), load(starling, vl)
    k = int(np.argmax(s_roll))
    s_roll_max, s_load_max = float(s_roll[k]), float(s_load.max())
    # (b) where the falcon first reaches it, below its terminal speed
    vb = np.arange(fs["stall_speed"], v_term + STEP / 2, STEP)
    match = _first(vb, roll(falcon, vb) >= s_roll_max)
    # (c) every speed from 100 m/s to terminal (none if the falcon cannot reach 100 m/s)
    vc = np.arange(STOOP_SPEED, v_term + STEP / 2, STEP)
    c = bool(vc.size) and bool(
        np.all(roll(falcon, vc) > s_roll_max) and np.all(load(falcon, vc) > s_load_max)
    )
    return Fig3Claims(
        roll_moment=roll_moment,
        a=math.isnan(roll_x) and math.isnan(load_x),
        b=not math.isnan(match) and match >= CLOSE * v_term,
        c=c,
        a_range=(float(lo), float(hi)),
        roll_crossover=roll_x,
        load_crossover=load_x,
        starling_max_roll=s_roll_max,
        starling_max_roll_speed=float(vl[k]),
        starling_max_load=s_load_max,
        falcon_terminal_speed=float(v_term),
        match_speed=match,
        falcon_roll_at_100=max_roll_acceleration(falcon, STOOP_SPEED, air, roll_moment),
        falcon_load_at_100=float(max_load_factor(falcon, STOOP_SPEED, air, mode_rule)),
    )


def score_all(
    falcon: Species, starling: Species, air: Atmosphere | None = None, mode_rule: str = "code"
) -> dict[str, Fig3Claims]:
    """`score` under every roll-moment reading."""
    return {m: score(falcon, starling, m, air, mode_rule) for m in ROLL_MOMENTS}


def verdict_text(c: Fig3Claims) -> dict[str, str]:
    """One line per statement: met or not, and the number that decides it."""

    def yes(ok: bool) -> str:
        return "met" if ok else "not met"

    if c.a:
        a = f"{yes(True)}: starling above at every speed {c.a_range[0]:.1f}–{c.a_range[1]:.1f} m/s"
    else:
        parts = []
        if not math.isnan(c.roll_crossover):
            parts.append(f"falcon's roll acceleration reaches the starling's at "
                         f"{c.roll_crossover:.1f} m/s")
        if not math.isnan(c.load_crossover):
            parts.append(f"falcon's load factor reaches the starling's at "
                         f"{c.load_crossover:.1f} m/s")
        a = f"{yes(False)}: " + "; ".join(parts)
    if math.isnan(c.match_speed):
        b = (f"{yes(False)}: the falcon never reaches the starling's maximum "
             f"{c.starling_max_roll:.0f} rad/s² (at {c.starling_max_roll_speed:.1f} m/s) below "
             f"its terminal speed {c.falcon_terminal_speed:.1f} m/s")
    else:
        b = (f"{yes(c.b)}: the falcon reaches the starling's maximum "
             f"{c.starling_max_roll:.0f} rad/s² at {c.match_speed:.1f} m/s, "
             f"{100 * c.match_speed / c.falcon_terminal_speed:.0f} % of its terminal speed "
             f"{c.falcon_terminal_speed:.1f} m/s (close: ≥ {100 * CLOSE:.0f} %)")
    cc = (f"{yes(c.c)}: falcon at 100 m/s {c.falcon_roll_at_100:.0f} rad/s² and L/W "
          f"{c.falcon_load_at_100:.1f} against the starling's maxima "
          f"{c.starling_max_roll:.0f} rad/s² and {c.starling_max_load:.1f}")
    return {"a": a, "b": b, "c": cc}
