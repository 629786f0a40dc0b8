"""Prey flights on their own, and the statistics the paper tuned its forcing to (Sec C.2-C.3).

The paper chose c1..c9 so that the prey's mean load factor is 3.4, its mean roll
acceleration 27 rad/s² (smooth) or 2012 rad/s² (jinking), and it stays within ±20 m of
its start altitude. `prey_statistics` flies the prey alone (the falcon is parked far away
with N = 0, so it never ends the engagement) and measures those numbers with the kernel
itself, plus the ones that show a collapsing prey: mean speed, time below stall, time
flapping. Limit checks only: nothing here changes a constant.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np

from stoop.envelope import stall_speed
from stoop.kernel import REC_COLUMNS, trace
from stoop.model import Integration, Model, PreyMotion
from stoop.paper import PREY_TARGETS
from stoop.species import Atmosphere

#: Window over which the roll rate is differenced for the paper's roll-acceleration figure.
ROLL_WINDOW = 0.025  # s
FLIGHT = 40.0  # s, the engagement time limit
RECORD_EVERY = 1e-3  # s between recorded rows

FIELDS = {
    "load_factor": ("mean load factor L/(m g)", "1"),
    "roll_acc_window": ("mean |roll acceleration|, ω differenced over 25 ms", "rad/s²"),
    "roll_acc_step": ("mean |roll acceleration| per step (bang-bang: ≈ ω̇_max)", "rad/s²"),
    "within_20m": ("fraction of time within ±20 m of start altitude", "1"),
    "mean_speed": ("mean speed", "m/s"),
    "below_stall": ("fraction of time below stall speed", "1"),
    "flapping": ("fraction of time flapping", "1"),
    "altitude_sd": ("s.d. of altitude about the start", "m"),
}


@dataclass(frozen=True)
class PreyStats:
    """Per-motion statistics over K flights of FLIGHT seconds (time averages)."""

    motion: str
    flights: int
    load_factor: float
    roll_acc_window: float
    roll_acc_step: float
    within_20m: float
    mean_speed: float
    below_stall: float
    flapping: float
    altitude_sd: float
    stall_speed: float

    def as_dict(self) -> dict[str, float | int | str]:
        """Plain dict (JSON)."""
        return dict(self.__dict__)


def _column(rec: np.ndarray, name: str) -> np.ndarray:
    return rec[:, REC_COLUMNS.index(f"prey_{name}")]


def prey_flight(model: Model, seed: int, index: int) -> np.ndarray:
    """The trajectory record of one FLIGHT-second prey flight (rows every RECORD_EVERY)."""
    model = replace(model, integration=replace(model.integration, t_max=FLIGHT))
    every = max(1, round(RECORD_EVERY / model.integration.dt))
    # falcon 1000 km overhead with N = 0: it never closes within the time limit
    _, rec = trace(model, 0.0, 1.0e6, 0.0, 0.0, seed=seed, index=index, every=every)
    return rec[:-1]  # the end row repeats the last state at t_end


def prey_statistics(model: Model, motion: str, flights: int = 8, seed: int = 0) -> PreyStats:
    """Fly `flights` prey of `motion` under `model` and average their statistics.

    Parameters
    ----------
    model : Model
        Physics and readings (its prey motion is replaced by `motion`).
    motion : str
        straight, smooth or jinking.
    flights : int
        Number of flights (engagement indices 0 .. flights-1 of `seed`).
    seed : int
        Scenario seed of the random streams.
    """
    if flights < 1:
        raise ValueError(f"flights = {flights}: must be >= 1")
    model = replace(model, prey_motion=replace(model.prey_motion, motion=motion))
    prey_sp = model.flown_species()[1]
    v_stall = stall_speed(prey_sp, model.atmosphere or Atmosphere())
    weight = prey_sp.m * model.atmosphere.g
    acc: dict[str, list[float]] = {k: [] for k in FIELDS}
    for i in range(flights):
        rec = prey_flight(model, seed, i)
        t = rec[:, 0]
        z = _column(rec, "z")
        speed = np.sqrt(_column(rec, "vx") ** 2 + _column(rec, "vy") ** 2 + _column(rec, "vz") ** 2)
        omega = _column(rec, "roll_rate")
        k = max(1, round(ROLL_WINDOW / (t[1] - t[0])))
        acc["load_factor"].append(float(np.mean(_column(rec, "lift")) / weight))
        acc["roll_acc_window"].append(float(np.mean(np.abs(omega[k:] - omega[:-k])) /
                                            (t[k] - t[0])))
        acc["roll_acc_step"].append(float(np.mean(np.abs(_column(rec, "roll_acc")))))
        acc["within_20m"].append(float(np.mean(np.abs(z) <= 20.0)))
        acc["mean_speed"].append(float(np.mean(speed)))
        acc["below_stall"].append(float(np.mean(speed < v_stall)))
        acc["flapping"].append(float(np.mean(_column(rec, "mode") == 0.0)))
        acc["altitude_sd"].append(float(np.sqrt(np.mean(z**2))))
    return PreyStats(
        motion=motion, flights=flights, stall_speed=v_stall,
        **{k: float(np.mean(v)) for k, v in acc.items()},
    )


def default_model() -> Model:
    """The baseline model with the engagement time limit (MODEL §2)."""
    return Model(integration=Integration(), prey_motion=PreyMotion())


def paper_value(field: str, motion: str) -> float | None:
    """The paper's target for a statistic and motion (`stoop.paper.PREY_TARGETS`), or None."""
    v = PREY_TARGETS.get(field, {}).get(motion)
    return None if v is None or (isinstance(v, float) and math.isnan(v)) else v
