"""Engagements to a trustworthy optimum, adaptive vs uniform, against a real reference.

The reference is a finished large uniform sweep (issue 23: the 10⁶ jinking baseline of
`stoop reproduce --fast --scale 1000000`), given by its results directory. Its GAM, fitted
as `stoop analyze` fits it, is P_ref; the regret of an estimated optimum x̂ is

    regret(x̂) = P_ref(x*_ref) − P_ref(x̂),

with x*_ref the reference's own optimum (and its delta-method standard error under the
reference's posterior). How far the reference itself resolves a regret is its split-half
regret: the regret of one half's optimum under the other half's fit (deterministic halves).

Designs, on the reference's own model, kernel and step (read from its directory's
`_scenario.json`), per seed:

* adaptive: `stoop.adaptive.simulate`, the planning code `stoop sweep --adaptive` runs
  (rounds of `--round` engagements, up to `--rounds` rounds), fitted after every round;
* uniform: the config's own design under another seed, fitted at checkpoints up to
  `--max-uniform`.

Per design: the engagements needed for (a) regret ≤ `--regret` (0.01), (b) a 95 % interval
of max P narrower than `--width` (0.05), and (c) both at once, each the first checkpoint
from which the criterion holds at every later one (stoop.analysis.regret.first_sustained);
medians over seeds and the ratio uniform / adaptive. Kernel rows are cached on disk by
their inputs (`--cache`), so a stopped run resumes. Writes the section ``against_reference`` of
benchmarks/results/adaptive.json (the file's other sections, benchmarks/bench_adaptive.py's,
are kept) and prints a table.

    python scripts/adaptive_vs_uniform.py /work/repro23 [--name baseline-jinking]
        [--seeds 1,2,3] [--round 2000] [--rounds 12] [--max-uniform 200000] [--threads 2]
"""

from __future__ import annotations

import argparse
import dataclasses
import hashlib
import json
import sys
import time
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from stoop import adaptive as ad  # noqa: E402
from stoop.analysis.dataset import ScenarioData  # noqa: E402
from stoop.analysis.dataset import load_scenario as load_rows  # noqa: E402
from stoop.analysis.gam import single_threaded_blas  # noqa: E402
from stoop.analysis.optima import Settings, fit_surface  # noqa: E402
from stoop.analysis.regret import ReferenceFit, first_sustained, grid_optimum  # noqa: E402
from stoop.codes import CATCH, ERROR  # noqa: E402
from stoop.config import Scenario, load_scenario  # noqa: E402
from stoop.design import draw  # noqa: E402
from stoop.fingerprint import kernel_id  # noqa: E402
from stoop.reproduce.markdown import machine_info  # noqa: E402
from stoop.store import open_results  # noqa: E402

OUT = ROOT / "benchmarks" / "results" / "adaptive.json"
SECTION = "against_reference"
#: Seed offset of the uniform designs (the adaptive rounds use stoop.adaptive.round_seed).
UNIFORM_SEED_OFFSET = 10_000
#: Uniform checkpoints (those up to --max-uniform are used, plus the round sizes).
CHECKPOINTS = (4_000, 8_000, 12_000, 16_000, 20_000, 30_000, 40_000, 60_000, 80_000,
               100_000, 150_000, 200_000, 300_000, 500_000, 1_000_000)
#: Engagements per cached kernel call of a uniform design.
BLOCK = 10_000


def median_needed(vals: Sequence[int | None]) -> float | None:
    """Median over seeds, "never" counted as more than any n; None when that is the median."""
    m = float(np.median(sorted(np.inf if v is None else v for v in vals)))
    return m if np.isfinite(m) else None


def open_reference(root: Path, name: str, config: Path | None,
                   overrides: dict[str, Any]) -> tuple[Scenario, ScenarioData, dict]:
    """The reference's scenario, rows and identity.

    The scenario is `config` (default configs/<name>.toml) with the run keys and the step
    the directory records, plus `overrides`; it must have the directory's config hash, so
    the designs below run exactly the reference's model, kernel and step.
    """
    res = open_results(root / f"scenario={name}")
    if len(res.scenarios) != 1:
        raise SystemExit(f"{root}: {len(res.scenarios)} scenario directories named {name}")
    ident = res.scenarios[0].identity
    cfg, run = ident["config"], ident["config"]["run"]
    ov: dict[str, Any] = {k: run[k] for k in ("n", "chunk", "seed", "out")}
    ov["kernel"] = run.get("kernel", "scalar")  # a config without the key: scalar
    for k in ("dt_far", "switch_distance"):
        if cfg["integration"].get(k) is not None:
            ov[f"integration.{k}"] = cfg["integration"][k]
    ov.update(overrides)
    sc = load_scenario(config or ROOT / "configs" / f"{name}.toml", ov)
    if sc.config_hash() != ident["config_hash"]:
        raise SystemExit(f"{root}: {name} was not run from {config or f'configs/{name}.toml'} "
                         "with these overrides (config hashes differ); pass --config/--set")
    return sc, load_rows({"scenario": name}, res.files), ident


class Engine:
    """The reference's model on its kernel, rows cached on disk by their inputs."""

    def __init__(self, sc: Scenario, cache: Path, threads: int | None) -> None:
        self.sc, self.cache, self.threads = sc, cache, threads
        self.key = f"{kernel_id(sc.kernel)}:{sc.config_hash()}"
        cache.mkdir(parents=True, exist_ok=True)
        self.engagements = 0
        self.kernel_s = 0.0

    def outcome(self, st: np.ndarray, seed: int) -> tuple[np.ndarray, np.ndarray]:
        """(catch, falcon speed at closest approach) of strategies `st` under `seed`."""
        from stoop.kernel import run_batch

        h = hashlib.sha256(f"{self.key}:{seed}".encode() + st.tobytes()).hexdigest()[:32]
        path = self.cache / f"{h}.npz"
        if path.exists():
            z = np.load(path)
            return z["catch"], z["speed"]
        t0 = time.perf_counter()
        res = run_batch(self.sc.model, st, seed, threads=self.threads, kernel=self.sc.kernel)
        self.kernel_s += time.perf_counter() - t0
        self.engagements += len(st)
        if np.any(res["outcome"] == ERROR):
            raise RuntimeError(f"error rows in a batch (seed {seed})")
        catch = res["outcome"] == CATCH
        speed = res["falcon_speed_at_min"].astype(float)
        tmp = path.with_name(path.stem + ".tmp.npz")
        np.savez(tmp, catch=catch, speed=speed)
        tmp.replace(path)  # atomic: a second process never reads half a file
        return catch, speed

    def uniform(self, seed: int, n: int) -> ScenarioData:
        """The first n engagements of the config's own design under `seed`."""
        b = self.sc
        parts = []
        for start in range(0, n, BLOCK):
            st = draw(b.ranges, b.design, seed, start, min(start + BLOCK, n))
            parts.append((st, *self.outcome(st, seed)))
        st = np.concatenate([p[0] for p in parts])
        X = np.column_stack([st["N"], st["altitude"], st["distance"]]).astype(float)
        return self.data(X, np.concatenate([p[1] for p in parts]),
                         np.concatenate([p[2] for p in parts]))

    def data(self, X: np.ndarray, catch: np.ndarray, speed: np.ndarray) -> ScenarioData:
        b = self.sc
        ranges = [b.ranges.N, b.ranges.altitude, b.ranges.distance]
        return ScenarioData({"scenario": b.name}, X, catch, speed, ranges, "config")


def _subset(d: ScenarioData, idx: np.ndarray) -> ScenarioData:
    return dataclasses.replace(d, X=d.X[idx], catch=d.catch[idx],
                               speed=None if d.speed is None else d.speed[idx], warnings=[])


def run(args: argparse.Namespace) -> dict:
    t0 = time.perf_counter()
    sc, rows, ident = open_reference(args.reference, args.name, args.config,
                                     dict(args.set or []))
    settings = Settings(bins=args.bins, n_splines=args.splines)
    s = ad.AdaptiveSettings(rounds=args.rounds, analysis=settings)
    with single_threaded_blas():
        ref = ReferenceFit(fit_surface(rows, settings))
        perm = np.random.default_rng(args.split_seed).permutation(rows.n_rows)
        h = rows.n_rows // 2
        halves = [ReferenceFit(fit_surface(_subset(rows, np.sort(ix)), settings))
                  for ix in (perm[:h], perm[h:])]
    split = [halves[1].regret(halves[0].opt["optimum"]),
             halves[0].regret(halves[1].opt["optimum"])]
    eng = Engine(sc, args.cache, args.threads)
    doc: dict = {
        "reference": {
            "directory": str(args.reference), "scenario": args.name, "rows": rows.n_rows,
            "seed": sc.seed, "kernel": sc.kernel, "kernel_id": ident.get("kernel_id"),
            "config_hash": ident.get("config_hash"),
            "step": {k: ident["config"]["integration"].get(k)
                     for k in ("dt", "dt_far", "switch_distance")},
            "catch_rate": float(rows.catch.mean()), "optimum": ref.opt["optimum"],
            "p": ref.opt["p"], "ci": ref.opt["ci"], "ci_width": ref.opt["ci_width"],
            "split_seed": args.split_seed,
            "halves": [{"optimum": x.opt["optimum"], "p": x.opt["p"], "ci": x.opt["ci"]}
                       for x in halves],
            "split_half_regret": [{"regret": r, "se": e} for r, e in split],
        },
        "criteria": {"regret": args.regret, "ci_width": args.width,
                     "needed": "first checkpoint from which the criterion holds at every "
                               "later one"},
        "adaptive": {"round": args.round, "rounds": args.rounds,
                     "design": "stoop.adaptive.simulate (the planning of stoop sweep "
                               "--adaptive), the reference's model, kernel and step"},
        "settings": dataclasses.asdict(settings), "runs": [],
    }

    def score(d: ScenarioData) -> dict:
        with single_threaded_blas():
            o = grid_optimum(fit_surface(d, settings))
        r, se = ref.regret(o["optimum"])
        return {"n": d.n_rows, "optimum": o["optimum"], "p": o["p"], "ci": o["ci"],
                "ci_width": o["ci_width"], "regret": r, "regret_se": se}

    uni_ns = sorted({n for n in (*CHECKPOINTS, *args.checkpoints) if n <= args.max_uniform}
                    | {args.round * k for k in range(1, args.rounds + 1)
                       if args.round * k <= args.max_uniform} | {args.max_uniform})
    for seed in args.seeds:
        base = dataclasses.replace(sc, n=args.round, seed=seed)
        ada = [score(d) for _, d, _ in ad.simulate(base, s, eng.outcome)]
        full = eng.uniform(seed + UNIFORM_SEED_OFFSET, args.max_uniform)
        uni = [score(_subset(full, np.arange(m))) for m in uni_ns]
        run_doc: dict = {"seed": seed, "uniform_seed": seed + UNIFORM_SEED_OFFSET,
                         "adaptive": ada, "uniform": uni}
        for key, pts in (("adaptive", ada), ("uniform", uni)):
            ns = [p["n"] for p in pts]
            reg = [p["regret"] <= args.regret for p in pts]
            wid = [p["ci_width"] < args.width for p in pts]
            run_doc[f"{key}_needed"] = {
                "regret": first_sustained(ns, reg), "width": first_sustained(ns, wid),
                "both": first_sustained(ns, [a and b for a, b in zip(reg, wid, strict=True)])}
        doc["runs"].append(run_doc)
        print(f"seed {seed}: adaptive {run_doc['adaptive_needed']}, uniform "
              f"{run_doc['uniform_needed']}", flush=True)
    doc["needed"] = {}
    for crit in ("regret", "width", "both"):
        a = median_needed([r["adaptive_needed"][crit] for r in doc["runs"]])
        u = median_needed([r["uniform_needed"][crit] for r in doc["runs"]])
        doc["needed"][crit] = {
            "adaptive_median": a, "uniform_median": u,
            "adaptive_max_n": args.round * args.rounds, "uniform_max_n": uni_ns[-1],
            "ratio_uniform_over_adaptive": None if not (a and u) else u / a,
            "ratio_bound": f"> {uni_ns[-1] / a:.1f}" if a and not u else None,
        }
    doc["uniform_checkpoints"] = uni_ns
    doc["machine"] = machine_info()
    doc["engagements_run"] = eng.engagements
    doc["kernel_s"] = eng.kernel_s
    doc["wall_s"] = time.perf_counter() - t0
    return doc


def table(doc: dict) -> str:
    """The figures as a markdown table."""
    r = doc["reference"]
    sh = ", ".join(f"{x['regret']:.3f} ± {x['se']:.3f}" for x in r["split_half_regret"])
    lines = [f"Reference: {r['scenario']} in {r['directory']} ({r['rows']:,} rows, kernel "
             f"{r['kernel_id']}), optimum N {r['optimum'][0]:.2f}, altitude "
             f"{r['optimum'][1]:.0f} m, distance {r['optimum'][2]:.0f} m, P {r['p']:.3f} "
             f"[{r['ci'][0]:.3f}, {r['ci'][1]:.3f}]; split-half regrets {sh}.", "",
             "| criterion | adaptive (median; per seed) | uniform (median; per seed) "
             "| uniform / adaptive |", "|---|---|---|---|"]

    def cell(med, vals, cap) -> str:
        per = ", ".join("never" if v is None else f"{v:,}" for v in vals)
        m = f"> {cap:,}" if med is None else f"{med:,.0f}"
        return f"{m} ({per})"

    names = {"regret": f"regret ≤ {doc['criteria']['regret']:g}",
             "width": f"interval of max P < {doc['criteria']['ci_width']:g}",
             "both": "both"}
    for crit, nd in doc["needed"].items():
        a = [x["adaptive_needed"][crit] for x in doc["runs"]]
        u = [x["uniform_needed"][crit] for x in doc["runs"]]
        ratio = (f"{nd['ratio_uniform_over_adaptive']:.1f}x" if nd["ratio_uniform_over_adaptive"]
                 else nd["ratio_bound"] or "—")
        lines.append(f"| {names[crit]} | {cell(nd['adaptive_median'], a, nd['adaptive_max_n'])}"
                     f" | {cell(nd['uniform_median'], u, nd['uniform_max_n'])} | {ratio} |")
    return "\n".join(lines)


def _kv(text: str) -> tuple[str, Any]:
    import tomllib

    key, _, value = text.partition("=")
    return key.strip(), tomllib.loads(f"v = {value}")["v"]


def parse(argv: Sequence[str] | None = None) -> argparse.Namespace:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("reference", type=Path, help="results directory holding the reference")
    ap.add_argument("--name", default="baseline-jinking", help="the reference's scenario name")
    ap.add_argument("--config", type=Path, default=None,
                    help="its config file (default configs/NAME.toml)")
    ap.add_argument("--set", action="append", type=_kv, metavar="KEY=VALUE",
                    help="a config override the reference was run with (tests)")
    ap.add_argument("--seeds", type=lambda t: [int(x) for x in t.split(",")], default=[1, 2, 3])
    ap.add_argument("--round", type=int, default=2000, help="engagements per adaptive round")
    ap.add_argument("--rounds", type=int, default=12)
    ap.add_argument("--max-uniform", type=int, default=200_000)
    ap.add_argument("--checkpoints", type=lambda t: [int(x) for x in t.split(",")],
                    default=[], help="extra uniform checkpoints, comma-separated")
    ap.add_argument("--regret", type=float, default=0.01)
    ap.add_argument("--width", type=float, default=0.05)
    ap.add_argument("--split-seed", type=int, default=20180423)
    ap.add_argument("--bins", type=int, default=Settings().bins)
    ap.add_argument("--splines", type=int, default=Settings().n_splines)
    ap.add_argument("--threads", type=int, default=None)
    ap.add_argument("--cache", type=Path, default=Path("/tmp/stoop-adaptive-vs-uniform"),
                    help="kernel rows cached by their inputs (safe to share or delete)")
    ap.add_argument("--json", type=Path, default=OUT, help="the JSON file to update")
    return ap.parse_args(argv)


def main(argv: Sequence[str] | None = None) -> dict:
    args = parse(argv)
    doc = run(args)
    old = json.loads(args.json.read_text()) if args.json.exists() else {}
    old[SECTION] = doc
    args.json.parent.mkdir(parents=True, exist_ok=True)
    args.json.write_text(json.dumps(old, indent=1, default=float, allow_nan=True) + "\n")
    print(table(doc))
    print(f"wrote section {SECTION!r} of {args.json}")
    return doc


if __name__ == "__main__":
    main()
