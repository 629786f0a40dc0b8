"""Validate the range-adaptive step against the fixed 1e-4 s step (issue: time step).

For one prey: the same n strategies and seeds (engagement index i), once with the fixed
step (an existing results directory of the baseline config, e.g. a `stoop reproduce` or
readings-study sweep) and once with `integration.dt_far` / `switch_distance` (run here
through `Sweep`, resumable). Reports, as paired differences with 95 % intervals:

* the catch rate (McNemar), and the fraction of identical outcomes;
* the fitted optimum (N*, altitude*, distance*, max P) and the Fig 5 curve (max P per
  intercept-speed band), by a paired bootstrap over engagements (both fits refitted on the
  same resampled indices);
* steps per engagement and compute time of both.

Passes when every difference's interval contains 0 and |Δ catch rate| < 1 point.

    python scripts/adaptive_validation.py --prey jinking --fixed DIR --fixed-name NAME \
        [--n 20000] [--dt-far 1e-3] [--switch-distance 100] [--boot 40] [--out DIR]
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

import numpy as np

from stoop.analysis.dataset import data_from_results
from stoop.analysis.gam import single_threaded_blas
from stoop.analysis.optima import Settings, analyze_scenario
from stoop.codes import CATCH
from stoop.config import load_scenario
from stoop.reproduce import machine
from stoop.stats import paired_difference, wilson
from stoop.store import prefix_rows
from stoop.sweep import Sweep

ROOT = Path(__file__).resolve().parent.parent
PHYSICS = ("prey", "guidance", "flight", "termination", "start", "model", "atmosphere",
           "species", "sampling")


def fit(rows: np.ndarray, sel: np.ndarray, ranges, settings: Settings) -> dict:
    """The GAM optimum and the Fig 5 curve (max over N per speed band) of rows[sel]."""
    with single_threaded_blas():
        r = analyze_scenario(data_from_results(rows[sel], ranges, {"scenario": "validation"}),
                             settings)
    o = r.optimum
    curve = {}
    if r.fig5 is not None:
        pm = np.asarray(r.fig5["p_max"], float)
        for v, col in zip(r.fig5["speed"], pm.T, strict=True):
            if np.isfinite(col).any():
                curve[round(float(v), 6)] = float(np.nanmax(col))
    return {"N": o.N, "altitude": o.altitude, "distance": o.distance, "p": o.p,
            "curve": curve}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--prey", required=True, choices=["straight", "smooth", "jinking"])
    ap.add_argument("--fixed", type=Path, required=True, help="results root of the fixed run")
    ap.add_argument("--fixed-name", required=True, help="its scenario name")
    ap.add_argument("--n", type=int, default=20000)
    ap.add_argument("--dt-far", type=float, default=1e-3)
    ap.add_argument("--switch-distance", type=float, default=100.0)
    ap.add_argument("--boot", type=int, default=40, help="paired bootstrap resamples")
    ap.add_argument("--out", type=Path, default=Path("results-adaptive"))
    ap.add_argument("--threads", type=int, default=None)
    ap.add_argument("--json", type=Path, default=None)
    a = ap.parse_args()
    t0 = time.perf_counter()

    fixed_root = a.fixed / f"scenario={a.fixed_name}"
    fixed, fixed_ident, fixed_wall = prefix_rows(fixed_root, a.n)
    fixed_cfg = fixed_ident["config"]
    name = f"adaptive-{a.prey}-{a.dt_far:g}-{a.switch_distance:g}"
    sc = load_scenario(ROOT / "configs" / f"baseline-{a.prey}.toml", {
        "name": name, "n": a.n, "chunk": min(1000, a.n), "out": str(a.out), "seed":
        fixed_cfg["run"]["seed"], "integration.dt_far": a.dt_far,
        "integration.switch_distance": a.switch_distance,
    })
    mine = sc.resolved()
    for k in PHYSICS:  # the fixed run must be the same physics, bar the step
        if mine[k] != fixed_cfg[k]:
            raise SystemExit(f"{fixed_root}: [{k}] differs from baseline-{a.prey}.toml")
    sw = Sweep(sc, threads=a.threads)
    for _ in sw.run():
        pass
    adapt, _, adapt_wall = prefix_rows(a.out / f"scenario={name}", a.n)

    ca, cf = adapt["outcome"] == CATCH, fixed["outcome"] == CATCH
    d, dlo, dhi = paired_difference(ca, cf)
    doc: dict = {
        "prey": a.prey, "n": a.n, "dt_far": a.dt_far, "switch_distance": a.switch_distance,
        "fixed": str(fixed_root), "machine": machine(),
        "catch_rate": {"adaptive": wilson(int(ca.sum()), a.n), "fixed": wilson(int(cf.sum()),
                                                                                a.n)},
        "catch_diff": [d, dlo, dhi],
        "same_outcome": float(np.mean(adapt["outcome"] == fixed["outcome"])),
        "steps_per_engagement": {"adaptive": float(adapt["n_steps"].mean()),
                                 "fixed": float(fixed["n_steps"].mean())},
        "compute_s": {"adaptive": adapt_wall, "fixed": fixed_wall},
    }
    doc["step_ratio"] = doc["steps_per_engagement"]["fixed"] / doc["steps_per_engagement"][
        "adaptive"]
    settings = Settings()
    ranges = [tuple(sc.ranges.N), tuple(sc.ranges.altitude), tuple(sc.ranges.distance)]
    everything = np.arange(a.n)
    fa, ff = fit(adapt, everything, ranges, settings), fit(fixed, everything, ranges, settings)
    rng = np.random.default_rng(20181)
    boots = []
    for _ in range(a.boot):
        sel = rng.integers(0, a.n, a.n)
        boots.append((fit(adapt, sel, ranges, settings), fit(fixed, sel, ranges, settings)))
    opt = {}
    for k in ("N", "altitude", "distance", "p"):
        diffs = np.array([x[k] - y[k] for x, y in boots])
        lo, hi = np.percentile(diffs, [2.5, 97.5])
        opt[k] = {"adaptive": fa[k], "fixed": ff[k], "diff": fa[k] - ff[k], "lo": lo, "hi": hi,
                  "pass": bool(lo <= 0.0 <= hi)}
    curve = {}
    for v in sorted(set(fa["curve"]) & set(ff["curve"])):
        diffs = np.array([x["curve"][v] - y["curve"][v] for x, y in boots
                          if v in x["curve"] and v in y["curve"]])
        if diffs.size < 0.8 * a.boot:
            continue
        lo, hi = np.percentile(diffs, [2.5, 97.5])
        curve[v] = {"adaptive": fa["curve"][v], "fixed": ff["curve"][v],
                    "diff": fa["curve"][v] - ff["curve"][v], "lo": lo, "hi": hi,
                    "pass": bool(lo <= 0.0 <= hi)}
    doc["optimum"] = opt
    doc["fig5_curve"] = curve
    doc["pass"] = bool(abs(d) < 0.01 and dlo <= 0.0 <= dhi and all(x["pass"] for x in opt.values())
                       and all(x["pass"] for x in curve.values()))
    doc["wall_s"] = time.perf_counter() - t0
    out = a.json or ROOT / "benchmarks" / "results" / f"adaptive-{a.prey}.json"
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(json.dumps(doc, indent=1, default=float) + "\n")
    print(f"{a.prey}: catch {100 * doc['catch_rate']['adaptive'][0]:.2f} vs "
          f"{100 * doc['catch_rate']['fixed'][0]:.2f} %, Δ {100 * d:+.2f} [{100 * dlo:+.2f}, "
          f"{100 * dhi:+.2f}]; same outcome {100 * doc['same_outcome']:.1f} %; steps "
          f"{doc['step_ratio']:.1f}× fewer; optimum "
          + ", ".join(f"{k} {v['diff']:+.3g} [{v['lo']:+.3g}, {v['hi']:+.3g}]"
                      for k, v in opt.items())
          + f"; Fig 5 bands failing: {sum(not x['pass'] for x in curve.values())}/{len(curve)}"
          f"; pass = {doc['pass']}; wrote {out}")


if __name__ == "__main__":
    main()
