"""Dask executor: worker warm-up (cold and warm numba cache) and throughput against the
local executor on the same machine, same scenario, same run.

Writes benchmarks/results/dask.json. Usage:
    python benchmarks/bench_dask.py [--n 200] [--chunk 25] [--workers 2]
"""

from __future__ import annotations

import argparse
import json
import os
import tempfile
import time
from pathlib import Path

from stoop.config import CONFIG_DIR, load_scenario
from stoop.store import MemoryStore
from stoop.sweep import Sweep

RESULTS = Path(__file__).resolve().parent / "results"


def dask_run(sc, workers: int, threads: int) -> dict:
    from distributed import Client

    from stoop.distributed import DaskSweep, local_cluster

    t0 = time.perf_counter()
    cluster = local_cluster(workers, threads=threads)
    client = Client(cluster)
    t1 = time.perf_counter()
    sw = Sweep(sc, MemoryStore())
    d = DaskSweep(sw, client, threads=threads, return_tables=True)
    info = d.warm_up()
    t2 = time.perf_counter()
    for _ in d.run():
        pass
    t3 = time.perf_counter()
    client.close()
    cluster.close()
    return {
        "cluster_start_s": t1 - t0,
        "warm_up_s": t2 - t1,
        "per_worker_warm_s": [w["warm_s"] for w in info],
        "threading_layer": info[0]["layer"],
        "run_s": t3 - t2,
        "eng_per_s": sc.n / (t3 - t2),
        "table": sw.store.read(),
    }


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n", type=int, default=200)
    ap.add_argument("--chunk", type=int, default=25)
    ap.add_argument("--workers", type=int, default=2)
    args = ap.parse_args()
    sc = load_scenario(CONFIG_DIR / "baseline-jinking.toml",
                       {"n": args.n, "chunk": args.chunk, "out": tempfile.mkdtemp()})
    cores = os.cpu_count() or 1
    threads = max(1, cores // args.workers)
    with tempfile.TemporaryDirectory() as cold:
        base = os.environ.get("STOOP_NUMBA_BASE")
        os.environ["STOOP_NUMBA_BASE"] = cold  # workers inherit it: an empty cache
        try:
            cold_run = dask_run(load_scenario(CONFIG_DIR / "quick.toml",
                                              {"n": 4, "chunk": 2, "out": cold}), args.workers,
                                threads)
        finally:
            if base is None:
                os.environ.pop("STOOP_NUMBA_BASE")
            else:
                os.environ["STOOP_NUMBA_BASE"] = base
    cold_run.pop("table")
    warm = dask_run(sc, args.workers, threads)
    table = warm.pop("table")
    t0 = time.perf_counter()
    local = Sweep(sc, MemoryStore(), threads=cores)
    for _ in local.run():
        pass
    local_s = time.perf_counter() - t0
    doc = {
        "benchmark": "dask",
        "date": time.strftime("%Y-%m-%dT%H:%M:%S%z"),
        "machine": {"cpu_count": cores, "loadavg": os.getloadavg()},
        "scenario": "baseline-jinking",
        "n": args.n,
        "chunk": args.chunk,
        "workers": args.workers,
        "numba_threads_per_worker": threads,
        "cold_cache": cold_run,
        "warm_cache": warm,
        "local": {"threads": cores, "run_s": local_s, "eng_per_s": args.n / local_s},
        "dask_over_local_throughput": warm["eng_per_s"] / (args.n / local_s),
        "identical_rows": bool(local.store.read().equals(table)),
    }
    RESULTS.mkdir(parents=True, exist_ok=True)
    (RESULTS / "dask.json").write_text(json.dumps(doc, indent=2, default=float) + "\n")
    print(f"cold warm-up per worker: {[round(x, 2) for x in cold_run['per_worker_warm_s']]} s; "
          f"warm: {[round(x, 2) for x in warm['per_worker_warm_s']]} s")
    print(f"local {doc['local']['eng_per_s']:.1f} eng/s, LocalCluster({args.workers}) "
          f"{warm['eng_per_s']:.1f} eng/s, identical rows: {doc['identical_rows']}")


if __name__ == "__main__":
    main()
