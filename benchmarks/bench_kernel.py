"""Kernel speed: nanoseconds per simulated step (both birds), single thread.

Prints a table and writes benchmarks/results/kernel.json. For each prey motion a fixed
set of strategies (seed 2018, the paper's full ranges) runs through the scalar kernel's
serial driver, the lanes kernel (stoop.kernels.lanes, `--no-lanes` to skip) and the
hand-written C baseline (benchmarks/baseline_c, where a C compiler is present) in
alternating rounds in one job, so that all three see the same load; then the parallel
drivers. ns/step = time / total steps of that kernel, wall clock and CPU time (thread
CPU time for numba, process CPU time for C: on a shared machine it leaves out the waits
for a core). The ratios (scalar / C, scalar / lanes) are medians of the per-round
ratios of CPU time.

The C baseline computes the baseline readings (mode_rule "code", vision_noise
"rate_bounded"). Its agreement with the scalar kernel is reported too: engagements with
the same outcome and step count at t_max = 40 s, and min_distance over a short horizon
(`--short`, default 0.5 s), where rounding has not yet been amplified by the pursuit.
`--ablation` also runs both with mode_rule "paper_text" (the reading the C baseline
computed before Dec 2026): the per-step cost of the physics change in each.
Compile time is measured in a subprocess with an empty numba cache, warm start (import
+ first call from the cache) in a second subprocess.

Usage: python benchmarks/bench_kernel.py [--n 200] [--repeat 3] [--ablation]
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

from stoop.machine import cpu_model, lscpu, vector_width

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


def c_build() -> Path | None:
    """Compile the C baseline (-O3 -march=native); None without a compiler or source."""
    src = HERE / "baseline_c" / "engage.c"
    cc = shutil.which("cc") or shutil.which("gcc")
    if not src.exists() or cc is None:
        return None
    exe = Path(tempfile.gettempdir()) / f"stoop_engage_c_{os.getpid()}"
    subprocess.run([cc, "-O3", "-march=native", "-o", str(exe), str(src), "-lm"], check=True)
    return exe


def strategy_file(strategies: np.ndarray) -> str:
    """The strategies as the C baseline reads them (plain floats, full precision)."""
    with tempfile.NamedTemporaryFile("w", suffix=".txt", delete=False) as f:
        for r in strategies:
            f.write(f"{int(r['index'])} {float(r['N'])!r} {float(r['altitude'])!r} "
                    f"{float(r['distance'])!r} {float(r['azimuth'])!r}\n")
        return f.name


def c_run(exe: Path, path: str, motion: str, seed: int, rule: str = "code",
          t_max: float = 40.0, repeat: int = 1) -> dict:
    """One run of the C baseline: its JSON (ns_per_step, cpu_ns_per_step, engagements)."""
    out = subprocess.run([str(exe), motion, str(seed), path, str(repeat), rule, repr(t_max)],
                         capture_output=True, text=True, check=True)
    return json.loads(out.stdout)


def agreement(res: np.ndarray, c: dict) -> dict:
    """How closely the C baseline reproduces the scalar kernel's rows, engagement by
    engagement: same outcome, same step count, and min_distance's relative difference."""
    e = c["engagements"]
    assert list(e["index"]) == [int(i) for i in res["index"]], "C and scalar rows differ"
    oc, ns = np.array(e["outcome"]), np.array(e["n_steps"])
    md = np.array([np.nan if x is None else x for x in e["min_distance"]])
    same_o, same_n = oc == res["outcome"], ns == res["n_steps"]
    rel = np.abs(md - res["min_distance"]) / res["min_distance"]
    return {
        "engagements": len(oc),
        "same_outcome": float(same_o.mean()),
        "same_n_steps": float(same_n.mean()),
        "same_outcome_and_steps": float((same_o & same_n).mean()),
        "min_distance_rel_diff_median": float(np.nanmedian(rel)),
        "min_distance_rel_diff_max": float(np.nanmax(rel)),
        "min_distance_within_1e-12": float(np.mean(rel <= 1e-12)),
        "min_distance_within_1e-9": float(np.mean(rel <= 1e-9)),
        "outcomes_scalar": np.bincount(res["outcome"], minlength=4).tolist(),
        "outcomes_c": list(c["outcomes"]),
    }


def _serial(run, *args) -> tuple[np.ndarray, float, float]:
    """(rows, wall s, thread CPU s) of one serial batch."""
    t0, c0 = time.perf_counter(), time.thread_time()
    res = run(*args, parallel=False)
    return res, time.perf_counter() - t0, time.thread_time() - c0


def _med(x) -> float:
    return float(np.median(x))


def bench_motion(motion: str, strategies: np.ndarray, seed: int, args, exe) -> dict:
    """One prey motion: alternating rounds of scalar, lanes and C, then the drivers' checks."""
    import numba

    from stoop.kernel import run_batch
    from stoop.kernels import lanes
    from stoop.model import Flight, Integration, Model, PreyMotion

    rules = ("code", "paper_text") if args.ablation else ("code",)
    models = {r: Model(prey_motion=PreyMotion(motion=motion), flight=Flight(mode_rule=r))
              for r in rules}
    model = models["code"]
    with_lanes = not args.no_lanes
    path = strategy_file(strategies) if exe else None
    for m in models.values():
        run_batch(m, strategies[:2], seed, parallel=False)  # warm
    if with_lanes:
        lanes.run_batch(model, strategies[:2], seed, parallel=False)
    t = {k: {"wall": [], "cpu": []} for k in ["scalar", "lanes", "c"] +
         [f"{k}_{r}" for k in ("scalar", "c") for r in rules if r != "code"]}
    res = res_l = c = None
    steps = {}
    for _ in range(args.repeat):  # alternating rounds: the same load for every kernel
        for rule in rules:
            tag = "" if rule == "code" else f"_{rule}"
            res_r, w, cpu = _serial(run_batch, models[rule], strategies, seed)
            steps["scalar" + tag] = int(res_r["n_steps"].sum())
            t["scalar" + tag]["wall"].append(w)
            t["scalar" + tag]["cpu"].append(cpu)
            if rule == "code":
                res = res_r
                if with_lanes:
                    res_l, w, cpu = _serial(lanes.run_batch, model, strategies, seed)
                    steps["lanes"] = int(res_l["n_steps"].sum())
                    t["lanes"]["wall"].append(w)
                    t["lanes"]["cpu"].append(cpu)
            if exe:
                c_r = c_run(exe, path, motion, seed, rule)
                steps["c" + tag] = int(c_r["steps"])
                t["c" + tag]["wall"].append(1e-9 * c_r["ns_per_step"] * c_r["steps"])
                t["c" + tag]["cpu"].append(1e-9 * c_r["cpu_ns_per_step"] * c_r["steps"])
                if rule == "code":
                    c = c_r
    ns = {k: {m: [1e9 * x / steps[k] for x in v[m]] for m in v} for k, v in t.items() if v["wall"]}
    threads = numba.config.NUMBA_NUM_THREADS
    parallel = []
    for _ in range(args.repeat):
        t0 = time.perf_counter()
        res_p = run_batch(model, strategies, seed, threads=threads)
        parallel.append(time.perf_counter() - t0)
    assert res_p.tobytes() == res.tobytes(), "parallel and serial results differ"
    row = {
        "strategies": len(strategies),
        "steps": steps["scalar"],
        "mean_steps_per_engagement": steps["scalar"] / len(strategies),
        "ns_per_step": _med(ns["scalar"]["wall"]),
        "ns_per_step_runs": ns["scalar"]["wall"],
        "cpu_ns_per_step": _med(ns["scalar"]["cpu"]),
        "cpu_ns_per_step_runs": ns["scalar"]["cpu"],
        "parallel_threads": threads,
        "parallel_ns_per_step": 1e9 * _med(parallel) / steps["scalar"],
        "parallel_speedup": _med(t["scalar"]["wall"]) / _med(parallel),
        "catch_rate": float(np.mean(res["outcome"] == 0)),
    }
    if with_lanes:
        lane_par = []
        for _ in range(args.repeat):
            t0 = time.perf_counter()
            res_lp = lanes.run_batch(model, strategies, seed, threads=threads)
            lane_par.append(time.perf_counter() - t0)
        assert res_lp.tobytes() == res_l.tobytes(), "lanes: parallel and serial differ"
        row["lanes_ns_per_step"] = _med(ns["lanes"]["wall"])
        row["lanes_ns_per_step_runs"] = ns["lanes"]["wall"]
        row["lanes_cpu_ns_per_step"] = _med(ns["lanes"]["cpu"])
        row["lanes_parallel_ns_per_step"] = 1e9 * _med(lane_par) / steps["lanes"]
        row["scalar_over_lanes"] = _med(np.divide(ns["scalar"]["cpu"], ns["lanes"]["cpu"]))
        row["lanes_steps"] = steps["lanes"]
        row["lanes_catch_rate"] = float(np.mean(res_l["outcome"] == 0))
    if exe:
        row["c_baseline_ns_per_step"] = _med(ns["c"]["wall"])
        row["c_baseline_cpu_ns_per_step"] = _med(ns["c"]["cpu"])
        row["c_baseline_cpu_ns_per_step_runs"] = ns["c"]["cpu"]
        row["c_baseline_steps"] = steps["c"]
        row["ratio_numba_over_c"] = _med(np.divide(ns["scalar"]["cpu"], ns["c"]["cpu"]))
        row["ratio_numba_over_c_runs"] = list(np.divide(ns["scalar"]["cpu"], ns["c"]["cpu"]))
        row["ratio_numba_over_c_wall"] = _med(np.divide(ns["scalar"]["wall"], ns["c"]["wall"]))
        row["c_agreement_40s"] = agreement(res, c)
        short = Model(prey_motion=PreyMotion(motion=motion),
                      integration=Integration(t_max=args.short))
        res_s = run_batch(short, strategies, seed, parallel=False)
        row["c_agreement_short"] = dict(
            t_max=args.short, **agreement(res_s, c_run(exe, path, motion, seed, "code",
                                                       args.short)))
        if args.ablation:
            ab = {"scalar_cpu_ns_per_step": _med(ns["scalar_paper_text"]["cpu"]),
                  "c_cpu_ns_per_step": _med(ns["c_paper_text"]["cpu"])}
            ab["ratio_numba_over_c"] = _med(np.divide(ns["scalar_paper_text"]["cpu"],
                                                      ns["c_paper_text"]["cpu"]))
            # the physics change as each implementation sees it: code / paper_text per step
            ab["scalar_code_over_paper_text"] = _med(np.divide(ns["scalar"]["cpu"],
                                                               ns["scalar_paper_text"]["cpu"]))
            ab["c_code_over_paper_text"] = _med(np.divide(ns["c"]["cpu"],
                                                          ns["c_paper_text"]["cpu"]))
            row["paper_text"] = ab
        os.unlink(path)
    return row


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n", type=int, default=200, help="strategies per prey (default 200)")
    ap.add_argument("--repeat", type=int, default=3, help="alternating rounds; medians kept")
    ap.add_argument("--skip-compile", action="store_true", help="skip the cold-compile probe")
    ap.add_argument("--no-lanes", action="store_true", help="skip the lanes kernel")
    ap.add_argument("--ablation", action="store_true",
                    help='also time both scalar and C with mode_rule "paper_text"')
    ap.add_argument("--short", type=float, default=0.5,
                    help="t_max (s) of the min_distance agreement check (default 0.5)")
    ap.add_argument("--motions", default="straight,smooth,jinking",
                    help="comma-separated prey motions (default all three)")
    args = ap.parse_args()

    load_start = os.getloadavg()
    compile_s = warm_s = None
    if not args.skip_compile:
        with tempfile.TemporaryDirectory() as d:
            compile_s = _subprocess_time(d)  # empty cache: compile everything
            warm_s = _subprocess_time(d)  # same cache: load only

    import stoop
    from stoop.kernels import lanes
    from stoop.sampling import Ranges, draw_strategies

    seed = 2018
    strategies = draw_strategies(Ranges(), seed, 0, args.n)
    exe = c_build()
    rows = {m: bench_motion(m, strategies, seed, args, exe) for m in args.motions.split(",")}
    if exe:
        exe.unlink()

    info = lscpu()
    doc = {
        "benchmark": "kernel",
        "date": time.strftime("%Y-%m-%dT%H:%M:%S%z"),
        "stoop": stoop.__version__,
        "machine": dict(machine(), lscpu_model=info.get("Model name", cpu_model()),
                        vector_bits=vector_width()),
        "threads_single": 1,
        "compile_s": compile_s,
        "warm_start_s": warm_s,
        "ns_per_step": {m: r["ns_per_step"] for m, r in rows.items()},
        "ratio_numba_over_c": {m: r["ratio_numba_over_c"] for m, r in rows.items()
                               if "ratio_numba_over_c" in r},
        "lanes_ns_per_step": {m: r["lanes_ns_per_step"] for m, r in rows.items()
                              if "lanes_ns_per_step" in r},
        "lanes_width": lanes.W,
        "load_average_start": load_start,
        "load_average_end": os.getloadavg(),
        "affinity": sorted(os.sched_getaffinity(0)),
        "per_prey": rows,
        "targets": {"jinking_ns_per_step_max": 250, "warm_start_s_max": 2.0,
                    "ratio_numba_over_c_max": 1.35},
    }
    RESULTS.mkdir(parents=True, exist_ok=True)
    (RESULTS / "kernel.json").write_text(json.dumps(doc, indent=2) + "\n")

    m = doc["machine"]
    print(f"machine: {m['lscpu_model']}, {os.cpu_count()} cpus, {m['vector_bits']}-bit vectors, "
          f"numba {m['numba']}; load {load_start[0]:.1f} -> {doc['load_average_end'][0]:.1f}")
    if compile_s is not None:
        print(f"compile (cold cache) {compile_s:.1f} s, warm start {warm_s:.2f} s")
    print("ns/step: wall (CPU); ratios: medians of per-round CPU-time ratios")
    hdr = f"{'prey':<9}{'scalar':>15}{'C':>15}{'scalar/C':>10}{'lanes':>15}{'sc/lanes':>10}"
    print(hdr + f"{'par':>8}{'steps/eng':>11}")
    for mo, r in rows.items():
        def cell(w, c):
            return f"{w:.0f} ({c:.0f})" if w is not None else "—"
        print(f"{mo:<9}{cell(r['ns_per_step'], r['cpu_ns_per_step']):>15}"
              f"{cell(r.get('c_baseline_ns_per_step'), r.get('c_baseline_cpu_ns_per_step')):>15}"
              f"{r.get('ratio_numba_over_c', float('nan')):>10.2f}"
              f"{cell(r.get('lanes_ns_per_step'), r.get('lanes_cpu_ns_per_step')):>15}"
              f"{r.get('scalar_over_lanes', float('nan')):>10.2f}"
              f"{r['parallel_speedup']:>8.2f}{r['mean_steps_per_engagement']:>11.0f}")
    for mo, r in rows.items():
        if "c_agreement_40s" in r:
            a, s_ = r["c_agreement_40s"], r["c_agreement_short"]
            print(f"{mo:<9}C vs scalar: same outcome+steps {a['same_outcome_and_steps']:.1%} "
                  f"(outcome {a['same_outcome']:.1%}); over {s_['t_max']} s min_distance "
                  f"within 1e-12 rel. {s_['min_distance_within_1e-12']:.1%}, "
                  f"max {s_['min_distance_rel_diff_max']:.1e}")
        if "paper_text" in r:
            p = r["paper_text"]
            print(f"{mo:<9}paper_text: scalar/C {p['ratio_numba_over_c']:.2f}; code/paper_text "
                  f"per step: scalar {p['scalar_code_over_paper_text']:.3f}, "
                  f"C {p['c_code_over_paper_text']:.3f}")
    print(f"wrote {RESULTS / 'kernel.json'}")


if __name__ == "__main__":
    main()
