"""Where the lanes kernel's time goes, instruction by instruction: packed or scalar code.

numba keeps no symbols for a kernel loaded from its cache, so perf alone sees anonymous
code. This runs a lanes batch (the cached build, one thread) under `perf record -e
cpu-clock`; the worker reads `_share`'s machine code from memory at its address
(`library.get_pointer_to_function`, the mangled name taken from the cache's `.nbc` file);
objdump disassembles it, and perf's sampled instruction pointers are counted on it.
Printed: the hottest 512-byte windows of `_share`, each with its share of the samples and
its count of packed zmm instructions against scalar double ones (`...sd`), and the share
of samples in windows of mostly scalar code: the vectoriser's misses. How it found the
scalar end stage and output copy of issue #20: docs/kernels.md.

Needs perf (kernel.perf_event_paranoid <= 2) and objdump. Writes
benchmarks/results/profile_lanes.json.

Usage: python benchmarks/profile_lanes.py [--prey jinking] [--n 300] [--fast] [--top 20]
"""

from __future__ import annotations

import argparse
import collections
import json
import re
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE.parent))
CODE_BYTES = 400_000  # more than _share's code (about 70 kB with numba 0.68 / LLVM 22)


def _mapped(addr: int, most: int) -> int:
    """How many bytes from addr on are mapped (/proc/self/maps), at most `most`: reading
    past the mapping that holds the code would fault."""
    for line in Path("/proc/self/maps").read_text().splitlines():
        lo, hi = (int(x, 16) for x in line.split()[0].split("-"))
        if lo <= addr < hi:
            return min(most, hi - addr)
    return most


def worker(prey: str, n: int, fast: bool, tmp: Path) -> None:
    """Run in the profiled process: dump _share's code and address, then the batch."""
    import ctypes
    import glob
    import time

    from stoop.config import baseline_scenario, fast_scenario
    from stoop.kernel import run_batch
    from stoop.kernels import lanes
    from stoop.sampling import draw_strategies

    sc = baseline_scenario(prey)
    sc = fast_scenario(sc) if fast else sc
    run_batch(sc.model, draw_strategies(sc.ranges, 7, 0, 8), 7, threads=1, kernel="lanes")
    lib = lanes._lanes_parallel.overloads[lanes._lanes_parallel.signatures[0]].library
    # this checkout's cached build (the index that lanes._ensure_cached checks), not
    # another checkout's under the same cache directory
    index = lanes._lanes_parallel._cache._cache_file._index_path
    nbc = glob.glob(glob.escape(index.removesuffix(".nbi")) + ".*.nbc")
    name = re.search(rb"_ZN5stoop7kernels5lanes6_share[A-Za-z0-9_]+?(?=[^A-Za-z0-9_])",
                     Path(nbc[0]).read_bytes()).group(0).decode()
    addr = lib.get_pointer_to_function(name)
    (tmp / "share.bin").write_bytes(ctypes.string_at(addr, _mapped(addr, CODE_BYTES)))
    s = draw_strategies(sc.ranges, 7, 1000, 1000 + n)
    t0 = time.perf_counter()
    out = run_batch(sc.model, s, 7, threads=1, kernel="lanes")
    wall = time.perf_counter() - t0
    steps = int(out["n_steps"].sum())
    (tmp / "run.json").write_text(json.dumps({"addr": addr, "wall_s": wall, "steps": steps}))


def windows(tmp: Path, addr: int, top: int) -> tuple[list[dict], float, int]:
    """The hottest 512-byte windows of _share, and the share of samples in scalar ones."""
    ips = subprocess.run(["perf", "script", "-i", str(tmp / "perf.data"), "-F", "ip"],
                         capture_output=True, text=True, check=True).stdout.split()
    hits = collections.Counter(int(ip, 16) - addr for ip in ips)
    hits = {o: k for o, k in hits.items() if 0 <= o < CODE_BYTES}
    dis = subprocess.run(["objdump", "-D", "-b", "binary", "-m", "i386:x86-64",
                          str(tmp / "share.bin")], capture_output=True, text=True,
                         check=True).stdout
    ins = collections.defaultdict(list)
    for m in re.finditer(r"^\s+([0-9a-f]+):\s+(?:[0-9a-f]{2} )+\s*(\S+)(.*)$", dis, re.M):
        ins[int(m.group(1), 16) // 512].append((m.group(2), m.group(3)))
    per = collections.Counter()
    for off, k in hits.items():
        per[off // 512] += k
    total = sum(per.values()) or 1
    rows, scalar = [], 0
    for w, k in per.most_common():
        code = ins[w]
        packed = sum(1 for op, args in code if op.endswith(("pd", "ps")) and "zmm" in args)
        single = sum(1 for op, _ in code if op.endswith("sd"))
        scalar += k if single > packed else 0
        if len(rows) < top:
            mix = collections.Counter(op for op, _ in code).most_common(4)
            rows.append({"offset": hex(w * 512), "share": round(k / total, 4),
                         "zmm_packed": packed, "scalar_sd": single,
                         "top_ops": [f"{op} {c}" for op, c in mix]})
    return rows, scalar / total, total


def main() -> None:
    from stoop.machine import cpu_model, vector_text

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--prey", default="jinking", choices=("straight", "smooth", "jinking"))
    ap.add_argument("--n", type=int, default=300)
    ap.add_argument("--fast", action="store_true")
    ap.add_argument("--top", type=int, default=20)
    ap.add_argument("--worker", type=Path, help=argparse.SUPPRESS)
    args = ap.parse_args()
    if args.worker:
        return worker(args.prey, args.n, args.fast, args.worker)
    for tool in ("perf", "objdump"):
        if shutil.which(tool) is None:
            sys.exit(f"profile_lanes: `{tool}` is not installed")
    with tempfile.TemporaryDirectory() as d:
        tmp = Path(d)
        cmd = [sys.executable, __file__, "--prey", args.prey, "--n", str(args.n),
               "--worker", str(tmp)] + (["--fast"] if args.fast else [])
        subprocess.run(["perf", "record", "-q", "-F", "4000", "-e", "cpu-clock", "-o",
                        str(tmp / "perf.data"), *cmd], check=True)
        run = json.loads((tmp / "run.json").read_text())
        rows, scalar, total = windows(tmp, run["addr"], args.top)
    doc = {"machine": {"cpu": cpu_model(), "vector": vector_text()}, "prey": args.prey,
           "n": args.n, "fast": args.fast, "ns_per_step": 1e9 * run["wall_s"] / run["steps"],
           "samples_in_share": total, "scalar_share": round(scalar, 4), "windows": rows}
    print(f"{args.prey}, {args.n} engagements, one thread: "
          f"{doc['ns_per_step']:.1f} ns per engagement-step; {total} samples in _share, "
          f"{100 * scalar:.1f} % of them in mostly scalar code")
    for r in rows:
        print(f"{r['offset']:>8} {100 * r['share']:5.1f} %  zmm packed {r['zmm_packed']:3d}  "
              f"scalar sd {r['scalar_sd']:3d}  {', '.join(r['top_ops'])}")
    out = HERE / "results" / "profile_lanes.json"
    out.write_text(json.dumps(doc, indent=2) + "\n")
    print(f"wrote {out}")


if __name__ == "__main__":
    main()
