"""A/B of the order a lanes call runs its engagements: index order against longest first.

Runs the first `--chunks` chunks of the jinking baseline (the default chunk of 5000) through
`stoop.sweep.chunk_batches`, the sweep's own loop, twice per chunk in one process: in
index order (what sweeps did before stoop.schedule) and longest first (`LongestFirst`,
learning over the chunks as a sweep does). Which goes first alternates from chunk to chunk.
Both give the same bytes (checked); the figure is the median over chunks of the wall-time
ratio. benchmarks/lane_occupancy.py replays the same question on a finished sweep's step
counts. Writes benchmarks/results/ab_order.json.

Usage: python benchmarks/ab_order.py [--chunks 6] [--fixed-chunks 3] [--threads 2]
"""

from __future__ import annotations

import argparse
import hashlib
import json
import os
import statistics
import sys
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE.parent))

from stoop.config import baseline_scenario, fast_scenario  # noqa: E402
from stoop.fingerprint import kernel_id  # noqa: E402
from stoop.kernel import run_batch  # noqa: E402
from stoop.machine import cpu_model, vector_text  # noqa: E402
from stoop.plan import Chunk  # noqa: E402
from stoop.sampling import draw_strategies  # noqa: E402
from stoop.schedule import LongestFirst  # noqa: E402
from stoop.sweep import TARGET_BATCH_S, BatchSizer, _first_batch, chunk_batches  # noqa: E402

CHUNK = 5000  # the default [run] chunk


def _run(sc, ch, threads, state):
    t0 = time.perf_counter()
    parts = [r for r, _ in chunk_batches(sc, ch, threads, state["sizer"], order=state["order"])]
    wall = time.perf_counter() - t0
    digest = hashlib.sha256(b"".join(p.tobytes() for p in parts)).hexdigest()[:16]
    return wall, digest, len(parts)


def ab(sc, chunks: int, threads: int) -> dict:
    run_batch(sc.model, draw_strategies(sc.ranges, sc.seed, 0, 8), sc.seed, threads=threads,
              kernel=sc.kernel)  # load the cached kernel
    states = {name: {"sizer": BatchSizer(TARGET_BATCH_S, _first_batch(threads)),
                     "order": LongestFirst(sc.ranges) if name == "longest first" else None}
              for name in ("index order", "longest first")}
    rows = []
    for c in range(chunks):
        ch = Chunk(c, c * CHUNK, (c + 1) * CHUNK)
        names = list(states) if c % 2 == 0 else list(states)[::-1]
        rec = {"chunk": c, "load": round(os.getloadavg()[0], 2)}
        for name in names:
            wall, digest, calls = _run(sc, ch, threads, states[name])
            rec[name] = {"wall_s": round(wall, 3), "digest": digest, "calls": calls}
        rec["same_bytes"] = rec["index order"]["digest"] == rec["longest first"]["digest"]
        rec["ratio"] = round(rec["index order"]["wall_s"] / rec["longest first"]["wall_s"], 4)
        print(json.dumps(rec), flush=True)
        rows.append(rec)
    later = [r["ratio"] for r in rows[1:]] or [rows[0]["ratio"]]  # chunk 0: still learning
    return {"chunks": rows, "ratio_median": statistics.median(later),
            "ratio_median_all": statistics.median(r["ratio"] for r in rows),
            "same_bytes": all(r["same_bytes"] for r in rows)}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--chunks", type=int, default=6, help="chunks of the --fast path")
    ap.add_argument("--fixed-chunks", type=int, default=3, help="chunks of the fixed step")
    ap.add_argument("--threads", type=int, default=2)
    args = ap.parse_args()
    sc = baseline_scenario("jinking")
    doc = {"machine": {"cpu": cpu_model(), "vector": vector_text(), "cpus": os.cpu_count()},
           "kernel_id": kernel_id("lanes"), "threads": args.threads, "chunk": CHUNK,
           "when": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime()), "paths": {}}
    for name, scen, k in (("--fast", fast_scenario(sc), args.chunks),
                          ("fixed step (default)", sc, args.fixed_chunks)):
        if k > 0:
            print(f"# {name}", flush=True)
            doc["paths"][name] = res = ab(scen, k, args.threads)
            print(f"{name}: index order / longest first, median over chunks 1..: "
                  f"{res['ratio_median']:.3f} (same bytes: {res['same_bytes']})", flush=True)
    (HERE / "results").mkdir(exist_ok=True)
    (HERE / "results" / "ab_order.json").write_text(json.dumps(doc, indent=2) + "\n")


if __name__ == "__main__":
    main()
