"""Whole engagements, lanes kernel vs scalar kernel: the issue #13 statistical check.

For each case (a prey motion under the baseline model, or the jinking baseline under a
variant the lanes kernel gained in issue #20: the continuous delay, χ = 0.01, the
continuous delay at the range-adaptive step), n strategies (seed 2018, the paper's full
ranges) run through both kernels, each with the same model. Reported per case, with the tests of
tests/test_lanes.py (`compare`): catch rates by a two-proportion z-test, outcome
distributions by a chi-square test, the mean intercept speed (falcon speed at the catch)
by Welch's t-test; each passes at 99 % when its p-value is > 0.01. Also how many rows
have the same outcome and n_steps (most: the kernels differ in the last bits only, which
the chaos of a pursuit amplifies over seconds), and the wall times. Writes
benchmarks/results/lanes_vs_scalar.json.

Usage: python scripts/lanes_vs_scalar.py [--n 10000] [--threads 2] [--t-max 40]
       [--case jinking_continuous ...] [--keep]

Each finished case is written at once (with --keep, the cases already in the file stay):
an interrupted run is resumed by naming the cases still missing.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from dataclasses import replace
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from stoop.fingerprint import kernel_id  # noqa: E402
from stoop.kernel import (  # noqa: E402
    CATCH,
    OUTCOMES,
    run_batch,  # noqa: E402
)
from stoop.model import Guidance, Integration, Model, PreyMotion  # noqa: E402
from stoop.sampling import Ranges, draw_strategies  # noqa: E402
from tests.test_lanes import compare  # noqa: E402

OUT = ROOT / "benchmarks" / "results" / "lanes_vs_scalar.json"
#: the issue's check: 10^4 strategies per case, the model's own t_max
_JINKING = PreyMotion(motion="jinking")
CASES = {
    "straight": Model(prey_motion=PreyMotion(motion="straight")),
    "smooth": Model(prey_motion=PreyMotion(motion="smooth")),
    "jinking": Model(prey_motion=_JINKING),
    "jinking_continuous": Model(prey_motion=_JINKING, guidance=Guidance(delay="continuous")),
    "jinking_chi_0.01": Model(prey_motion=_JINKING, guidance=Guidance(chi=0.01)),
    "jinking_continuous_adaptive": Model(
        prey_motion=_JINKING, guidance=Guidance(delay="continuous"),
        integration=Integration(dt_far=1e-3, switch_distance=50.0)),
}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n", type=int, default=10_000, help="strategies per prey")
    ap.add_argument("--threads", type=int, default=None)
    ap.add_argument("--t-max", type=float, default=None, help="s; default the model's 40 s")
    ap.add_argument("--case", nargs="*", default=list(CASES), choices=list(CASES))
    ap.add_argument("--keep", action="store_true",
                    help="keep the other prey's rows already in the results file")
    args = ap.parse_args()
    seed = 2018
    s = draw_strategies(Ranges(), seed, 0, args.n)
    doc = {"n_per_case": args.n, "seed": seed, "threads": args.threads,
           "kernel_id": {"scalar": kernel_id(), "lanes": kernel_id("lanes")},
           "test_level": 0.01, "per_case": {}}
    if args.keep and OUT.exists():
        old = json.loads(OUT.read_text())
        rows = {**old.get("per_prey", {}), **old.get("per_case", {})}  # older files: per prey
        for name, row in rows.items():
            if name not in args.case:  # each row names the kernels it was measured with
                row.setdefault("kernel_id", old.get("kernel_id", old.get("kernel_hash")))
                row.setdefault("n", old.get("n_per_case", old.get("n_per_prey")))
                doc["per_case"][name] = row
    for motion in args.case:
        m = CASES[motion]
        if args.t_max is not None:
            m = replace(m, integration=replace(m.integration, t_max=args.t_max))
        doc["t_max"] = m.integration.t_max
        wall = {}
        res = {}
        for kernel in ("scalar", "lanes"):
            t0 = time.perf_counter()
            res[kernel] = run_batch(m, s, seed, threads=args.threads, kernel=kernel)
            wall[kernel] = time.perf_counter() - t0
        a, b = res["lanes"], res["scalar"]
        p = compare(a, b)
        same = (a["outcome"] == b["outcome"]) & (a["n_steps"] == b["n_steps"])
        row = dict(p)
        row["catch_rate_lanes"] = row.pop("catch_rate_a")
        row["catch_rate_scalar"] = row.pop("catch_rate_b")
        for name, r in (("lanes", a), ("scalar", b)):
            row[f"outcome_counts_{name}"] = {o: int(np.sum(r["outcome"] == k))
                                             for k, o in enumerate(OUTCOMES)}
            v = r["falcon_speed_at_min"][r["outcome"] == CATCH]
            row[f"mean_intercept_speed_{name}"] = float(v.mean()) if len(v) else None
        row["rows_same_outcome_and_steps"] = float(same.mean())
        bits = [x.tobytes() == y.tobytes() for x, y in zip(a, b, strict=True)]
        row["rows_bit_identical"] = float(np.mean(bits))
        row["wall_s"] = wall
        row["steps"] = {"scalar": int(b["n_steps"].sum()), "lanes": int(a["n_steps"].sum())}
        row["kernel_id"] = doc["kernel_id"]
        row["n"] = args.n
        row["passes_99"] = all(row[k] > 0.01 for k in ("catch_p", "outcomes_p",
                                                       "intercept_speed_p"))
        row["model"] = m.to_dict()["guidance"] | {"integration": m.to_dict()["integration"],
                                                  "prey": m.prey_motion.motion}
        doc["per_case"][motion] = row
        print(motion, json.dumps(row), flush=True)
        OUT.parent.mkdir(parents=True, exist_ok=True)
        OUT.write_text(json.dumps(doc, indent=2) + "\n")
    print(f"wrote {OUT}")


if __name__ == "__main__":
    main()
