"""Table 5's catch-success row as a batch statistic, for all three prey (issue: time step).

For dt = 1e-2 ... 1e-4 on the same M uniform strategies and seeds: catch rate with its
Wilson interval, the paired difference to dt = 1e-4 with its McNemar interval, the
fraction of identical outcomes, and the cost. Writes benchmarks/results/converge_catch.json
and docs/reproduction/converge-catch.md.

    python scripts/converge_catch.py [--m 5000] [--threads T]
"""

from __future__ import annotations

import argparse
import json
import platform
import sys
import time
from pathlib import Path

from stoop.config import load_scenario
from stoop.converge import CATCH_DTS, catch_row
from stoop.fingerprint import kernel_id
from stoop.paper import table5_text
from stoop.reproduce import machine
from stoop.store import prefix_rows

ROOT = Path(__file__).resolve().parent.parent
PAPER = f"{table5_text('catch success (%)')} (|rate(dt) − rate(dt/10)|, %)"


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--m", type=int, default=5000, help="strategies per prey")
    ap.add_argument("--seed", type=int, default=20180401, help="the baseline configs' seed")
    ap.add_argument("--threads", type=int, default=None)
    ap.add_argument("--json", type=Path, default=ROOT / "benchmarks/results/converge_catch.json")
    ap.add_argument("--md", type=Path, default=ROOT / "docs/reproduction/converge-catch.md")
    ap.add_argument("--fine", type=Path, default=None,
                    help="a `stoop reproduce` results root: take the dt = 1e-4 rows from its "
                    "baseline-<prey> directories (the same strategies and seeds) instead of "
                    "running them again")
    a = ap.parse_args()
    t0 = time.perf_counter()
    doc = {"m": a.m, "seed": a.seed, "dts": list(CATCH_DTS), "machine": machine(),
           "python": platform.python_version(), "kernel_id": kernel_id(), "prey": {}}
    lines = [
        "# Table 5's catch-success row, as a batch statistic",
        "",
        f"Command: `python scripts/converge_catch.py {' '.join(sys.argv[1:])}`; machine: "
        f"{machine()}; "
        f"kernel {kernel_id()}.",
        "",
        f"{a.m} strategies drawn uniformly from the paper's box (N 1-20, altitude -200-1500 m, "
        "distance 0-800 m), the same strategies and seeds at every dt; each dt is compared "
        "with dt = 1e-4 s by the paired difference of catch rates (McNemar's variance) and "
        "the fraction of engagements whose outcome is the same.",
        "",
        f"Paper Table 5, catch success: {PAPER}.",
        "",
    ]
    for motion in ("straight", "smooth", "jinking"):
        sc = load_scenario(ROOT / "configs" / f"baseline-{motion}.toml", {"seed": a.seed})
        fine, wall = (None, float("nan"))
        if a.fine is not None:
            fine, _, wall = prefix_rows(a.fine / f"scenario=baseline-{motion}", a.m)
        rows = catch_row(sc.model, a.m, a.seed, ranges=sc.ranges, threads=a.threads,
                         finest=fine, finest_wall_s=wall)
        doc["prey"][motion] = [r.as_dict() for r in rows]
        lines += [f"## {motion}", "",
                  "| dt (s) | catch rate [95 %] | Δ to 1e-4 [95 %] | same outcome | "
                  "steps / engagement | wall (s) |", "|---|---|---|---|---|---|"]
        for r in rows:
            lines.append(
                f"| {r.dt:g} | {100 * r.rate:.2f} [{100 * r.rate_lo:.2f}, {100 * r.rate_hi:.2f}] "
                f"| {100 * r.diff:+.2f} [{100 * r.diff_lo:+.2f}, {100 * r.diff_hi:+.2f}] | "
                f"{100 * r.same_outcome:.1f} % | {r.steps_mean:,.0f} | {r.wall_s:.0f} |"
            )
        lines.append("")
        print(f"{motion}: done at {time.perf_counter() - t0:.0f} s", flush=True)
    doc["wall_s"] = time.perf_counter() - t0
    lines.append(f"Wall time {doc['wall_s'] / 60:.1f} min.")
    a.json.parent.mkdir(parents=True, exist_ok=True)
    a.json.write_text(json.dumps(doc, indent=1) + "\n")
    a.md.parent.mkdir(parents=True, exist_ok=True)
    a.md.write_text("\n".join(lines) + "\n")
    print(f"wrote {a.json} and {a.md}")


if __name__ == "__main__":
    main()
