"""Steps and time per engagement: fixed 1e-4 s step against the range-adaptive step.

For each prey motion the same strategies (seed 2018, the paper's full box) run serially
with the fixed step and with `[integration] dt_far`, `switch_distance`; both in this
process, alternating, so that the ratio is measured under the same load. Prints a table
and writes benchmarks/results/adaptive_step.json, with the projected wall time of a
`--n 1000000` jinking sweep on this machine (all cores, the measured ns per engagement
divided by the core count: the prange driver scales ~1.95x on 2 cores, kernel.json).

Usage: python benchmarks/bench_adaptive_step.py [--n 200] [--repeat 3]
           [--dt-far 1e-3] [--switch-distance 50]
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import os
import time
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n", type=int, default=200)
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--dt-far", type=float, default=1e-3)
    ap.add_argument("--switch-distance", type=float, default=50.0)
    a = ap.parse_args()

    from bench_kernel import machine

    from stoop.kernel import run_batch
    from stoop.model import Integration, Model, PreyMotion
    from stoop.sampling import Ranges, draw_strategies

    seed = 2018
    s = draw_strategies(Ranges(), seed, 0, a.n)
    rows = {}
    for motion in ("straight", "smooth", "jinking"):
        fixed = Model(prey_motion=PreyMotion(motion=motion))
        fast = dataclasses.replace(
            fixed, integration=Integration(dt_far=a.dt_far, switch_distance=a.switch_distance)
        )
        for m in (fixed, fast):
            run_batch(m, s[:2], seed, parallel=False)  # compile / load
        times: dict[str, list[float]] = {"fixed": [], "adaptive": []}
        res = {}
        for _ in range(a.repeat):
            for name, m in (("fixed", fixed), ("adaptive", fast)):
                t0 = time.perf_counter()
                res[name] = run_batch(m, s, seed, parallel=False)
                times[name].append(time.perf_counter() - t0)
        row = {}
        for name in ("fixed", "adaptive"):
            wall = float(np.median(times[name]))
            steps = int(res[name]["n_steps"].sum())
            row[name] = {
                "steps_per_engagement": steps / a.n,
                "ns_per_step": 1e9 * wall / steps,
                "ms_per_engagement": 1e3 * wall / a.n,
                "runs_s": times[name],
                "catch_rate": float(np.mean(res[name]["outcome"] == 0)),
            }
        row["step_ratio"] = (row["fixed"]["steps_per_engagement"]
                             / row["adaptive"]["steps_per_engagement"])
        row["time_ratio"] = (row["fixed"]["ms_per_engagement"]
                             / row["adaptive"]["ms_per_engagement"])
        rows[motion] = row
    cores = os.cpu_count() or 1
    project = {name: rows["jinking"][name]["ms_per_engagement"] * 1e-3 * 1e6 / cores / 3600
               for name in ("fixed", "adaptive")}
    doc = {
        "benchmark": "adaptive_step", "date": time.strftime("%Y-%m-%dT%H:%M:%S%z"),
        "machine": machine(), "strategies": a.n, "dt_far": a.dt_far,
        "switch_distance": a.switch_distance, "per_prey": rows,
        "projected_1e6_jinking_hours": project, "cores": cores,
        "target": {"jinking_step_ratio_min": 5.0},
    }
    out = HERE / "results" / "adaptive_step.json"
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(json.dumps(doc, indent=2) + "\n")
    print(f"machine: {doc['machine'].get('cpu', '?')}, {cores} cpus; dt_far {a.dt_far:g} s, "
          f"switch {a.switch_distance:g} m, {a.n} strategies, serial, median of {a.repeat}")
    print(f"{'prey':<9}{'steps/eng fixed':>16}{'adaptive':>10}{'ratio':>7}"
          f"{'ms/eng fixed':>14}{'adaptive':>10}{'ratio':>7}{'ns/step f|a':>14}")
    for m, r in rows.items():
        f, d = r["fixed"], r["adaptive"]
        print(f"{m:<9}{f['steps_per_engagement']:>16,.0f}{d['steps_per_engagement']:>10,.0f}"
              f"{r['step_ratio']:>7.2f}{f['ms_per_engagement']:>14.2f}"
              f"{d['ms_per_engagement']:>10.2f}{r['time_ratio']:>7.2f}"
              f"{f['ns_per_step']:>8.0f}|{d['ns_per_step']:.0f}")
    print(f"projected --n 1000000 jinking on {cores} cores: fixed {project['fixed']:.1f} h, "
          f"adaptive {project['adaptive']:.1f} h; wrote {out}")


if __name__ == "__main__":
    main()
