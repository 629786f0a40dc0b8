"""How the fitted optimum of a results directory depends on the GAM's resolution.

`stoop analyze` fits a te(N, altitude, distance) logit GAM with 8 B-splines per axis to
rows pooled into 40 cells per axis. This refits the same rows at each combination of
`--splines` and `--bins` and prints, per scenario, the optimum (N*, altitude*,
distance*, max P with its interval, intercept speed), the fit's effective degrees of
freedom and the support check (the raw catch rate in the cells around the optimum
against the fitted P). A point claim that moves between resolutions, or a fit that
fails its support check at one resolution and passes at the next, is a property of the
smoother, not of the data. The model is not touched: this only reads rows.

Usage: python scripts/gam_resolution.py DIR [DIR ...] [--splines 8,10,12] [--bins 40,60]
       [--out docs/reproduction/gam-resolution.json]
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent


def _ints(text: str) -> list[int]:
    return [int(v) for v in text.split(",") if v.strip()]


def resolution_rows(path: Path, splines: list[int], bins: list[int]) -> list[dict]:
    """One row per (splines, bins, scenario of `path`): the optimum, the fit, its support."""
    from stoop.analysis import Settings, analyze_path
    from stoop.analysis.report import run_document

    rows = []
    for k in splines:
        for b in bins:
            t0 = time.perf_counter()
            doc = run_document(analyze_path(path, None, Settings(bins=b, n_splines=k)))
            wall = time.perf_counter() - t0
            for sc in doc["scenarios"]:
                o, sup = sc["optimum"], sc["optimum"]["support"]
                rows.append({
                    "splines": k, "bins": b, "labels": sc["labels"], "n_rows": sc["n_rows"],
                    "edf": sc["fit"]["edf"], "wall_s": round(wall, 1),
                    "optimum": {key: o[key] for key in ("N", "altitude", "distance", "p",
                                                        "p_lo", "p_hi", "intercept_speed")},
                    "support": {key: sup[key] for key in ("rows", "catches", "rate",
                                                          "p_fit", "supported")},
                })
    return rows


def _line(r: dict) -> str:
    o, s = r["optimum"], r["support"]
    return (f"{r['splines']:>3} {r['bins']:>4} {r['edf']:6.0f}  N* {o['N']:5.2f}  "
            f"alt* {o['altitude']:6.0f}  dist* {o['distance']:5.0f}  "
            f"P {100 * o['p']:5.1f} % [{100 * o['p_lo']:4.1f}, {100 * o['p_hi']:4.1f}]  "
            f"v {o['intercept_speed']:5.1f} m/s  support {s['catches']}/{s['rows']} "
            f"{'yes' if s['supported'] else 'NO'}")


def main() -> None:
    from stoop.machine import cpu_model

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("paths", type=Path, nargs="+",
                    help="results directories (a sweep's, or one scenario's)")
    ap.add_argument("--splines", type=_ints, default=[8, 10, 12])
    ap.add_argument("--bins", type=_ints, default=[40, 60])
    ap.add_argument("--out", type=Path, default=HERE.parent / "docs" / "reproduction"
                    / "gam-resolution.json")
    args = ap.parse_args()
    rows = [r for p in args.paths for r in resolution_rows(p, args.splines, args.bins)]
    print("splines bins edf")
    for r in rows:
        print(", ".join(f"{k}={v}" for k, v in r["labels"].items()), "|", _line(r))
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(json.dumps({"paths": [str(p) for p in args.paths],
                                    "machine": cpu_model(), "rows": rows}, indent=2) + "\n")
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
