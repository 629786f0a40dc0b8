"""Two checkouts' lanes kernel on a sweep's kernel calls, alternating, same strategies.

Each round runs one process per checkout (the order flips every round), and each process
makes the kernel calls a sweep makes (`stoop.sweep.TARGET_BATCH_S` = 3 s each on two
threads: 1500 jinking engagements on the fast step, 250 on the fixed step) on the
round's own strategies. Reported: wall time per checkout and round, the per-round ratio
A / B and its median, and whether both checkouts wrote the same bytes. Both checkouts
need a compiled lanes cache first (one `stoop sweep` in each), or the first round times
the compilation.

`--kernel scalar` times the scalar kernel instead, on calls of about the same length
(`SCALAR_CALLS`).

Usage: python benchmarks/ab_checkouts.py A B [--rounds 4] [--calls 3] [--kernel lanes]
       [--out NAME]
"""

from __future__ import annotations

import argparse
import json
import statistics
import subprocess
import sys
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE.parent))

from stoop.machine import cpu_model, vector_text  # noqa: E402

CALLS = {"fast": 1500, "fixed": 250}
#: the scalar kernel's calls of about 3 s on two threads (it is 5-6x slower per step)
SCALAR_CALLS = {"fast": 250, "fixed": 40}

WORKER = """
import sys, time, json, hashlib
sys.path.insert(0, {root!r})
from stoop.config import baseline_scenario, fast_scenario
from stoop.kernel import run_batch
from stoop.sampling import draw_strategies
res = {{}}
for step, B in {calls!r}.items():
    sc = baseline_scenario("jinking")
    sc = fast_scenario(sc) if step == "fast" else sc
    run_batch(sc.model, draw_strategies(sc.ranges, 7, 0, 16), 7, threads=2, kernel={kernel!r})
    h, wall, steps = hashlib.sha256(), 0.0, 0
    for r in range({first}, {first} + {n}):
        s = draw_strategies(sc.ranges, 7, r * B, (r + 1) * B)
        t0 = time.perf_counter()
        out = run_batch(sc.model, s, 7, threads=2, kernel={kernel!r})
        wall += time.perf_counter() - t0
        steps += int(out["n_steps"].sum())
        h.update(out.tobytes())
    res[step] = dict(wall_s=wall, steps=steps, digest=h.hexdigest()[:16])
from stoop.sweep import git_commit
res["commit"] = git_commit()
print(json.dumps(res))
"""


def run(root: str, first: int, n: int, kernel: str = "lanes") -> dict:
    calls = SCALAR_CALLS if kernel == "scalar" else CALLS
    code = WORKER.format(root=root, calls=calls, first=first, n=n, kernel=kernel)
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                          check=True)
    return json.loads(done.stdout.strip().splitlines()[-1])


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("a")
    ap.add_argument("b")
    ap.add_argument("--rounds", type=int, default=4)
    ap.add_argument("--calls", type=int, default=3)
    ap.add_argument("--kernel", choices=("lanes", "scalar"), default="lanes")
    ap.add_argument("--out", default="ab_checkouts")
    args = ap.parse_args()
    rounds, commits = [], {}
    for r in range(args.rounds):
        order = (args.a, args.b) if r % 2 == 0 else (args.b, args.a)
        got = {root: run(root, r * args.calls, args.calls, args.kernel) for root in order}
        commits = {root: got[root].pop("commit") for root in order}  # as each records it
        rounds.append({"a": got[args.a], "b": got[args.b]})
        print(json.dumps(rounds[-1]), flush=True)
    doc = {"machine": {"cpu": cpu_model(), "vector": vector_text()},
           "a": args.a, "b": args.b, "commits": commits,
           "kernel": args.kernel, "calls_per_step": args.calls,
           "batch": SCALAR_CALLS if args.kernel == "scalar" else CALLS,
           "when": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime()), "rounds": rounds}
    for step in doc["batch"]:
        ratios = [x["a"][step]["wall_s"] / x["b"][step]["wall_s"] for x in rounds]
        doc[step] = {"a_over_b_median": round(statistics.median(ratios), 3),
                     "a_over_b_rounds": [round(q, 3) for q in ratios],
                     "same_bytes": all(x["a"][step]["digest"] == x["b"][step]["digest"]
                                       for x in rounds)}
        print(step, doc[step], flush=True)
    (HERE / "results").mkdir(exist_ok=True)
    (HERE / "results" / f"{args.out}.json").write_text(json.dumps(doc, indent=2) + "\n")


if __name__ == "__main__":
    main()
