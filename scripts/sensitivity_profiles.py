"""Direct N profiles behind docs/sensitivity.md: what in the guidance loop's timing moves
the jinking peak N.

The Morris screening (`stoop sensitivity configs/sensitivity-jinking.toml`) puts the
delay form and τ at the top for the peak N. This measures the mechanism directly: the
catch rate against N at the paper's jinking optimum (1500 m / 641 m) and at the low
stoop (281 m / 0 m), 200 azimuths each, through the same evaluator (fast step, common
random numbers), for the sample-and-hold loop (τ is both the hold and the differencing
time: 20 Hz at the baseline τ = 50 ms) against the continuous delay (a fresh sample every
step, delayed by τ), at several τ, and with the visual error off (ξ = 0) to tell the loop's
timing from its noise.

Writes docs/sensitivity/profiles.json and prints a Markdown table.

Usage: nice python scripts/sensitivity_profiles.py [--azimuths 200]
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from stoop.config import baseline_scenario, fast_scenario  # noqa: E402
from stoop.sensitivity import KernelEvaluator, StrategySet  # noqa: E402

N = (1.0, 1.2, 1.5, 2.0, 2.8, 4.0, 5.6, 8.0)
CONDITIONS = {  # label -> config values
    "sample_hold τ 50 ms (baseline, 20 Hz)": {},
    "sample_hold τ 25 ms (40 Hz)": {"guidance.tau": 0.025},
    "sample_hold τ 75 ms (13 Hz)": {"guidance.tau": 0.075},
    "sample_hold τ 10 ms (100 Hz)": {"guidance.tau": 0.010},
    "continuous τ 50 ms": {"guidance.delay": "continuous"},
    "continuous τ 25 ms": {"guidance.delay": "continuous", "guidance.tau": 0.025},
    "continuous τ 75 ms": {"guidance.delay": "continuous", "guidance.tau": 0.075},
    "sample_hold τ 50 ms, ξ = 0": {"guidance.xi": 0.0},
    "continuous τ 50 ms, ξ = 0": {"guidance.delay": "continuous", "guidance.xi": 0.0},
}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--azimuths", type=int, default=200)
    ap.add_argument("--json", type=Path, default=ROOT / "docs" / "sensitivity" / "profiles.json")
    args = ap.parse_args()
    base = fast_scenario(baseline_scenario("jinking"))
    ev = KernelEvaluator(base, StrategySet(N=N, azimuths=args.azimuths))
    rows = []
    load0, t0 = os.getloadavg()[0], time.perf_counter()
    for label, values in CONDITIONS.items():
        r = ev(values)
        rows.append({"condition": label, "values": values, **r["outputs"],
                     "rates_high": r["rates_high"], "rates_low": r["rates_low"],
                     "wall_s": r["wall_s"]})
        print(f"{label}: peak N {r['outputs']['peak_N']:.2f}, wall {r['wall_s']:.0f} s",
              file=sys.stderr)
    doc = {"N": list(N), "azimuths": args.azimuths, "kernel": base.kernel,
           "kernel_id": r["kernel_id"], "seed": base.seed,
           "geometries": {"high": list(ev.strategies.high), "low": list(ev.strategies.low)},
           "wall_s": round(time.perf_counter() - t0, 1),
           "load": [round(load0, 2), round(os.getloadavg()[0], 2)], "rows": rows}
    args.json.parent.mkdir(parents=True, exist_ok=True)
    args.json.write_text(json.dumps(doc, indent=1) + "\n")
    head = " | ".join(f"{n:g}" for n in N)
    print(f"| condition | stoop | {head} | peak N |\n|---|---|" + "---|" * (len(N) + 1))
    for r in rows:
        for g in ("high", "low"):
            cells = " | ".join(f"{x:.2f}" for x in r[f"rates_{g}"])
            peak = r["peak_N"] if g == "high" else r["peak_N_low"]
            print(f"| {r['condition']} | {g} | {cells} | {peak:.2f} |")


if __name__ == "__main__":
    main()
