"""The default path as a user meets it (issue #20): run times, estimates, stops, threads.

Measured with the CLI in subprocesses (strategy draws, Parquet writes and all), on the
machine named in the JSON, with its load average before and after each part:

1. **Whole sweeps**: `stoop sweep --prey jinking --n N --quiet` on the default kernel
   (lanes), at the fixed step and with `--fast`, and with `--kernel scalar` at the fixed
   step (the reference path; skipped with --no-scalar), each projected to 10^6
   engagements. The process's fixed cost (start-up, loading the kernel, the first small
   calls) is paid once in a run of any size, so each round also times a 16-engagement
   sweep of the path, s, and projects s + (wall - s) x (10^6 - 16) / (N - 16); the
   plain wall x 10^6 / N, which counts that cost 10^6 / N times, is kept as
   `projected_1e6_h_naive`. Each path `--repeat-sweeps` times, alternating, the median
   projected. With
   `--baseline`, another checkout's sweep of each path follows each of this one's, and
   the median ratio of their walls is recorded.
   An untimed 16-engagement sweep per kernel first, so no compilation is timed.
2. **The dry-run estimate** of each path against the rate the whole sweep then achieved
   (`stoop.sweep.calibrate`, as `--dry-run` calls it, in this process).
3. **Work lost on a stop**: a default-path sweep gets SIGTERM at a random moment; the
   engagements it computed but did not save (its summary's "computed but not saved"
   line) in seconds of its own rate. Trials whose sweep finished before the signal are
   reported apart.
4. **Two-thread scaling** of the lanes kernel: `run_batch` on one chunk's worth of
   strategies with 1 and 2 threads, and the same halves in two independent single-thread
   processes on fixed halves (two workers without the kernel's shared queue of
   engagements), alternating, median of the repeats.
5. **Compilation**: a cold process (empty cache) and a warm one, per kernel.
6. **A whole 10^6 run** (`--only full`, not in the default parts: 20 min to hours):
   `stoop sweep --prey jinking --n 1000000` of each path in `--full` (default: the
   `--fast` one), its wall measured, against the projection of part 1.

Writes benchmarks/results/default_path.json; `python scripts/readme_runtimes.py` turns it
into README's run-time table.

Usage: python benchmarks/bench_default_path.py [--n 20000] [--repeat-sweeps 3] [--stops 4]
       [--no-scalar] [--baseline OTHER_CHECKOUT] [--only full --full "lanes --fast"]
"""

from __future__ import annotations

import argparse
import json
import os
import random
import re
import signal
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent
sys.path.insert(0, str(ROOT))
RESULTS = HERE / "results"

from stoop.config import baseline_scenario, fast_scenario  # noqa: E402
from stoop.fingerprint import kernel_id  # noqa: E402
from stoop.machine import cpu_model, vector_text  # noqa: E402
from stoop.sweep import calibrate  # noqa: E402


def _load() -> float:
    return round(os.getloadavg()[0], 2)


def _python(root: Path, code: str, *args: str, env: dict | None = None
            ) -> subprocess.CompletedProcess:
    """`python -c code args` on the stoop of the checkout at `root`, in a subprocess."""
    env = dict(env or os.environ, PYTHONPATH=str(root))
    return subprocess.run([sys.executable, "-c", code, *args], capture_output=True,
                          text=True, cwd=root, env=env, check=True)


def _stoop(*args: str, env: dict | None = None, root: Path = ROOT
           ) -> subprocess.CompletedProcess:
    """The CLI of the checkout at `root` (this one by default), in a subprocess."""
    return _python(root, "from stoop.cli import main; main()", *args, env=env)


def _commit(root: Path) -> str:
    """The checkout's commit as its own stoop records it (stoop.sweep.git_commit)."""
    code = "from stoop.sweep import git_commit; print(git_commit())"
    return _python(root, code).stdout.strip()


PATHS = {  # name -> extra CLI flags
    "lanes fixed step (default)": [],
    "lanes --fast": ["--fast"],
    "scalar fixed step (reference)": ["--kernel", "scalar"],
}


def _sweep_once(name: str, n: int, threads: int, root: Path = ROOT
                ) -> tuple[float, float | None, float]:
    """One whole sweep of `name`'s path: (wall s, steps/s from its summary, load before)."""
    load0 = _load()
    with tempfile.TemporaryDirectory() as tmp:
        t0 = time.perf_counter()
        done = _stoop("sweep", "--prey", "jinking", "--n", str(n), "--out", tmp, "--quiet",
                      "--threads", str(threads), *PATHS[name], root=root)
        wall = time.perf_counter() - t0
    m = re.search(r"([\d.e+]+) steps/s", done.stdout.replace(",", ""))
    return wall, float(m.group(1)) if m else None, load0


SMALL = 16  # engagements of the sweep that times a path's fixed cost


def _projected_h(walls: list[float], starts: list[float], n: int, to: int = 1_000_000
                 ) -> list[float]:
    """Hours of a `to`-engagement run, per round: its fixed cost (the round's SMALL sweep)
    once, the rest at the rate of the round's n-engagement sweep."""
    return [(s + (w - s) * (to - SMALL) / (n - SMALL)) / 3600
            for w, s in zip(walls, starts, strict=True)]


def full_runs(names: list[str], threads: int, sweeps: dict | None) -> dict:
    """A real 10^6 sweep of each path, timed, beside part 1's projection if present."""
    out = {}
    for name in names:
        load0 = _load()
        wall, steps, _ = _sweep_once(name, 1_000_000, threads)
        out[name] = {"n": 1_000_000, "threads": threads, "wall_s": round(wall, 1),
                     "wall_h": round(wall / 3600, 3), "steps_per_s": steps,
                     "load": [load0, _load()],
                     "when": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime())}
        if sweeps and name in sweeps:
            out[name]["projected_1e6_h"] = sweeps[name]["projected_1e6_h"]
        print(name, json.dumps(out[name]), flush=True)
    return out


def whole_sweeps(n: int, threads: int, paths: list[str], repeat: int = 1,
                 baseline: Path | None = None) -> dict:
    """Each path's whole sweep `repeat` times, the paths alternating round by round (this
    VM's speed drifts by +-20 % between runs minutes apart); the projection uses the median.
    With `baseline` (another checkout), each of its sweeps runs right after this
    checkout's, and the median of the per-round wall ratios is recorded per path."""
    out, cal, walls = {}, {}, {name: [] for name in paths}
    base = {name: [] for name in paths}
    for name in paths:
        flags = PATHS[name]
        for root in (ROOT, baseline) if baseline else (ROOT,):
            with tempfile.TemporaryDirectory() as tmp:
                _stoop("sweep", "--prey", "jinking", "--n", "16", "--out", tmp, "--quiet",
                       *flags, root=root)
        kernel = "scalar" if "scalar" in name else "lanes"
        sc = baseline_scenario("jinking", {"n": n, "kernel": kernel})
        sc = fast_scenario(sc) if "--fast" in flags else sc
        t0 = time.perf_counter()
        cal[name] = (calibrate(sc, threads=threads), time.perf_counter() - t0)
    starts = {name: [] for name in paths}
    base_starts = {name: [] for name in paths}
    for _ in range(repeat):
        for name in paths:
            starts[name].append(_sweep_once(name, SMALL, threads)[0])
            walls[name].append(_sweep_once(name, n, threads))
            if baseline:
                base_starts[name].append(_sweep_once(name, SMALL, threads, baseline)[0])
                base[name].append(_sweep_once(name, n, threads, baseline)[0])
    for name in paths:
        ws = [w for w, _, _ in walls[name]]
        wall = statistics.median(ws)
        hours = _projected_h(ws, starts[name], n)
        rate = (n - SMALL) / (wall - statistics.median(starts[name]))
        c, cal_wall = cal[name]
        steps = [s for _, s, _ in walls[name] if s is not None]
        out[name] = {
            "n": n, "threads": threads, "repeat": repeat, "wall_s": round(wall, 1),
            "wall_s_runs": [round(w, 1) for w in ws],
            "startup_s_runs": [round(x, 1) for x in starts[name]],
            "engagements_per_s": round(rate, 2),
            "projected_1e6_h": round(statistics.median(hours), 2),
            "projected_1e6_h_range": [round(min(hours), 2), round(max(hours), 2)],
            "projected_1e6_h_naive": round(wall * 1e6 / n / 3600, 2),
            "steps_per_s": statistics.median(steps) if steps else None,
            "dry_run": {"engagements_per_s": round(c["engagements_per_s"], 2),
                        "engagements": c["engagements"],
                        "rel_error_95": round(c["rel_error"], 3),
                        "wall_s": round(cal_wall, 1),
                        "estimate_over_live": round(rate / c["engagements_per_s"], 3)},
            "load": [walls[name][0][2], _load()],
        }
        if baseline:
            bw = base[name]
            ratios = [b / w for b, w in zip(bw, ws, strict=True)]
            out[name]["baseline"] = {
                "checkout": str(baseline), "commit": _commit(baseline),
                "wall_s_runs": [round(w, 1) for w in bw],
                "startup_s_runs": [round(x, 1) for x in base_starts[name]],
                "projected_1e6_h": round(statistics.median(
                    _projected_h(bw, base_starts[name], n)), 2),
                "ratio_median": round(statistics.median(ratios), 3)}
        print(name, json.dumps(out[name]), flush=True)
    return out


def stops(trials: int, threads: int) -> dict:
    rng = random.Random(2020)
    killed, finished = [], 0
    for _ in range(trials):
        with tempfile.TemporaryDirectory() as tmp:
            cmd = [sys.executable, "-c", "from stoop.cli import main; main()", "sweep",
                   "--prey", "jinking", "--n", "200000",
                   "--out", tmp, "--quiet", "--threads", str(threads)]
            t0 = time.perf_counter()
            p = subprocess.Popen(cmd, cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                                 text=True)
            time.sleep(rng.uniform(20.0, 90.0))
            if p.poll() is not None:
                finished += 1
                continue
            p.send_signal(signal.SIGTERM)
            out, err = p.communicate(timeout=120)
            wall = time.perf_counter() - t0
            text = (out + err).replace(",", "")
            saved = re.search(r"(\d+) engagements saved", text)
            lost = re.search(r"(\d+) engagements of the unfinished chunk", text)
            n_saved = int(saved.group(1)) if saved else 0
            n_lost = int(lost.group(1)) if lost else 0
            rate = (n_saved + n_lost) / wall if wall > 0 else float("nan")
            killed.append({"after_s": round(wall, 1), "saved": n_saved, "lost": n_lost,
                           "lost_s": round(n_lost / rate, 1) if rate else None,
                           "exit": p.returncode})
            print("stop", killed[-1], flush=True)
    lost_s = [k["lost_s"] for k in killed if k["lost_s"] is not None]
    return {"killed": killed, "finished_before_the_signal": finished,
            "max_lost_s": max(lost_s) if lost_s else None,
            "median_lost_s": statistics.median(lost_s) if lost_s else None}


_HALF = """
import sys, time
sys.path.insert(0, {root!r})
from stoop.config import baseline_scenario, fast_scenario
from stoop.kernel import run_batch
from stoop.sampling import draw_strategies
sc = fast_scenario(baseline_scenario("jinking", {{"n": 2000}}))
s = draw_strategies(sc.ranges, sc.seed, {first}, {n})
run_batch(sc.model, s[:8], sc.seed, kernel="lanes", threads=1)
sys.stdout.write("ready\\n"); sys.stdout.flush(); sys.stdin.readline()
t0 = time.perf_counter()
run_batch(sc.model, s, sc.seed, threads=1, kernel="lanes")
print(time.perf_counter() - t0)
"""


def _two_processes(n: int) -> float:
    """Wall time of two single-thread processes, each on half of the n engagements,
    started together once both have loaded the kernel: two independent workers (no shared
    memory, no thread pool, no barrier, and no shared queue: each waits on its own half)."""
    procs = [subprocess.Popen([sys.executable, "-c", _HALF.format(root=str(ROOT), first=f,
                                                                  n=n // 2)],
                              stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True)
             for f in (0, n // 2)]
    for p in procs:
        assert p.stdout.readline().strip() == "ready"
    t0 = time.perf_counter()
    for p in procs:
        p.stdin.write("go\n")
        p.stdin.flush()
    for p in procs:
        p.communicate()
    return time.perf_counter() - t0


def scaling(repeat: int, n: int = 1000) -> dict:
    """1 thread against 2 threads on one chunk's worth (n) of --fast jinking engagements,
    and against two independent single-thread processes on the same halves: the ratio
    2 threads / 2 processes is what the threading itself costs, 2 processes / 1 thread
    what this machine's two vCPUs deliver."""
    from stoop.kernel import run_batch
    from stoop.sampling import draw_strategies

    sc = fast_scenario(baseline_scenario("jinking", {"n": 2000}))
    s = draw_strategies(sc.ranges, sc.seed, 0, n)
    run_batch(sc.model, s[:8], sc.seed, kernel="lanes")
    times: dict[str, list[float]] = {"1 thread": [], "2 threads": [], "2 processes": []}
    load0 = _load()
    for _ in range(repeat):
        for t in (1, 2):
            t0 = time.perf_counter()
            run_batch(sc.model, s, sc.seed, threads=t, kernel="lanes")
            times[f"{t} thread{'s' if t > 1 else ''}"].append(time.perf_counter() - t0)
        times["2 processes"].append(_two_processes(n))
    med = {k: statistics.median(v) for k, v in times.items()}
    return {"engagements": n, "repeat": repeat, "median_s": med,
            "speedup_2_threads": round(med["1 thread"] / med["2 threads"], 3),
            "speedup_2_processes": round(med["1 thread"] / med["2 processes"], 3),
            "threads_vs_processes": round(med["2 processes"] / med["2 threads"], 3),
            "load": [load0, _load()]}


def compile_times() -> dict:
    out = {}
    probe = ("import time; t0 = time.perf_counter(); from stoop.kernel import run_batch; "
             "from stoop.model import Integration, Model; from stoop.sampling import Ranges, "
             "draw_strategies; run_batch(Model(integration=Integration(t_max=0.05)), "
             "draw_strategies(Ranges(), 1, 0, 2), 1, kernel={k!r}); "
             "from stoop.fingerprint import kernel_id; kernel_id({k!r}); "
             "print(time.perf_counter() - t0)")
    for k in ("scalar", "lanes"):
        with tempfile.TemporaryDirectory() as cache:
            env = dict(os.environ, STOOP_CACHE_DIR=cache, PYTHONPATH=str(ROOT))
            env.pop("NUMBA_CACHE_DIR", None)
            env.pop("STOOP_NUMBA_BASE", None)
            runs = []
            for _ in range(2):  # cold, then warm
                r = subprocess.run([sys.executable, "-c", probe.format(k=k)], env=env,
                                   capture_output=True, text=True, check=True, cwd="/")
                runs.append(round(float(r.stdout.split()[-1]), 1))
        out[k] = {"cold_s": runs[0], "warm_s": runs[1], "load": _load()}
        print(k, out[k], flush=True)
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n", type=int, default=20_000)
    ap.add_argument("--threads", type=int, default=2)
    ap.add_argument("--stops", type=int, default=4)
    ap.add_argument("--repeat", type=int, default=5)
    ap.add_argument("--repeat-sweeps", type=int, default=3)
    ap.add_argument("--no-scalar", action="store_true")
    ap.add_argument("--only", nargs="*", default=["sweeps", "stops", "scaling", "compile"])
    ap.add_argument("--full", nargs="*", default=["lanes --fast"], choices=list(PATHS),
                    help="paths of the whole 10^6 runs of `--only full`")
    ap.add_argument("--baseline", type=Path, default=None,
                    help="another checkout whose sweeps alternate with this one's")
    args = ap.parse_args()
    path = RESULTS / "default_path.json"
    doc = json.loads(path.read_text()) if path.exists() else {}
    doc.update({"machine": {"cpu": cpu_model(), "vector": vector_text(),
                            "cpus": os.cpu_count()},
                "kernel_id": {"scalar": kernel_id("scalar"), "lanes": kernel_id("lanes")}})
    paths = [p for p in PATHS if not (args.no_scalar and "scalar" in p)]
    if "compile" in args.only:
        doc["compile"] = compile_times()
    if "sweeps" in args.only:
        doc["sweeps"] = whole_sweeps(args.n, args.threads, paths, args.repeat_sweeps,
                                     args.baseline)
    if "scaling" in args.only:
        doc["scaling"] = scaling(args.repeat)
        print("scaling", doc["scaling"], flush=True)
    if "stops" in args.only:
        doc["stops"] = stops(args.stops, args.threads)
    if "full" in args.only:
        doc["full"] = full_runs(args.full, args.threads, doc.get("sweeps"))
    RESULTS.mkdir(exist_ok=True)
    path.write_text(json.dumps(doc, indent=2) + "\n")
    print(f"wrote {path}")


if __name__ == "__main__":
    main()
