"""The lanes kernel's cost per engagement-step: fixed step against `--fast`, and 1 against
2 threads, alternating in one process on the same strategies.

Two figures that the sweep-level benchmarks mix together:

- the `--fast` premium: ns per engagement-step on one thread, jinking baseline, at the
  fixed step (dt = 1e-4 s) and with the range-adaptive step (dt_far = 1e-3 s). At dt_far
  a lane's vision sample falls due every 50 steps instead of 500, so the per-lane scalar
  pass runs in about 15 % of the steps instead of 1.6 %;
- two-thread scaling of `--fast` calls: the same call on 1 and on 2 threads (wall time).

Rounds alternate which goes first; medians of the per-round ratios. Writes
benchmarks/results/step_costs.json.

Usage: python benchmarks/step_costs.py [--rounds 3] [--fixed 120] [--fast 600] [--calls 800]
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import sys
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE.parent))

from stoop.machine import cpu_model, vector_text  # noqa: E402


def _ns(sc, strategies, threads: int) -> float:
    from stoop.kernel import run_batch

    t0 = time.perf_counter()
    out = run_batch(sc.model, strategies, 7, threads=threads, kernel="lanes")
    return 1e9 * (time.perf_counter() - t0) / int(out["n_steps"].sum())


def main() -> None:
    from stoop.config import baseline_scenario, fast_scenario
    from stoop.kernel import run_batch
    from stoop.sampling import draw_strategies
    from stoop.sweep import git_commit

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--rounds", type=int, default=3)
    ap.add_argument("--fixed", type=int, default=120, help="engagements per fixed-step call")
    ap.add_argument("--fast", type=int, default=600, help="engagements per --fast call")
    ap.add_argument("--calls", type=int, default=800, help="engagements per scaling call")
    args = ap.parse_args()
    fixed = baseline_scenario("jinking")
    fast = fast_scenario(fixed)
    for sc in (fixed, fast):  # load the cached kernel (or compile it) before timing
        run_batch(sc.model, draw_strategies(sc.ranges, 7, 0, 16), 7, threads=2, kernel="lanes")
    load0 = os.getloadavg()
    step = {"fixed": [], "fast": []}
    for r in range(args.rounds):
        base = 10_000 + 1000 * r
        order = [("fixed", fixed, args.fixed), ("fast", fast, args.fast)]
        for name, sc, n in (order if r % 2 == 0 else order[::-1]):
            step[name].append(_ns(sc, draw_strategies(sc.ranges, 7, base, base + n), 1))
            print(f"round {r}: {name:5s} one thread {step[name][-1]:6.1f} ns per step", flush=True)
    threads = {1: [], 2: []}
    for r in range(args.rounds + 1):
        base = 50_000 + args.calls * r
        s = draw_strategies(fast.ranges, 7, base, base + args.calls)
        for th in ((1, 2) if r % 2 == 0 else (2, 1)):
            threads[th].append(_ns(fast, s, th))
            print(f"round {r}: --fast, {th} thread(s) {threads[th][-1]:6.1f} ns per step (wall)",
                  flush=True)
    premium = [b / a for a, b in zip(step["fixed"], step["fast"], strict=True)]
    scaling = [a / b for a, b in zip(threads[1], threads[2], strict=True)]
    doc = {
        "machine": {"cpu": cpu_model(), "vector": vector_text(), "cpus": os.cpu_count()},
        "commit": git_commit(),
        "load": [round(load0[0], 2), round(os.getloadavg()[0], 2)],
        "one_thread_ns_per_step": {k: [round(x, 1) for x in v] for k, v in step.items()},
        "fast_over_fixed_per_step": {"median": round(statistics.median(premium), 3),
                                     "rounds": [round(x, 3) for x in premium]},
        "fast_ns_per_step_wall": {str(k): [round(x, 1) for x in v] for k, v in threads.items()},
        "two_thread_scaling": {"median": round(statistics.median(scaling), 3),
                               "rounds": [round(x, 3) for x in scaling]},
        "engagements": {"fixed": args.fixed, "fast": args.fast, "scaling": args.calls},
    }
    print(f"--fast / fixed per step {doc['fast_over_fixed_per_step']['median']}; "
          f"two-thread scaling {doc['two_thread_scaling']['median']} "
          f"({doc['machine']['cpu']}, {doc['machine']['vector']})")
    out = HERE / "results" / "step_costs.json"
    out.write_text(json.dumps(doc, indent=2) + "\n")
    print(f"wrote {out}")


if __name__ == "__main__":
    main()
