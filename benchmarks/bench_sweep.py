"""Sweep benchmark: orchestration overhead, peak memory versus n, steps per engagement.

Writes benchmarks/results/sweep.json. Three measurements, each stated with its n:

1. overhead: a jinking sweep into a ParquetStore (temporary directory); overhead is
   the sweep's wall time minus the time spent inside `run_batch` (strategy draws,
   table building, Parquet writes, fsyncs, renames, bookkeeping). Run at full physics
   (t_max = 40 s) with `--n`, and again at the reduced t_max of part 2, where
   engagements are ~50x cheaper so the same per-chunk costs weigh more.
2. memory: peak RSS of a fresh process running the whole sweep, for two values of n
   (`--rss-n`) at a reduced t_max (`--rss-t-max`), so that n = 100 000 fits in
   minutes; memory is per chunk, so t_max does not change what this checks.
3. steps per engagement of each prey's baseline (full physics), from `--k` strategies
   spread over the index space, and the projection for n = 1 000 000 at the measured
   steps/s.

Usage: python benchmarks/bench_sweep.py [--n 4000] [--rss-n 20000 100000] [--k 200]
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numba
import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from stoop.config import baseline_path, load_scenario  # noqa: E402
from stoop.fingerprint import kernel_id  # noqa: E402
from stoop.kernel import run_batch  # noqa: E402
from stoop.machine import cpu_model  # noqa: E402
from stoop.sampling import draw_strategies  # noqa: E402
from stoop.sweep import Sweep  # noqa: E402


def rss_now() -> int:
    """Current resident set size in bytes (Linux /proc; 0 elsewhere)."""
    try:
        return int(Path("/proc/self/statm").read_text().split()[1]) * os.sysconf("SC_PAGE_SIZE")
    except (OSError, ValueError):
        return 0


def timed_sweep(prey: str, n: int, chunk: int, t_max: float | None, threads: int | None) -> dict:
    over = {"n": n, "chunk": chunk}
    if t_max is not None:
        over["integration.t_max"] = t_max
    with tempfile.TemporaryDirectory() as out:
        over["out"] = out
        sc = load_scenario(baseline_path(prey), over)
        tw = time.perf_counter()
        run_batch(sc.model, draw_strategies(sc.ranges, sc.seed, 0, 1), sc.seed)  # load kernel
        warmup_s = time.perf_counter() - tw
        rss0 = rss_peak = rss_now()
        t0 = time.perf_counter()
        sw = Sweep(sc, threads=threads)
        steps = 0
        for rep in sw.run():
            steps += rep.steps
            rss_peak = max(rss_peak, rss_now())
        wall = time.perf_counter() - t0
        rss_peak = max(rss_peak, rss_now())
        assert sw.complete
    return {
        "prey": prey, "n": n, "chunk": chunk, "t_max": sc.model.integration.t_max,
        "wall_s": wall, "kernel_s": sw.kernel_s, "overhead_s": wall - sw.kernel_s,
        "overhead_fraction": (wall - sw.kernel_s) / wall, "steps": steps,
        "mean_steps": steps / n, "engagements_per_s": n / wall, "steps_per_s": steps / wall,
        "warmup_s": warmup_s, "kernel_id": kernel_id(), "rss_after_warmup_bytes": rss0,
        "rss_peak_sampled_bytes": rss_peak,
    }


def child_rss(n: int, t_max: float, chunk: int, threads: int | None) -> dict:
    cmd = [sys.executable, __file__, "--child", "--n", str(n), "--rss-t-max", str(t_max),
           "--chunk", str(chunk)] + (["--threads", str(threads)] if threads else [])
    res = subprocess.run(cmd, capture_output=True, text=True, check=True)
    return json.loads(res.stdout.strip().splitlines()[-1])


def steps_per_engagement(prey: str, k: int, threads: int | None) -> dict:
    sc = load_scenario(baseline_path(prey))
    idx = np.unique(np.linspace(0, sc.n - 1, k).astype(np.int64))
    strat = np.concatenate([draw_strategies(sc.ranges, sc.seed, int(i), int(i) + 1) for i in idx])
    run_batch(sc.model, strat[:1], sc.seed, threads=threads)
    t0 = time.perf_counter()
    res = run_batch(sc.model, strat, sc.seed, threads=threads)
    dt = time.perf_counter() - t0
    s = res["n_steps"].astype(np.float64)
    mean, sem = s.mean(), s.std(ddof=1) / np.sqrt(len(s))
    sps = s.sum() / dt
    return {
        "prey": prey, "k": len(idx), "mean_steps": mean, "sem_steps": sem,
        "steps_per_s": sps, "catch_fraction": float(np.mean(res["outcome"] == 0)),
        "projection_1e6_s": 1e6 * mean / sps,
        "projection_1e6_h": 1e6 * mean / sps / 3600,
    }


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n", type=int, default=4000, help="full-physics overhead run (jinking)")
    ap.add_argument("--chunk", type=int, default=1000)
    ap.add_argument("--rss-n", type=int, nargs=2, default=[20000, 100000])
    ap.add_argument("--rss-t-max", type=float, default=0.5)
    ap.add_argument("--k", type=int, default=200, help="strategies per prey for steps/engagement")
    ap.add_argument("--threads", type=int, default=None)
    ap.add_argument(
        "--parts", default="steps,memory,overhead",
        help="comma list of parts to (re)measure; the others are kept from --out",
    )
    ap.add_argument("--child", action="store_true", help=argparse.SUPPRESS)
    ap.add_argument("--out", type=Path, default=ROOT / "benchmarks/results/sweep.json")
    a = ap.parse_args()
    if a.child:  # one reduced-t_max sweep in a fresh process: report its peak RSS
        r = timed_sweep("jinking", a.n, a.chunk, a.rss_t_max, a.threads)
        r["peak_rss_bytes"] = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss * 1024
        print(json.dumps(r))
        return
    parts = set(a.parts.split(","))
    out: dict = json.loads(a.out.read_text()) if a.out.is_file() else {}
    t0 = time.time()
    machine = {
        "cpu": cpu_model(), "cores": os.cpu_count(), "numba_threads": numba.get_num_threads(),
        "threads_requested": a.threads, "python": platform.python_version(),
        "numba": numba.__version__, "loadavg_start": os.getloadavg(),
        "note": "2 cores shared with other work; load average recorded start and end",
    }
    if "steps" in parts:
        print("steps per engagement (full physics) ...", flush=True)
        out["steps_per_engagement"] = {
            p: dict(steps_per_engagement(p, a.k, a.threads), machine=machine)
            for p in ("straight", "smooth", "jinking")
        }
        print(json.dumps(out["steps_per_engagement"], indent=1), flush=True)
    if "memory" in parts:
        print(f"memory: n = {a.rss_n} at t_max = {a.rss_t_max} ...", flush=True)
        rss = [child_rss(n, a.rss_t_max, a.chunk, a.threads) for n in a.rss_n]
        out["memory"] = {
            "t_max": a.rss_t_max, "runs": rss, "machine": machine,
            "peak_rss_MiB": [r["peak_rss_bytes"] / 2**20 for r in rss],
            "sweep_peak_rss_MiB": [r["rss_peak_sampled_bytes"] / 2**20 for r in rss],
            # Growth of the RSS peak sampled after every kernel call, from after the kernel
            # is loaded: ru_maxrss also holds a JIT compile when the kernel source changed.
            "growth_fraction": rss[1]["rss_peak_sampled_bytes"]
            / rss[0]["rss_peak_sampled_bytes"] - 1,
            "growth_fraction_ru_maxrss": rss[1]["peak_rss_bytes"] / rss[0]["peak_rss_bytes"] - 1,
            "limit_MiB": 1024,
        }
        out.setdefault("overhead", {})["reduced_t_max"] = {
            k: v for k, v in rss[0].items() if k != "peak_rss_bytes"
        }
        print(json.dumps(out["memory"]["sweep_peak_rss_MiB"]), flush=True)
    if "overhead" in parts:
        print(f"overhead: jinking n = {a.n}, full physics ...", flush=True)
        full = timed_sweep("jinking", a.n, a.chunk, None, a.threads)
        out.setdefault("overhead", {})["full_physics"] = dict(full, machine=machine)
        print(json.dumps(full, indent=1), flush=True)
    out["overhead"].update(
        limit_fraction=0.03,
        note="overhead = sweep wall - time inside run_batch; n as stated (the issue's "
        "n = 20 000 at full physics needs ~20 min on this machine)",
    )
    machine["loadavg_end"] = os.getloadavg()
    out["machine"] = machine
    out["last_run_wall_s"] = time.time() - t0
    out.pop("total_wall_s", None)
    ov, mem = out["overhead"], out["memory"]
    out["checks"] = {
        "overhead_full_physics_le_3pct": ov["full_physics"]["overhead_fraction"] <= 0.03,
        "overhead_reduced_t_max_le_3pct": ov["reduced_t_max"]["overhead_fraction"] <= 0.03,
        "peak_rss_le_1GiB": max(r["peak_rss_bytes"] for r in mem["runs"]) <= 2**30,
        "rss_growth_le_10pct": mem["growth_fraction"] <= 0.10,
    }
    a.out.parent.mkdir(parents=True, exist_ok=True)
    a.out.write_text(json.dumps(out, indent=1) + "\n")
    print(json.dumps(out["checks"]), "->", a.out)


if __name__ == "__main__":
    main()
