"""Benchmark `stoop analyze` on one scenario of 1e6 rows: wall time and peak RSS.

Usage: python benchmarks/bench_analyze.py [--rows 1000000] [--repeat 2] [--baseline-rows 10000]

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

from stoop.analysis.synthetic import Surface, synthetic_columns, write_synthetic  # noqa: E402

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


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--rows", type=int, default=1_000_000)
    ap.add_argument("--repeat", type=int, default=2)
    ap.add_argument("--baseline-rows", type=int, default=10_000)
    ap.add_argument("--out", type=Path, default=ROOT / "benchmarks/results/analyze.json")
    a = ap.parse_args()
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
        "machine": {
            "host": platform.node(),
            "cpus": os.cpu_count(),
            "platform": platform.platform(),
            "python": platform.python_version(),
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
