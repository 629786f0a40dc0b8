"""Full-length robustness run: 10 000 random strategies per prey at t_max = 40 s.

The CI test (tests/test_kernel.py::test_robust_over_full_ranges) runs the same
strategies for 0.5 s each; this runs them to the end. Prints the outcome counts and
any non-finite field, writes benchmarks/results/robustness.json.

Usage: python scripts/robustness.py [--n 10000] [--threads T]
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

import numpy as np

from stoop.kernel import OUTCOMES, run_batch
from stoop.model import Model, PreyMotion
from stoop.sampling import Ranges, draw_strategies

OUT = Path(__file__).resolve().parents[1] / "benchmarks" / "results" / "robustness.json"
FIELDS = ("t_end", "min_distance", "t_min_distance", "falcon_speed_at_min",
          "prey_speed_at_min", "falcon_max_speed")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n", type=int, default=10_000)
    ap.add_argument("--threads", type=int, default=None)
    args = ap.parse_args()
    s = draw_strategies(Ranges(), 2018, 0, args.n)
    doc: dict = {"n": args.n, "seed": 2018, "t_max": 40.0, "per_prey": {}}
    for motion in ("straight", "smooth", "jinking"):
        t0 = time.time()
        r = run_batch(Model(prey_motion=PreyMotion(motion=motion)), s, 2018, args.threads)
        counts = {name: int(np.sum(r["outcome"] == k)) for k, name in enumerate(OUTCOMES)}
        bad = {f: int(np.sum(~np.isfinite(r[f]))) for f in FIELDS}
        doc["per_prey"][motion] = {
            "outcomes": counts, "non_finite": bad, "wall_s": time.time() - t0,
            "mean_steps": float(r["n_steps"].mean()),
        }
        print(motion, counts, "non-finite:", bad, f"{time.time() - t0:.0f} s", flush=True)
    ok = all(v["outcomes"]["error"] == 0 and not any(v["non_finite"].values())
             for v in doc["per_prey"].values())
    doc["ok"] = ok
    OUT.parent.mkdir(parents=True, exist_ok=True)
    OUT.write_text(json.dumps(doc, indent=2) + "\n")
    print("ok" if ok else "FAILED", f"-> {OUT}")
    raise SystemExit(0 if ok else 1)


if __name__ == "__main__":
    main()
