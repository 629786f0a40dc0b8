"""Benchmark `stoop analyze`: speed at 1e6 rows, regret and region on three surfaces.

Usage: python benchmarks/bench_analyze.py [--rows 1000000] [--repeat 2] [--baseline-rows 10000]
       [--surface-rows 200000] [--seeds 1,2] [--no-mgcv]

Surfaces (issue 21; truth known): CLIFF_INTERIOR (a cliff just above N = 1, gentle interior
optima in altitude and distance), RIDGE (flat in altitude), and the broad `Surface`. For
each: the regret of the fitted optimum (true P at the true maximum minus true P there),
the near-optimal region and whether it holds the truth, with UBRE and REML λ; and, where
`Rscript` with mgcv is installed, mgcv's bam te(log N, altitude, distance, k = 8) fREML
(discrete) on the same rows (benchmarks/mgcv_optimum.R).

Writes benchmarks/results/analyze.json. Each timed run is a fresh subprocess
(`stoop analyze DIR`, table output), so the time covers interpreter start, imports,
reading Parquet, binning, the λ search, optima, Fig 5/6 and printing; peak RSS is that
child's ru_maxrss. The baseline is pygam's own LogisticGAM on *unbinned* rows (te, 8
splines, one fixed λ, no search) on a subsample, timed in the same run; the regret of the
fitted optimum is scored against the known synthetic surface.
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

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from stoop.analysis.synthetic import (  # noqa: E402
    CLIFF_INTERIOR,
    DEFAULT_RANGES,
    RIDGE,
    Surface,
    synthetic_columns,
    write_synthetic,
)
from stoop.machine import cpu_model  # noqa: E402

SURFACES = {"CLIFF_INTERIOR": CLIFF_INTERIOR, "RIDGE": RIDGE, "Surface (broad)": Surface()}

LOAD0 = os.getloadavg()[0]
CLI = [sys.executable, "-c", "from stoop.cli import main; main()", "analyze"]


def timed_child(args: list[str]) -> tuple[float, float, str]:
    """Run one CLI child; return wall s, its peak RSS in MiB and stdout."""
    env = dict(os.environ, PYTHONPATH=str(ROOT))
    t0 = time.perf_counter()
    # A fresh process per run: ru_maxrss of RUSAGE_CHILDREN is the max over children,
    # so run each through a tiny wrapper that reports its own child's peak.
    wrapper = (
        "import resource,subprocess,sys;"
        "p=subprocess.run(sys.argv[1:],capture_output=True,text=True);"
        "sys.stdout.write(p.stdout);sys.stderr.write(p.stderr);"
        "print('@@RSS', resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss, file=sys.stderr);"
        "sys.exit(p.returncode)"
    )
    p = subprocess.run(
        [sys.executable, "-c", wrapper, *CLI, *args], capture_output=True, text=True, env=env
    )
    wall = time.perf_counter() - t0
    if p.returncode != 0:
        raise SystemExit(f"stoop analyze failed ({p.returncode}):\n{p.stderr}")
    rss_kib = int(p.stderr.rsplit("@@RSS", 1)[1].split()[0])
    return wall, rss_kib / 1024.0, p.stdout


def pygam_baseline(n: int, seed: int) -> float:
    """Seconds for one unbinned pygam LogisticGAM fit (te, 8 splines, fixed λ)."""
    from pygam import LogisticGAM, te

    cols = synthetic_columns(n, seed)
    X = np.column_stack([cols["N"], cols["altitude"], cols["distance"]])
    t0 = time.perf_counter()
    LogisticGAM(te(0, 1, 2, n_splines=8, lam=1.0), fit_intercept=False).fit(X, cols["catch"])
    return time.perf_counter() - t0


def stoop_surface(surface, cols: dict, smoothing: str) -> dict:
    """Fit the rows as `stoop analyze` does (in memory); optimum, regret, region."""
    from stoop.analysis.dataset import AXES, ScenarioData
    from stoop.analysis.gam import single_threaded_blas
    from stoop.analysis.optima import Settings, analyze_scenario

    X = np.column_stack([cols["N"], cols["altitude"], cols["distance"]])
    data = ScenarioData({"scenario": "bench"}, X, cols["catch"], cols["falcon_speed_at_min"],
                        [DEFAULT_RANGES[a] for a in AXES], "config")
    t0 = time.perf_counter()
    with single_threaded_blas():
        r = analyze_scenario(data, Settings(smoothing=smoothing))
    wall = time.perf_counter() - t0
    o, reg = r.optimum, r.optimum.region
    g = np.meshgrid(r.grid["N"], r.grid["altitude"], r.grid["distance"], indexing="ij")
    truth = surface.probability(*g)
    bounds = reg.as_dict()
    return {
        "optimum": {"N": o.N, "altitude": o.altitude, "distance": o.distance, "p": o.p,
                    "p_lo": o.p_lo, "p_hi": o.p_hi},
        "regret": float(surface.p_max - surface.probability(o.N, o.altitude, o.distance)),
        "region": {a: bounds[a] for a in AXES} | {
            "connected": reg.connected, "fraction_of_box": reg.fraction,
            "ridge_axes": reg.ridge_axes,
            "holds_truth": bool(all(lo <= v <= hi for (lo, hi), v in zip(
                (bounds[a] for a in AXES), surface.optimum, strict=True))),
            "min_true_p_inside": float(truth[reg.mask].min()),
        },
        "lam": r.fit["lam"], "edf": r.fit["edf"], "resolved": r.resolution["resolved"],
        "wall_s": wall,
    }


def mgcv_surface(surface, cols: dict) -> dict | None:
    """mgcv's optimum of the same rows (None without Rscript/mgcv)."""
    if subprocess.run(["Rscript", "-e", "library(mgcv)"], capture_output=True).returncode:
        return None
    with tempfile.TemporaryDirectory() as tmp:
        csv = Path(tmp) / "rows.csv"
        np.savetxt(csv, np.column_stack([cols["N"], cols["altitude"], cols["distance"],
                                         cols["catch"]]), delimiter=",",
                   header="N,altitude,distance,catch", comments="",
                   fmt=["%.6f", "%.4f", "%.4f", "%d"])
        out = Path(tmp) / "opt.json"
        t0 = time.perf_counter()
        p = subprocess.run(["Rscript", str(ROOT / "benchmarks/mgcv_optimum.R"), str(csv),
                            str(out)], capture_output=True, text=True)
        wall = time.perf_counter() - t0
        if p.returncode:
            return {"error": p.stderr[-500:]}
        o = json.loads(out.read_text())
    o["regret"] = float(surface.p_max - surface.probability(o["N"], o["altitude"],
                                                            o["distance"]))
    o["wall_s"] = wall
    return o


def surfaces(rows: int, seeds: list[int], with_mgcv: bool) -> dict:
    out: dict = {}
    for name, surface in SURFACES.items():
        runs = []
        for seed in seeds:
            cols = synthetic_columns(rows, seed, surface)
            run = {"seed": seed, "ubre": stoop_surface(surface, cols, "ubre"),
                   "reml": stoop_surface(surface, cols, "reml")}
            if with_mgcv:
                run["mgcv"] = mgcv_surface(surface, cols)
            runs.append(run)
            line = " ".join(f"{k} {run[k]['regret']:.4f}" for k in ("ubre", "reml", "mgcv")
                            if run.get(k) and "regret" in run[k])
            reg = run["ubre"]["region"]
            print(f"{name:>16} seed {seed}: regret {line}; region "
                  + ", ".join(f"{a} [{reg[a][0]:.4g}, {reg[a][1]:.4g}]"
                              for a in ("N", "altitude", "distance"))
                  + f" holds truth {reg['holds_truth']}", flush=True)
        out[name] = {"truth": {"optimum": list(surface.optimum), "p_max": surface.p_max},
                     "surface": repr(surface), "runs": runs}
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--rows", type=int, default=1_000_000)
    ap.add_argument("--repeat", type=int, default=2)
    ap.add_argument("--baseline-rows", type=int, default=10_000)
    ap.add_argument("--surface-rows", type=int, default=200_000)
    ap.add_argument("--seeds", default="1,2")
    ap.add_argument("--no-mgcv", action="store_true")
    ap.add_argument("--out", type=Path, default=ROOT / "benchmarks/results/analyze.json")
    a = ap.parse_args()
    shapes = surfaces(a.surface_rows, [int(v) for v in a.seeds.split(",")], not a.no_mgcv)
    surface = Surface()
    with tempfile.TemporaryDirectory() as tmp:
        write_synthetic(tmp, a.rows, seed=20, surface=surface)
        runs = [timed_child([tmp]) for _ in range(a.repeat)]
        _, _, out = timed_child([tmp, "--json"])
    opt = json.loads(out)["scenarios"][0]["optimum"]
    regret = surface.p_max - float(surface.probability(opt["N"], opt["altitude"], opt["distance"]))
    base = pygam_baseline(a.baseline_rows, seed=21)
    walls, rss = [r[0] for r in runs], [r[1] for r in runs]
    result = {
        "benchmark": "stoop analyze, one scenario, dataset read to printed table",
        "rows": a.rows,
        "settings": {"bins": 40, "n_splines": 8},
        "wall_s": {"runs": walls, "median": statistics.median(walls)},
        "peak_rss_mib": {"runs": rss, "max": max(rss)},
        "target": {"wall_s": 60, "peak_rss_gib": 4},
        "optimum": opt,
        "truth": {
            "N": surface.N0,
            "altitude": surface.h0,
            "distance": surface.d0,
            "p": surface.p_max,
        },
        "regret_p": regret,
        "baseline": {
            "what": f"pygam LogisticGAM te(8) on {a.baseline_rows} unbinned rows, one fixed λ",
            "wall_s": base,
            "ratio_ours_1e6_full_search_over_pygam_subsample_one_fit": statistics.median(walls)
            / base,
        },
        "surfaces": {"rows": a.surface_rows, "results": shapes},
        "machine": {
            "model": cpu_model(),
            "host": platform.node(),
            "cpus": os.cpu_count(),
            "platform": platform.platform(),
            "python": platform.python_version(),
            "loadavg_1m_at_start": LOAD0,
            "loadavg_1m_at_end": os.getloadavg()[0],
        },
        "date": time.strftime("%Y-%m-%dT%H:%M:%S%z"),
    }
    a.out.parent.mkdir(parents=True, exist_ok=True)
    a.out.write_text(json.dumps(result, indent=2) + "\n")
    print(f"{'rows':>24} {a.rows:,}")
    print(f"{'wall (s), median':>24} {statistics.median(walls):.1f}   runs {walls}")
    print(f"{'peak RSS (MiB)':>24} {max(rss):.0f}")
    print(f"{'regret in P(catch)':>24} {regret:.4f}")
    print(f"{'pygam 1 fit, rows':>24} {base:.1f} s on {a.baseline_rows:,} rows")
    print(f"wrote {a.out}")


if __name__ == "__main__":
    main()
