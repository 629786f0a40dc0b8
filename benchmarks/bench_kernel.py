"""Kernel speed: nanoseconds per simulated step (both birds), single thread.

Prints a table and writes benchmarks/results/kernel.json. For each prey motion a fixed
set of 200 strategies (seed 2018, the paper's full ranges) runs through the serial
and the parallel driver; ns/step = wall time / total steps. Compile time is measured
in a subprocess with an empty numba cache, warm start (import + first call from the
cache) in a second subprocess. Where a C compiler is present, the hand-written C
baseline (benchmarks/baseline_c) runs the same strategies in the same job, and the
ratio numba / C is reported. For every prey motion the lanes kernel (issue #13,
stoop.kernels.lanes) runs too, alternating with the scalar kernel's serial runs in
the same process (`--no-lanes` to skip): lanes ns per engagement-step and scalar / lanes.

Usage: python benchmarks/bench_kernel.py [--n 200] [--repeat 3]
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
RESULTS = HERE / "results"

_PROBE = """
import time; t0 = time.perf_counter()
import stoop
from stoop.kernel import run_batch
from stoop.model import Model
from stoop.sampling import Ranges, draw_strategies
s = draw_strategies(Ranges(), 1, 0, 2)
run_batch(Model(), s, 1, parallel=False)
run_batch(Model(), s, 1, threads=1)
print(time.perf_counter() - t0)
"""


def _subprocess_time(cache_dir: str) -> float:
    env = dict(os.environ, NUMBA_CACHE_DIR=cache_dir)
    env.pop("STOOP_NUMBA_BASE", None)
    out = subprocess.run(
        [sys.executable, "-c", _PROBE], env=env, capture_output=True, text=True, check=True
    )
    return float(out.stdout.strip().splitlines()[-1])


def cpu_model() -> str:
    """The CPU's model name (Linux /proc/cpuinfo), else platform.processor() or "unknown"."""
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or "unknown"


def machine() -> dict:
    import numba

    return {
        "python": platform.python_version(),
        "numba": numba.__version__,
        "numpy": np.__version__,
        "platform": platform.platform(),
        "processor": platform.processor(),
        "cpu_count": os.cpu_count(),
        "cpu": cpu_model(),
    }


def c_baseline(strategies: np.ndarray, motion: str, seed: int) -> dict | None:
    """Run the C baseline if it is there and a compiler is; None otherwise."""
    src = HERE / "baseline_c" / "engage.c"
    cc = shutil.which("cc") or shutil.which("gcc")
    if not src.exists() or cc is None:
        return None
    exe = Path(tempfile.gettempdir()) / "stoop_engage_c"
    subprocess.run([cc, "-O3", "-march=native", "-o", str(exe), str(src), "-lm"], check=True)
    with tempfile.NamedTemporaryFile("w", suffix=".txt", delete=False) as f:
        for r in strategies:
            f.write(f"{int(r['index'])} {float(r['N'])!r} {float(r['altitude'])!r} "
                    f"{float(r['distance'])!r} {float(r['azimuth'])!r}\n")
        path = f.name
    out = subprocess.run([str(exe), motion, str(seed), path], capture_output=True, text=True,
                         check=True)
    os.unlink(path)
    return json.loads(out.stdout)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n", type=int, default=200, help="strategies per prey (default 200)")
    ap.add_argument("--repeat", type=int, default=3, help="timed repeats; the median is kept")
    ap.add_argument("--skip-compile", action="store_true", help="skip the cold-compile probe")
    ap.add_argument("--no-lanes", action="store_true", help="skip the lanes kernel")
    args = ap.parse_args()

    compile_s = warm_s = None
    if not args.skip_compile:
        with tempfile.TemporaryDirectory() as d:
            compile_s = _subprocess_time(d)  # empty cache: compile everything
            warm_s = _subprocess_time(d)  # same cache: load only

    import numba

    import stoop
    from stoop.kernel import run_batch
    from stoop.kernels import lanes
    from stoop.model import Model, PreyMotion
    from stoop.sampling import Ranges, draw_strategies

    seed = 2018
    strategies = draw_strategies(Ranges(), seed, 0, args.n)
    rows = {}
    for motion in ("straight", "smooth", "jinking"):
        model = Model(prey_motion=PreyMotion(motion=motion))
        run_batch(model, strategies[:2], seed, parallel=False)  # warm
        with_lanes = not args.no_lanes
        if with_lanes:
            lanes.run_batch(model, strategies[:2], seed, parallel=False)
        serial, parallel, lane_serial = [], [], []
        for _ in range(args.repeat):  # alternating: the same load for both kernels
            t0 = time.perf_counter()
            res = run_batch(model, strategies, seed, parallel=False)
            serial.append(time.perf_counter() - t0)
            if with_lanes:
                t0 = time.perf_counter()
                res_l = lanes.run_batch(model, strategies, seed, parallel=False)
                lane_serial.append(time.perf_counter() - t0)
        steps = int(res["n_steps"].sum())
        threads = numba.config.NUMBA_NUM_THREADS
        for _ in range(args.repeat):
            t0 = time.perf_counter()
            res_p = run_batch(model, strategies, seed, threads=threads)
            parallel.append(time.perf_counter() - t0)
        assert res_p.tobytes() == res.tobytes(), "parallel and serial results differ"
        row = {
            "strategies": args.n,
            "steps": steps,
            "mean_steps_per_engagement": steps / args.n,
            "ns_per_step": 1e9 * float(np.median(serial)) / steps,
            "ns_per_step_runs": [1e9 * s / steps for s in serial],
            "parallel_threads": threads,
            "parallel_ns_per_step": 1e9 * float(np.median(parallel)) / steps,
            "parallel_speedup": float(np.median(serial) / np.median(parallel)),
            "catch_rate": float(np.mean(res["outcome"] == 0)),
        }
        if with_lanes:
            steps_l = int(res_l["n_steps"].sum())
            lane_par = []
            for _ in range(args.repeat):
                t0 = time.perf_counter()
                res_lp = lanes.run_batch(model, strategies, seed, threads=threads)
                lane_par.append(time.perf_counter() - t0)
            assert res_lp.tobytes() == res_l.tobytes(), "lanes: parallel and serial differ"
            row["lanes_ns_per_step"] = 1e9 * float(np.median(lane_serial)) / steps_l
            row["lanes_ns_per_step_runs"] = [1e9 * x / steps_l for x in lane_serial]
            row["lanes_parallel_ns_per_step"] = 1e9 * float(np.median(lane_par)) / steps_l
            row["scalar_over_lanes"] = row["ns_per_step"] / row["lanes_ns_per_step"]
            row["lanes_steps"] = steps_l
            row["lanes_catch_rate"] = float(np.mean(res_l["outcome"] == 0))
        c = c_baseline(strategies, motion, seed)
        if c is not None:
            row["c_baseline_ns_per_step"] = c["ns_per_step"]
            row["ratio_numba_over_c"] = row["ns_per_step"] / c["ns_per_step"]
            row["c_baseline_steps"] = c["steps"]
        rows[motion] = row

    doc = {
        "benchmark": "kernel",
        "date": time.strftime("%Y-%m-%dT%H:%M:%S%z"),
        "stoop": stoop.__version__,
        "machine": machine(),
        "threads_single": 1,
        "compile_s": compile_s,
        "warm_start_s": warm_s,
        "ns_per_step": {m: r["ns_per_step"] for m, r in rows.items()},
        "lanes_ns_per_step": {m: r["lanes_ns_per_step"] for m, r in rows.items()
                              if "lanes_ns_per_step" in r},
        "lanes_width": lanes.W,
        "load_average_end": os.getloadavg(),
        "affinity": sorted(os.sched_getaffinity(0)),
        "per_prey": rows,
        "targets": {"jinking_ns_per_step_max": 250, "warm_start_s_max": 2.0},
    }
    RESULTS.mkdir(parents=True, exist_ok=True)
    (RESULTS / "kernel.json").write_text(json.dumps(doc, indent=2) + "\n")

    print(f"machine: {doc['machine'].get('cpu', '?')}, {os.cpu_count()} cpus, "
          f"numba {doc['machine']['numba']}")
    if compile_s is not None:
        print(f"compile (cold cache) {compile_s:.1f} s, warm start {warm_s:.2f} s")
    hdr = f"{'prey':<9}{'ns/step':>9}{'runs':>24}{'steps/eng':>11}{'par ns/step':>12}"
    hdr += f"{'speedup':>9}{'C ns/step':>11}{'numba/C':>9}"
    print(hdr)
    for m, r in rows.items():
        runs = ",".join(f"{x:.0f}" for x in r["ns_per_step_runs"])
        c_ns = r.get("c_baseline_ns_per_step")
        ratio = r.get("ratio_numba_over_c")
        c_s = f"{c_ns:.1f}" if c_ns else "—"
        ratio_s = f"{ratio:.2f}" if ratio else "—"
        print(f"{m:<9}{r['ns_per_step']:>9.1f}{runs:>24}{r['mean_steps_per_engagement']:>11.0f}"
              f"{r['parallel_ns_per_step']:>12.1f}{r['parallel_speedup']:>9.2f}"
              f"{c_s:>11}{ratio_s:>9}")
    for m, r in rows.items():
        if "lanes_ns_per_step" in r:
            runs = ",".join(f"{x:.0f}" for x in r["lanes_ns_per_step_runs"])
            print(f"{m:<9}lanes {r['lanes_ns_per_step']:.1f} ns/step ({runs}), parallel "
                  f"{r['lanes_parallel_ns_per_step']:.1f}; scalar / lanes "
                  f"{r['scalar_over_lanes']:.2f}")
    print(f"wrote {RESULTS / 'kernel.json'}")


if __name__ == "__main__":
    main()
