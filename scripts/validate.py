"""Print and save the numbers of README "Validation" (benchmarks/results/validation.json).

Runs in about a minute: envelope vs paper, Table 5 convergence (jinking, full stoop
and first second; smooth), the S5 Fig bank reversal, and the physical sanity measures.
"""

from __future__ import annotations

import json
import math
import sys
import time
from dataclasses import replace
from pathlib import Path

import numpy as np

from stoop import envelope, sanity
from stoop.converge import convergence_table
from stoop.model import Model, PreyMotion
from stoop.paper import ENVELOPE, TABLE5
from stoop.physics import libm
from stoop.physics.flight import roll_step
from stoop.species import BUILTIN, FALCON, pack_species

OUT = Path(__file__).resolve().parents[1] / "benchmarks" / "results" / "validation.json"


def bank_reversal_error() -> float:
    p = pack_species(replace(FALCON, roll_acc_cap=5000.0))

    def run(dt: float) -> np.ndarray:
        ez, w, out = (0.0, 0.0, 1.0), 0.0, []
        every = round(1e-4 / dt)
        for k in range(round(0.1 / dt) + 1):
            if k % every == 0:
                out.append(math.atan2(-ez[1], ez[2]))
            ez, w, _ = roll_step(
                p, 100.0, (1.0, 0.0, 0.0), ez, (0.0, -1e-12, -1.0), w, dt, libm.atan2, libm.sincos
            )
        return np.unwrap(out)

    return float(np.abs(run(1e-4) - run(1e-5)).max())


def main() -> None:
    t0 = time.time()
    doc: dict = {"envelope": {}, "envelope_paper": ENVELOPE}
    for name, sp in BUILTIN.items():
        doc["envelope"][name] = envelope.summary(sp)
    dts = (1e-1, 1e-2, 1e-3, 1e-4, 1e-5)
    doc["table5_paper"] = TABLE5
    doc["table5_jinking_full"] = convergence_table(Model(), dts, catch_n=0)
    doc["table5_jinking_1s"] = convergence_table(Model(), dts, horizon=1.0)
    doc["table5_smooth_full"] = convergence_table(Model(prey_motion=PreyMotion("smooth")), dts)
    doc["bank_reversal_max_error_rad"] = bank_reversal_error()
    top = sanity.stoop_top_speed()
    doc["stoop_top_speed"] = [float(top.min()), float(top.max())]
    for t in (2.0, 3.0, 5.0):
        e = sanity.straight_elevation(range(30), t)
        doc[f"straight_fraction_within_2.5deg_at_{t:g}s"] = float(np.mean(e <= 2.5))
    for m in ("smooth", "jinking"):
        a = sanity.altitude_excursion(m, range(30))
        doc[f"{m}_fraction_time_within_20m"] = float(a["fraction_within_20m"].mean())
        doc[f"{m}_max_abs_dz_median"] = float(np.median(a["max_abs_dz"]))
        doc[f"{m}_max_abs_dz_max"] = float(a["max_abs_dz"].max())
        doc[f"{m}_mean_roll_acc_10ms"] = sanity.mean_roll_acceleration(m, range(6))
        doc[f"{m}_mean_load_factor"] = sanity.mean_load_factor(m, range(6))
    doc["wall_s"] = time.time() - t0
    OUT.parent.mkdir(parents=True, exist_ok=True)
    text = json.dumps(doc, indent=2, default=lambda o: {str(k): v for k, v in o.items()})
    OUT.write_text(text + "\n")
    json.dump(doc, sys.stdout, indent=1, default=str)
    print(f"\nwrote {OUT}")


if __name__ == "__main__":
    main()
