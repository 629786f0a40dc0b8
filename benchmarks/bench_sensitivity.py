"""Wall time of the default Morris screening, `stoop sensitivity configs/sensitivity-jinking.toml`.

The whole command in a subprocess (config checks, the design, the base point, every
point through the kernel with its file written, SALib's analysis and the plot), as a
user meets it, after an untimed dry run that loads (or compiles) the kernel. The load
average is sampled every 10 s during the run: on a shared machine the wall time is only
meaningful next to it, and `per_point_cpu_share` extrapolates to an idle machine by the
share of the cores the run could have had (an estimate, said so in the JSON).

Writes benchmarks/results/sensitivity.json (or --json PATH); --out keeps the study
directory (docs/sensitivity.md's study is this run's). --trajectories / --azimuths run a
scaled-down version, recorded as such.

Usage: nice python benchmarks/bench_sensitivity.py [--out DIR] [--trajectories R]
       [--azimuths A]
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path

from stoop.machine import cpu_model

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent
CONFIG = ROOT / "configs" / "sensitivity-jinking.toml"


def _stoop(*args: str) -> subprocess.CompletedProcess:
    cmd = [sys.executable, "-c", "from stoop.cli import main; main()", *args]
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    return subprocess.run(cmd, capture_output=True, text=True, cwd=ROOT, env=env, check=True)


class LoadSampler(threading.Thread):
    """1-minute load averages every `every` s until stopped."""

    def __init__(self, every: float = 10.0) -> None:
        super().__init__(daemon=True)
        self.every, self.samples, self._halt = every, [], threading.Event()

    def run(self) -> None:
        while not self._halt.is_set():
            self.samples.append(os.getloadavg()[0])
            self._halt.wait(self.every)

    def stop(self) -> list[float]:
        self._halt.set()
        self.join()
        return self.samples


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", type=Path, help="keep the study here (default: a temporary dir)")
    ap.add_argument("--trajectories", type=int, help="scaled-down run: Morris r")
    ap.add_argument("--azimuths", type=int, help="scaled-down run: azimuths per N and stoop")
    ap.add_argument("--json", type=Path, default=HERE / "results" / "sensitivity.json")
    args = ap.parse_args()
    flags = []
    if args.trajectories:
        flags += ["--trajectories", str(args.trajectories)]
    if args.azimuths:
        flags += ["--azimuths", str(args.azimuths)]
    with tempfile.TemporaryDirectory() as tmp:
        out = args.out or Path(tmp) / "study"
        if (out / "study.json").exists():
            sys.exit(f"{out} holds a study already: the benchmark times a fresh one")
        dry = json.loads(_stoop("sensitivity", str(CONFIG), "--out", str(out), "--dry-run",
                                "--json", *flags).stdout)  # untimed: loads the kernel
        sampler = LoadSampler()
        before = os.getloadavg()[0]
        sampler.start()
        t0 = time.perf_counter()
        doc = json.loads(_stoop("sensitivity", str(CONFIG), "--out", str(out), "--json",
                                *flags).stdout)
        wall = time.perf_counter() - t0
        loads = sampler.stop()
        after = os.getloadavg()[0]
    cores = os.cpu_count() or 1
    mean_load = statistics.fmean(loads) if loads else after
    # this run is one of ~mean_load runnable tasks on `cores` cores: it had about
    # cores / max(cores, mean_load) of the machine (an estimate; niceness ignored)
    share = cores / max(cores, mean_load)
    result = {
        "command": f"stoop sensitivity {CONFIG.relative_to(ROOT)} " + " ".join(flags),
        "scaled_down": bool(flags),
        "machine": {"cpu": cpu_model(), "cores": cores},
        "points": doc["n_points"],
        "engagements_per_point": 2 * len(doc["strategy_set"]["N"])
        * doc["strategy_set"]["azimuths"],
        "factors": len(doc["factors"]),
        "wall_s": round(wall, 1),
        "point_wall_s": doc["point_wall_s"],
        "dry_run_estimate_s": round(dry["estimate_s"], 1),
        "load": {"before": round(before, 2), "after": round(after, 2),
                 "mean_during": round(mean_load, 2), "max_during": round(max(loads), 2)},
        "idle_estimate_s": round(wall * share, 1),
        "idle_estimate_note": "wall x cores / max(cores, mean load during the run): the run's "
                              "share of the machine if every runnable task got an equal share",
        "target_s": 900,
        "date": time.strftime("%Y-%m-%d %H:%M"),
    }
    args.json.parent.mkdir(parents=True, exist_ok=True)
    args.json.write_text(json.dumps(result, indent=1) + "\n")
    print(json.dumps(result, indent=1))


if __name__ == "__main__":
    main()
