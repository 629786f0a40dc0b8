"""With thrust and drag off, lift does no work: mechanical energy is conserved.

The kick-drift-kick scheme of MODEL §2 evaluates the lift normal to v½, so each step
adds O(dt²) kinetic energy; the drift over a fixed time is O(dt). The checks: the
drift falls tenfold with dt and is <= 1e-6 relative over 10 s at dt = 1e-5.
"""

from __future__ import annotations

import numpy as np

from stoop.kernel import REC_COLUMNS, TIMEOUT, trace
from stoop.model import Integration, Model

COL = {c: k for k, c in enumerate(REC_COLUMNS)}


def _energy_drift(dt: float) -> tuple[float, float]:
    m = Model(thrust_drag=False, target="stationary", integration=Integration(dt=dt, t_max=10.0))
    res, rec = trace(m, 3.0, 300.0, 8000.0, 0.5, every=round(1e-2 / dt))
    assert res["outcome"][0] == TIMEOUT and res["t_end"][0] == 10.0
    v = rec[:, [COL["falcon_vx"], COL["falcon_vy"], COL["falcon_vz"]]]
    e = 0.5 * (v**2).sum(axis=1) + 9.81 * rec[:, COL["falcon_z"]]
    lift_work_scale = rec[:, COL["falcon_lift"]].max()
    assert lift_work_scale > 5.0  # the lift was working hard: steering and holding weight
    return float(np.abs(e - e[0]).max() / e[0]), float(abs(e[-1] - e[0]) / e[0])


def test_energy_conserved_without_thrust_and_drag() -> None:
    coarse, _ = _energy_drift(1e-4)
    fine, fine_end = _energy_drift(1e-5)
    assert fine <= 1e-6, fine
    assert 8.0 <= coarse / fine <= 12.0, (coarse, fine)  # first order, not spurious work
    assert fine_end <= fine
