"""Physical sanity measurements of the model (issue: kernel checks), used by
tests/test_sanity.py and scripts/validate.py. Each returns numbers; the caller decides
what they must satisfy.
"""

from __future__ import annotations

import numpy as np

from stoop.kernel import REC_COLUMNS, run_batch, trace
from stoop.model import Model, PreyMotion
from stoop.sampling import strategies_from_arrays

COL = {c: k for k, c in enumerate(REC_COLUMNS)}


def _prey_flight(motion: str, seed: int, every: int) -> np.ndarray:
    """A 40 s prey flight: the falcon (N = 0, far below) never interferes."""
    _, rec = trace(Model(prey_motion=PreyMotion(motion=motion)), 0.0, -200.0, 800.0,
                   seed=seed, every=every)
    return rec[:-1]


def stoop_top_speed(n: int = 8) -> np.ndarray:
    """Falcon top speed (m/s) diving from 1500 m / 641 m at N = 2.8, n azimuths."""
    s = strategies_from_arrays(np.full(n, 2.8), 1500.0, 641.0, np.linspace(0, 2 * np.pi, n))
    return run_batch(Model(), s, 1)["falcon_max_speed"]


def intercept_speed(n: int = 16) -> np.ndarray:
    """Falcon speed at the minimum distance (m/s), from 1500 m / 641 m at N = 2.8, n azimuths."""
    s = strategies_from_arrays(np.full(n, 2.8), 1500.0, 641.0, np.linspace(0, 2 * np.pi, n))
    return run_batch(Model(), s, 1)["falcon_speed_at_min"]


def straight_elevation(seeds: range, t: float) -> np.ndarray:
    """|elevation| (deg) of straight-flying prey velocity at time t, one per seed."""
    out = []
    for s in seeds:
        rec = _prey_flight("straight", s, 100)
        k = int(round(t / 0.01))
        v = rec[k, [COL["prey_vx"], COL["prey_vy"], COL["prey_vz"]]]
        out.append(np.degrees(np.arcsin(abs(v[2]) / np.linalg.norm(v))))
    return np.array(out)


def altitude_excursion(motion: str, seeds: range) -> dict[str, np.ndarray]:
    """Per 40 s flight: max |z - z0| (m) and the fraction of time within ±20 m."""
    zmax, inside = [], []
    for s in seeds:
        z = _prey_flight(motion, s, 100)[:, COL["prey_z"]]
        zmax.append(np.abs(z).max())
        inside.append(np.mean(np.abs(z) <= 20.0))
    return {"max_abs_dz": np.array(zmax), "fraction_within_20m": np.array(inside)}


def mean_roll_acceleration(motion: str, seeds: range, window_steps: int = 100) -> float:
    """Mean |roll acceleration| (rad/s²) of the prey over 40 s, from Δω over 10 ms windows.

    Per step, bang-bang control chatters at ±ω̇_max around the target bank, so the
    per-step magnitude is ω̇_max whatever the manoeuvre; the window averages the
    chatter out and leaves the manoeuvring roll acceleration.
    """
    vals = []
    for s in seeds:
        w = _prey_flight(motion, s, window_steps)[:, COL["prey_roll_rate"]]
        vals.append(np.mean(np.abs(np.diff(w))) / (window_steps * 1e-4))
    return float(np.mean(vals))


def mean_load_factor(motion: str, seeds: range) -> float:
    """Mean prey lift / weight over 40 s flights (paper Sec C.2-C.3: 3.4)."""
    m = Model().prey
    vals = [
        np.mean(_prey_flight(motion, s, 100)[:, COL["prey_lift"]]) / (m.m * 9.81) for s in seeds
    ]
    return float(np.mean(vals))
