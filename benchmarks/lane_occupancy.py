"""How busy the lanes kernel's lanes are, from a finished sweep's step counts.

A kernel call runs its engagements through `shares` sets of W = 8 lanes; a lane that
finds no engagement left idles (it still costs a step) until the call's last engagement
ends. From the `n_steps` of a results directory, in index order, this replays a sweep's
kernel calls of B engagements on two threads, each lane taking the next engagement the
moment it is free, and prints the share of lane-steps that did work:

- "static k": k shares dealt round-robin (engagement j to share j mod k), the shares
  handed to the threads one at a time (what the kernel did before its shared queue:
  k = 4 per thread);
- "queue": every lane of every thread takes from one queue (the kernel now), in index order;
- "queue, longest first": the same queue, each call ordered by stoop.schedule.LongestFirst
  (what a sweep does now), learning from the calls replayed before it;
- "queue, longest first (known)": ordered by the true step counts, the bound of any order.

The fixed-step rows replay the same engagements at dt = 1e-4 s throughout
(n_steps = t_end / 1e-4). Writes benchmarks/results/lane_occupancy.json.

Usage: python benchmarks/lane_occupancy.py RESULTS_DIR [--calls 40]
"""

from __future__ import annotations

import argparse
import heapq
import json
import sys
from pathlib import Path

import numpy as np
import pyarrow.dataset as ds

W, THREADS = 8, 2
HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE.parent))

from stoop.sampling import Ranges  # noqa: E402
from stoop.schedule import LongestFirst  # noqa: E402


def lanes_busy_until(steps: np.ndarray, lanes: int) -> int:
    """When the last of `lanes` greedy lanes finishes the engagements `steps`, in order."""
    free = [0] * lanes
    for s in steps:
        heapq.heappush(free, heapq.heappop(free) + int(s))
    return max(free)


def static_shares(steps: np.ndarray, shares: int) -> int:
    ends = [lanes_busy_until(steps[k::shares], W) for k in range(shares)]
    threads = [0] * THREADS
    for e in ends:  # prange with chunk size 1: the next share to the first free thread
        heapq.heappush(threads, heapq.heappop(threads) + e)
    return max(threads)


def occupancy(steps: np.ndarray, strat: np.ndarray, ranges: Ranges, batch: int,
              calls: int) -> dict[str, float]:
    out: dict[str, list[float]] = {}
    order = LongestFirst(ranges)
    for c in range(min(calls, len(steps) // batch)):
        x, st = steps[c * batch:(c + 1) * batch], strat[c * batch:(c + 1) * batch]
        work = x.sum() / (THREADS * W)
        for k in (2, 4, 8):
            out.setdefault(f"static {k}", []).append(work / static_shares(x, k))
        out.setdefault("queue", []).append(work / lanes_busy_until(x, THREADS * W))
        out.setdefault("queue, longest first", []).append(
            work / lanes_busy_until(x[order.order(st)], THREADS * W))
        order.learn(st, x)
        out.setdefault("queue, longest first (known)", []).append(
            work / lanes_busy_until(np.sort(x)[::-1], THREADS * W))
    return {k: round(float(np.mean(v)), 3) for k, v in out.items()}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("results", type=Path)
    ap.add_argument("--calls", type=int, default=40)
    args = ap.parse_args()
    t = ds.dataset(args.results, format="parquet", partitioning="hive").to_table(
        columns=["index", "n_steps", "t_end", "N", "altitude", "distance"]).sort_by("index")
    strat = {a: t[a].to_numpy() for a in ("N", "altitude", "distance")}
    ranges = Ranges(**{a: (float(v.min()), float(v.max())) for a, v in strat.items()})
    strat = np.rec.fromarrays(list(strat.values()), names=list(strat))
    steps = {"as run": t["n_steps"].to_numpy(),
             "fixed step": np.round(t["t_end"].to_numpy() / 1e-4).astype(np.int64)}
    doc = {"results": str(args.results), "rows": t.num_rows, "threads": THREADS, "W": W,
           "calls": args.calls, "occupancy": {}}
    for name, s in steps.items():
        for batch in (250, 500, 1000, 1500, 3000):
            doc["occupancy"][f"{name}, {batch} per call"] = occ = occupancy(
                s, strat, ranges, batch, args.calls)
            print(f"{name:10s} {batch:5d} per call: {occ}", flush=True)
    (HERE / "results").mkdir(exist_ok=True)
    (HERE / "results" / "lane_occupancy.json").write_text(json.dumps(doc, indent=2) + "\n")


if __name__ == "__main__":
    main()
