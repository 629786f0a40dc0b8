"""Write README's run-time table from benchmarks/results/default_path.json.

    python benchmarks/bench_default_path.py     # measures (minutes), writes the JSON
    python scripts/readme_runtimes.py           # rewrites the table between the markers

The table is the only place README states run times; every figure in it comes from the
JSON, with the machine the JSON names.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
BEGIN, END = "<!-- runtimes:begin -->", "<!-- runtimes:end -->"
#: benchmarks/results/ab_*.json (two checkouts' kernel calls) -> what the older one lacked;
#: the older ones (ab_queue.json, ab_vector_stages.json) are in docs/kernels.md
AB = {"ab_prey_amax.json": "before the prey's a_max moved into its vector drift stage"}


def _hm(hours: float) -> str:
    minutes = round(hours * 60)
    return f"{minutes // 60} h {minutes % 60:02d} min" if minutes >= 60 else f"{minutes} min"


def _range(r: dict) -> str:
    """' (k runs: lo to hi)' when the sweep was repeated: this VM drifts +-20 % run to run."""
    if r.get("repeat", 1) < 2:
        return ""
    lo, hi = r["projected_1e6_h_range"]
    return f" ({r['repeat']} runs: {_hm(lo)} to {_hm(hi)})"


def table(doc: dict) -> str:
    m = doc["machine"]
    lines = [
        f"Measured by `benchmarks/bench_default_path.py` on {m['cpu']}, {m['cpus']} vCPUs, "
        f"{m['vector']}; kernels {doc['kernel_id']['lanes']} and {doc['kernel_id']['scalar']}."
        " Whole `stoop sweep --prey jinking` runs (the CLI, Parquet writes and all) of "
        f"{next(iter(doc['sweeps'].values()))['n']:,} engagements on "
        f"{next(iter(doc['sweeps'].values()))['threads']} threads, projected to 10^6 "
        "(the start-up, timed by a 16-engagement sweep, counted once); "
        "load average before / after each run in the last column.",
        "",
        "| path | command | engagements/s | 10^6 jinking | `--dry-run` estimate / live | load |",
        "|---|---|---|---|---|---|",
    ]
    flags = {"lanes fixed step (default)": "`stoop sweep --prey jinking --n 1000000`",
             "lanes --fast": "`... --fast`",
             "scalar fixed step (reference)": "`... --kernel scalar`"}
    for name, r in doc["sweeps"].items():
        d = r["dry_run"]
        lines.append(
            f"| {name} | {flags.get(name, name)} | {r['engagements_per_s']:,.1f} | "
            f"{_hm(r['projected_1e6_h'])}{_range(r)} | {1 / d['estimate_over_live']:.2f} "
            f"(±{d['rel_error_95']:.0%} stated) | {r['load'][0]} / {r['load'][1]} |")
    full = doc.get("full", {})
    if full:  # in the first paragraph: README has no line to spare
        lines[0] += " Whole 10^6 runs, timed: " + "; ".join(
            f"{name} **{int(r['wall_s'] // 60)} min {round(r['wall_s'] % 60):02d} s**"
            + (f" (projected {_hm(r['projected_1e6_h'])})" if "projected_1e6_h" in r else "")
            + f", {r['when'][:10]}, load {r['load'][0]} / {r['load'][1]}"
            for name, r in full.items()) + "."
    c = doc.get("compile", {})
    if c:
        lines += ["", "First run of a checkout (compilation into numba's cache, once per "
                  "checkout and machine) / later runs (loaded): " + "; ".join(
                      f"{k} {v['cold_s']:.0f} s / {v['warm_s']:.1f} s" for k, v in c.items())
                  + "."]
    s = doc.get("scaling")
    if s:
        lines += ["", f"Two threads against one, lanes kernel, {s['engagements']} jinking "
                  f"engagements with `--fast`, median of {s['repeat']}: "
                  f"{s['speedup_2_threads']:.2f}x (load {s['load'][0]} / {s['load'][1]})"
                  + (f"; two independent single-thread processes, each on a fixed half (no "
                     f"shared queue): {s['speedup_2_processes']:.2f}x."
                     if "speedup_2_processes" in s else ".")]
    same_run = []  # the code before, measured beside this one: one paragraph
    base = {name: r["baseline"] for name, r in doc["sweeps"].items() if "baseline" in r}
    if base:
        b0 = next(iter(base.values()))
        same_run.append(f"The code before (commit {b0['commit'][:7]}), its sweeps alternating "
                        "with these in the same run: 10^6 projected " + ", ".join(
                            f"{_hm(b['projected_1e6_h'])} ({name})" for name, b in base.items())
                        + "; this code is " + ", ".join(
                            f"{b['ratio_median']:.2f}x" for b in base.values()) + " as fast.")
    for name, what in AB.items():
        ab = ROOT / "benchmarks" / "results" / name
        if ab.exists():
            q = json.loads(ab.read_text())
            same_run.append(
                f"Against the lanes kernel {what} (`benchmarks/ab_checkouts.py`, the two "
                "checkouts alternating on a sweep's 3 s kernel calls, same strategies, same "
                f"bytes: {q['when'][:10]}), median of {len(q['rounds'])} rounds: "
                f"{q['fixed']['a_over_b_median']:.2f}x at the fixed step, "
                f"{q['fast']['a_over_b_median']:.2f}x with `--fast`.")
    if same_run:
        lines += ["", " ".join(same_run)]
    st = doc.get("stops")
    if st and st.get("killed"):
        lines += ["", f"A stop (SIGTERM at a random moment, {len(st['killed'])} trials that "
                  f"really stopped a sweep, {st['finished_before_the_signal']} finished first) "
                  f"lost at most {st['max_lost_s']:.0f} s of work (median "
                  f"{st['median_lost_s']:.0f} s): the unfinished chunk."]
    return "\n".join(lines)


def main() -> None:
    doc = json.loads((ROOT / "benchmarks" / "results" / "default_path.json").read_text())
    readme = ROOT / "README.md"
    text = readme.read_text()
    if BEGIN not in text or END not in text:
        sys.exit(f"README.md has no {BEGIN} ... {END} markers")
    head, rest = text.split(BEGIN, 1)
    _, tail = rest.split(END, 1)
    readme.write_text(f"{head}{BEGIN}\n{table(doc)}\n{END}{tail}")
    print("README.md: run-time table rewritten")


if __name__ == "__main__":
    main()
