"""A whole `stoop sweep` with each batch kernel: wall time, projected 10⁶, warm start.

Issue #13's end-to-end figures, measured as a user sees them (the CLI in a subprocess,
strategy draws, Parquet writes and all):

1. warm start, per kernel: a fresh process imports stoop and runs one short engagement
   from a numba cache that an identical earlier process filled (the cold compile time
   of that earlier process is reported too);
2. after an untimed 8-engagement sweep per kernel (so no compilation is timed),
   `stoop sweep --prey jinking --n N --kernel K --quiet` into a temporary directory, per
   kernel, alternating scalar / lanes for `--repeat` rounds (the same strategies and seed
   for both: the ratio is paired); wall time, rows per second, ns per engagement-step
   (wall × threads / total steps), and the projected wall time of `--n 1000000` (wall ×
   10⁶ / N: the strategies are a uniform sample of the same box, so steps per
   engagement are the same on average).

The machine is stated in the JSON with its load average before and after: these are
wall times on a shared 2-vCPU VM, so read the ratio first.

Writes benchmarks/results/sweep_kernels.json.

Usage: python benchmarks/bench_sweep_kernels.py [--n 20000] [--repeat 1] [--threads 2]
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from stoop.fingerprint import kernel_id
from stoop.machine import cpu_model

HERE = Path(__file__).resolve().parent
RESULTS = HERE / "results"
KERNELS = ("scalar", "lanes")

_PROBE = """
import time; t0 = time.perf_counter()
from stoop.kernel import run_batch
from stoop.model import Integration, Model
from stoop.sampling import Ranges, draw_strategies
t1 = time.perf_counter()
s = draw_strategies(Ranges(), 1, 0, 2)
run_batch(Model(integration=Integration(t_max=0.05)), s, 1, kernel={kernel!r})
t2 = time.perf_counter()
print(t1 - t0, t2 - t1, t2 - t0)
"""


def start_times(kernel: str, cache: str) -> dict:
    """Cold (empty cache) then warm (same cache) process: import, first call, total (s)."""
    env = dict(os.environ, NUMBA_CACHE_DIR=cache)
    env.pop("STOOP_NUMBA_BASE", None)
    out = {}
    for name in ("cold", "warm"):
        t0 = time.perf_counter()
        r = subprocess.run([sys.executable, "-c", _PROBE.format(kernel=kernel)], env=env,
                           capture_output=True, text=True, check=True)
        wall = time.perf_counter() - t0
        imp, call, total = map(float, r.stdout.split()[-3:])
        out[name] = {"import_s": imp, "first_call_s": call, "in_process_s": total,
                     "process_wall_s": wall}
    return out


def sweep_once(kernel: str, n: int, threads: int, out: Path) -> dict:
    """One `stoop sweep --prey jinking` in a subprocess: wall time and the rows' steps."""
    import pyarrow.compute as pc
    import pyarrow.dataset as ds

    cmd = [sys.executable, "-c", "from stoop.cli import main; main()", "sweep", "--prey",
           "jinking", "--n", str(n), "--kernel", kernel, "--threads", str(threads),
           "--quiet", "--out", str(out)]
    t0 = time.perf_counter()
    r = subprocess.run(cmd, capture_output=True, text=True)
    wall = time.perf_counter() - t0
    if r.returncode != 0:
        raise SystemExit(f"{' '.join(cmd)} failed ({r.returncode}):\n{r.stderr}")
    table = ds.dataset(out, format="parquet", partitioning="hive").to_table(
        columns=["n_steps", "catch"]
    )
    steps = int(pc.sum(table.column("n_steps")).as_py())
    rows = table.num_rows
    caught = int(pc.sum(table.column("catch").cast("int64")).as_py())
    return {
        "wall_s": wall,
        "rows": rows,
        "steps": steps,
        "rows_per_s": rows / wall,
        "ns_per_engagement_step": wall * threads / steps * 1e9,
        "catch_rate": caught / rows,
        "projection_1e6_h": wall * 1e6 / n / 3600,
    }


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n", type=int, default=20000, help="engagements per sweep (default 20000)")
    ap.add_argument("--repeat", type=int, default=1, help="alternating rounds (median kept)")
    ap.add_argument("--threads", type=int, default=2, help="numba threads (default 2)")
    ap.add_argument("--skip-start", action="store_true", help="skip the warm-start probe")
    a = ap.parse_args()
    doc: dict = {
        "benchmark": "bench_sweep_kernels",
        "date": time.strftime("%Y-%m-%d %H:%M:%S"),
        "machine": {"cpu": cpu_model(), "cores": os.cpu_count(),
                    "python": platform.python_version(), "loadavg_start": os.getloadavg()},
        "command": f"stoop sweep --prey jinking --n {a.n} --kernel K --threads {a.threads}",
        "kernel_id": {k: kernel_id(k) for k in KERNELS},
        "start": {},
        "sweep": {k: [] for k in KERNELS},
    }
    if not a.skip_start:
        for kernel in KERNELS:
            with tempfile.TemporaryDirectory() as cache:
                doc["start"][kernel] = st = start_times(kernel, cache)
            print(f"{kernel}: cold {st['cold']['in_process_s']:.1f} s, warm "
                  f"{st['warm']['in_process_s']:.2f} s in process "
                  f"({st['warm']['process_wall_s']:.2f} s with the interpreter)",
                  flush=True)
    for kernel in KERNELS:  # the sweep's own compiled functions into the default cache
        with tempfile.TemporaryDirectory() as d:
            sweep_once(kernel, 8, a.threads, Path(d) / "res")
    for rep in range(a.repeat):
        for kernel in KERNELS if rep % 2 == 0 else KERNELS[::-1]:
            with tempfile.TemporaryDirectory() as d:
                res = sweep_once(kernel, a.n, a.threads, Path(d) / "res")
            doc["sweep"][kernel].append(res)
            print(f"{kernel}: {res['wall_s']:.0f} s wall, {res['ns_per_engagement_step']:.1f} ns"
                  f" per engagement-step x thread, catch {res['catch_rate']:.4f}, projected "
                  f"--n 1000000: {res['projection_1e6_h']:.2f} h", flush=True)
    med = {k: statistics.median(r["wall_s"] for r in doc["sweep"][k]) for k in KERNELS}
    doc["median_wall_s"] = med
    doc["speedup_scalar_over_lanes"] = med["scalar"] / med["lanes"]
    doc["projection_1e6_h"] = {k: med[k] * 1e6 / a.n / 3600 for k in KERNELS}
    doc["machine"]["loadavg_end"] = os.getloadavg()
    print(f"scalar / lanes wall: {doc['speedup_scalar_over_lanes']:.2f}x; projected --n 1e6: "
          f"scalar {doc['projection_1e6_h']['scalar']:.1f} h, lanes "
          f"{doc['projection_1e6_h']['lanes']:.1f} h")
    RESULTS.mkdir(exist_ok=True)
    (RESULTS / "sweep_kernels.json").write_text(json.dumps(doc, indent=2) + "\n")


if __name__ == "__main__":
    main()
