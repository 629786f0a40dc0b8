"""Engagements to a trustworthy optimum: adaptive sampling (stoop sweep --adaptive) vs uniform.

Synthetic part (no kernel, the truth known): on `stoop.analysis.synthetic.CliffSurface`
(P = 0.6 below a cliff at N = 1.15, a 0.9 peak at N = 1.4, 900 m, 400 m) and on the
smooth interior `Surface`, for several seeds, the adaptive rounds (`stoop.adaptive.simulate`,
the same planning code as the CLI) and uniform samples of growing size are fitted with
the analysis GAM. Per design it reports the engagements needed for
(a) the true regret of the fitted optimum, p_max − P(x̂), to reach ≤ 0.01 and
(b) the 95 % interval of max P (the one `stoop analyze` prints) to be narrower than 0.05,
each the first checkpoint from which the criterion holds at every later checkpoint;
the medians over seeds and their ratio uniform / adaptive.

Jinking part (the real kernel, optional `--jinking N`): `configs/baseline-jinking-fast.toml`
as R adaptive rounds of N/R and as one uniform sweep of N, both through `stoop sweep`;
there is no truth, so only the interval width of max P and the optimum are compared.

Jinking criteria (the real kernel, optional `--jinking-reference M`): the same preset on
the lanes kernel through `stoop.kernel.run_batch`, rows cached on disk by their inputs
(`--cache`). A reference uniform sweep of M engagements (its own seed) stands in for the
truth: regret is P_ref(x*_ref) − P_ref(x̂) with its delta-method standard error, and the
reference's split-half regret says how far it resolves one. Per seed: the adaptive rounds
(`stoop.adaptive.simulate`) and a uniform sweep fitted at checkpoints up to
`--jinking-max`; engagements to regret ≤ 0.01 (0.02, 0.03, 0.05) and to an interval < 0.05.
`--jinking-fill PART` only runs (and caches) one part's engagements, e.g. in a second
process.

Writes benchmarks/results/adaptive.json.

Usage: python benchmarks/bench_adaptive.py [--seeds 3] [--round 2000] [--rounds 12]
           [--max-uniform 1000000] [--jinking 0] [--threads 1] [--skip-synthetic]
           [--jinking-reference 100000 --jinking-max 100000 --jinking-seeds 1,2]
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
REGRET = 0.01
WIDTH = 0.05


def synthetic(surface, name: str, seeds: list[int], n_round: int, rounds: int,
              max_uniform: int) -> dict:
    from stoop import adaptive as ad
    from stoop.analysis.dataset import ScenarioData
    from stoop.analysis.regret import first_sustained
    from stoop.config import scenario_from_dict
    from stoop.design import draw

    def outcome(st: np.ndarray, seed: int) -> tuple[np.ndarray, np.ndarray]:
        rng = np.random.default_rng(seed)
        p = surface.probability(st["N"], st["altitude"], st["distance"])
        speed = surface.intercept_speed(st["N"], st["altitude"]) + rng.normal(0, 3, len(st))
        return rng.random(len(st)) < p, speed

    def regret(x: np.ndarray) -> float:
        return float(surface.p_max - surface.probability(*(np.array([v]) for v in x))[0])

    s = ad.AdaptiveSettings(rounds=rounds)
    uni_ns = sorted({n_round * k for k in range(1, rounds + 1)}
                    | {n for n in (40_000, 60_000, 100_000, 150_000, 200_000, 300_000,
                                   500_000, 1_000_000) if n <= max_uniform})
    runs = []
    for seed in seeds:
        t0 = time.perf_counter()
        base = scenario_from_dict({"name": "bench", "n": n_round, "seed": seed})
        ada = [{"n": d.n_rows, "regret": regret(p.x_hat), "ci_width": p.ci_width,
                "agree": p.agree_share, "median_regret": p.regret,
                "converged": p.converged(s)}
               for _, d, p in ad.simulate(base, s, outcome)]
        st = draw(base.ranges, base.design, seed + 10_000, 0, uni_ns[-1])
        catch, speed = outcome(st, seed + 10_000)
        X = np.column_stack([st["N"], st["altitude"], st["distance"]])
        ranges = [base.ranges.N, base.ranges.altitude, base.ranges.distance]
        uni = []
        for m in uni_ns:
            data = ScenarioData({"s": "u"}, X[:m], catch[:m], speed[:m], ranges, "config")
            p = ad.posterior(data, s, seed)
            uni.append({"n": m, "regret": regret(p.x_hat), "ci_width": p.ci_width})
        run = {"seed": seed, "adaptive": ada, "uniform": uni, "wall_s": time.perf_counter() - t0}
        for key, rows in (("adaptive", ada), ("uniform", uni)):
            ns = [r["n"] for r in rows]
            ok = [r["regret"] <= REGRET for r in rows]
            run[f"{key}_needed_regret"] = first_sustained(ns, ok)
            run[f"{key}_needed_width"] = first_sustained(ns, [r["ci_width"] < WIDTH for r in rows])
        runs.append(run)
        print(f"{name} seed {seed}: adaptive regret<= {REGRET} at "
              f"{run['adaptive_needed_regret']}, width< {WIDTH} at {run['adaptive_needed_width']};"
              f" uniform at {run['uniform_needed_regret']} / {run['uniform_needed_width']} "
              f"({run['wall_s']:.0f} s)", flush=True)
    out: dict = {"surface": name, "n_round": n_round, "rounds": rounds,
                 "uniform_checkpoints": uni_ns, "runs": runs}
    for crit in ("regret", "width"):
        a = [r[f"adaptive_needed_{crit}"] for r in runs]
        u = [r[f"uniform_needed_{crit}"] for r in runs]
        # a design that never got there within its checkpoints counts as "more than the last"
        a_med = _median(a, n_round * rounds)
        u_med = _median(u, uni_ns[-1])
        out[f"needed_{crit}"] = {
            "adaptive_median": a_med, "uniform_median": u_med,
            "adaptive_reached": sum(v is not None for v in a),
            "uniform_reached": sum(v is not None for v in u),
            "ratio_uniform_over_adaptive": None if not (a_med and u_med) else u_med / a_med,
        }
    return out


def _median(vals: list[int | None], cap: int) -> float | None:
    """Median with "never" counted above `cap`; None when the median itself is "never"."""
    v = sorted(np.inf if x is None else x for x in vals)
    m = float(np.median(v))
    return None if not np.isfinite(m) else m


def jinking(n: int, rounds: int, threads: int) -> dict:
    """The real kernel at a small scale: adaptive rounds of n/rounds vs uniform n."""
    from stoop import adaptive as ad
    from stoop.config import load_scenario

    cfg = HERE.parent / "configs" / "baseline-jinking-fast.toml"
    out: dict = {"config": cfg.name, "n": n, "rounds": rounds}
    with tempfile.TemporaryDirectory() as tmp:
        runs = {"adaptive": ["--adaptive", "--rounds", str(rounds), "--target-ci", "1e-9",
                             "--n", str(n // rounds)],
                "uniform": ["--n", str(n)]}
        for name, extra in runs.items():
            t0 = time.perf_counter()
            res = Path(tmp) / name
            subprocess.run([sys.executable, "-c", "from stoop.cli import main; main()", "sweep",
                            str(cfg), "--out", str(res), "--quiet", "--threads", str(threads),
                            *extra], check=True, capture_output=True)
            base = load_scenario(cfg, {"out": str(res), "n": n // rounds})
            if name == "adaptive":
                data = ad.rounds_data(base, rounds - 1)
            else:
                from stoop.analysis.dataset import load_scenario as load_rows
                from stoop.store import open_results

                data = load_rows({"scenario": base.name}, open_results(res).files)
            p = ad.posterior(data, ad.AdaptiveSettings(), base.seed)
            out[name] = {"rows": data.n_rows, "optimum": p.x_hat.tolist(), "p": p.p_hat,
                         "ci": list(p.ci), "ci_width": p.ci_width,
                         "argmax_agree": p.agree_share, "median_regret": p.regret,
                         "wall_s": time.perf_counter() - t0}
            print(f"jinking {name}: {out[name]}", flush=True)
    out["width_ratio_uniform_over_adaptive"] = (
        out["uniform"]["ci_width"] / out["adaptive"]["ci_width"]
    )
    return out


# --- the real jinking kernel, engagements to criterion -------------------------------------
#: Regret thresholds reported for the jinking part: the issue's 0.01, and coarser ones in
#: case the reference cannot resolve 0.01 (its own resolution is reported beside them).
JINK_REGRETS = (0.01, 0.02, 0.03, 0.05)
#: Seed of the reference sweep: none of the test designs' seeds (1.., 10 001.., their
#: round seeds) can equal it.
REF_SEED = 777_000_001
#: Engagements per cached kernel call (uniform designs): prefixes are whole chunks.
CACHE_CHUNK = 10_000


class Engine:
    """The jinking-fast preset on the lanes kernel, rows cached on disk by their inputs.

    The preset's file is read, never written: `[run] kernel = "lanes"` is an override of
    the loaded scenario. Rows depend only on (model, seed, strategies) (MODEL §9), so the
    cache is keyed by a hash of the kernel hash, the model and the strategies, and a
    rerun (or a second process filling the same cache) gets the same rows."""

    def __init__(self, cache: Path, threads: int) -> None:
        from stoop.config import load_scenario
        from stoop.fingerprint import kernel_id

        self.cfg = HERE.parent / "configs" / "baseline-jinking-fast.toml"
        self.base = load_scenario(self.cfg, {"kernel": "lanes"})
        self.cache = cache
        self.threads = threads
        self.key = f"{kernel_id('lanes')}:{self.base.config_hash()}"
        cache.mkdir(parents=True, exist_ok=True)
        self.kernel_s = 0.0
        self.engagements = 0

    def outcome(self, st: np.ndarray, seed: int) -> tuple[np.ndarray, np.ndarray]:
        """(catch, falcon speed at closest approach) of strategies `st` under `seed`."""
        import hashlib

        from stoop.codes import OUTCOME_CODES
        from stoop.kernel import run_batch

        h = hashlib.sha256(f"{self.key}:{seed}".encode() + st.tobytes()).hexdigest()[:32]
        path = self.cache / f"{h}.npz"
        if path.exists():
            z = np.load(path)
            return z["catch"], z["speed"]
        t0 = time.perf_counter()
        res = run_batch(self.base.model, st, seed, threads=self.threads, kernel="lanes")
        self.kernel_s += time.perf_counter() - t0
        self.engagements += len(st)
        if np.any(res["outcome"] == OUTCOME_CODES["error"]):
            raise RuntimeError(f"error rows in a jinking batch (seed {seed})")
        catch = res["outcome"] == OUTCOME_CODES["catch"]
        speed = res["falcon_speed_at_min"].astype(float)
        tmp = path.with_suffix(".tmp.npz")
        np.savez(tmp, catch=catch, speed=speed)
        tmp.replace(path)  # atomic: a second process never reads half a file
        return catch, speed

    def uniform(self, seed: int, n: int):
        """The first n engagements of the preset's own (uniform) design under `seed`."""
        from stoop.design import draw

        b = self.base
        parts, step = [], min(CACHE_CHUNK, n)
        for start in range(0, n, step):
            st = draw(b.ranges, b.design, seed, start, start + step)
            parts.append((st, *self.outcome(st, seed)))
        st = np.concatenate([p[0] for p in parts])[:n]
        X = np.column_stack([st["N"], st["altitude"], st["distance"]])
        catch = np.concatenate([p[1] for p in parts])[:n]
        speed = np.concatenate([p[2] for p in parts])[:n]
        return X, catch, speed

    def data(self, X, catch, speed, label: str):
        from stoop.analysis.dataset import ScenarioData

        b = self.base
        ranges = [b.ranges.N, b.ranges.altitude, b.ranges.distance]
        return ScenarioData({"s": label}, X, catch, speed, ranges, "config")


def jinking_criteria(eng: Engine, ref_n: int, max_uniform: int, seeds: list[int],
                     n_round: int, rounds: int, fill: str | None) -> dict:
    """Engagements to (a) regret ≤ δ under the reference and (b) max-P interval < 0.05."""
    from stoop import adaptive as ad
    from stoop.analysis.gam import single_threaded_blas
    from stoop.analysis.optima import fit_surface
    from stoop.analysis.regret import ReferenceFit, first_sustained, grid_optimum

    s = ad.AdaptiveSettings(rounds=rounds)
    t0 = time.perf_counter()
    if fill in (None, "reference"):
        Xr, cr, vr = eng.uniform(REF_SEED, ref_n)
    if fill == "reference":
        return {}
    if fill in (None, "adaptive"):
        ada_runs = {}
        for seed in seeds:
            base = dataclasses.replace(eng.base, n=n_round, seed=seed)
            ada_runs[seed] = [(d, p) for _, d, p in ad.simulate(base, s, eng.outcome)]
            print(f"jinking adaptive seed {seed}: {len(ada_runs[seed])} rounds, "
                  f"{eng.engagements} engagements run", flush=True)
    if fill in (None, "uniform"):
        for seed in seeds:
            eng.uniform(seed + 10_000, max_uniform)
            print(f"jinking uniform seed {seed}: {eng.engagements} run", flush=True)
    if fill is not None:
        return {}

    # the reference: its fit, its own interval and how far it resolves a regret
    with single_threaded_blas():
        ref = ReferenceFit(fit_surface(eng.data(Xr, cr, vr, "ref"), s.analysis))
        h = ref_n // 2
        halves = [ReferenceFit(fit_surface(eng.data(Xr[sl], cr[sl], vr[sl], "half"), s.analysis))
                  for sl in (slice(0, h), slice(h, ref_n))]
    split = [halves[1].regret(halves[0].opt["optimum"]), halves[0].regret(halves[1].opt["optimum"])]
    out: dict = {
        "config": eng.cfg.name, "kernel": "lanes", "reference": {
            "n": ref_n, "seed": REF_SEED, "catch_rate": float(cr.mean()),
            "optimum": ref.opt["optimum"], "p": ref.opt["p"], "ci": ref.opt["ci"],
            "ci_width": ref.opt["ci_width"],
            "halves": [{"optimum": x.opt["optimum"], "p": x.opt["p"], "ci": x.opt["ci"]}
                       for x in halves],
            "split_half_regret": [{"regret": r, "se": e} for r, e in split]},
        "n_round": n_round, "rounds": rounds, "regret_thresholds": list(JINK_REGRETS),
        "width": WIDTH, "runs": [],
    }
    print(f"jinking reference {ref_n}: optimum {ref.opt['optimum']} P {ref.opt['p']:.3f} "
          f"{ref.opt['ci']}; split-half regrets {split}", flush=True)

    def score(d) -> dict:
        with single_threaded_blas():
            o = grid_optimum(fit_surface(d, s.analysis))
        r, se = ref.regret(np.array(o["optimum"]))
        return {"n": d.n_rows, "optimum": o["optimum"], "p": o["p"], "ci": o["ci"],
                "ci_width": o["ci_width"], "regret": r, "regret_se": se}

    uni_ns = sorted({n_round * k for k in range(1, rounds + 1)}
                    | {n for n in (30_000, 40_000, 60_000, 80_000, 100_000, 150_000,
                                   200_000)} | {max_uniform})
    uni_ns = [n for n in uni_ns if n <= max_uniform]
    for seed in seeds:
        base = dataclasses.replace(eng.base, n=n_round, seed=seed)
        ada = []
        for _, d, p in ad.simulate(base, s, eng.outcome):
            row = score(d)
            row.update({"converged": p.converged(s), "median_regret": p.regret,
                        "agree": p.agree_share})
            ada.append(row)
        X, c, v = eng.uniform(seed + 10_000, max_uniform)
        uni = [score(eng.data(X[:m], c[:m], v[:m], "u")) for m in uni_ns]
        run = {
            "seed": seed,
            "uniform_seed": seed + 10_000,
            "adaptive": ada,
            "uniform": uni,
            "adaptive_stops_at": next((r["n"] for r in ada if r["converged"]), None),
        }
        for key, rows in (("adaptive", ada), ("uniform", uni)):
            ns = [r["n"] for r in rows]
            for dl in JINK_REGRETS:
                ok = [r["regret"] <= dl for r in rows]
                run[f"{key}_needed_regret_{dl}"] = first_sustained(ns, ok)
            run[f"{key}_needed_width"] = first_sustained(ns, [r["ci_width"] < WIDTH for r in rows])
        out["runs"].append(run)
        print(f"jinking seed {seed}: " + ", ".join(
            f"{k}={v}" for k, v in run.items() if "needed" in k or k == "adaptive_stops_at"),
            flush=True)
    for crit in [f"regret_{dl}" for dl in JINK_REGRETS] + ["width"]:
        a = [r[f"adaptive_needed_{crit}"] for r in out["runs"]]
        u = [r[f"uniform_needed_{crit}"] for r in out["runs"]]
        a_med, u_med = _median(a, n_round * rounds), _median(u, uni_ns[-1])
        out[f"needed_{crit}"] = {
            "adaptive_median": a_med, "uniform_median": u_med,
            "adaptive_max_n": n_round * rounds, "uniform_max_n": uni_ns[-1],
            "adaptive_reached": sum(x is not None for x in a),
            "uniform_reached": sum(x is not None for x in u),
            # a median "never" is reported as "> max n": then the ratio is a bound
            "ratio_uniform_over_adaptive": None if not (a_med and u_med) else u_med / a_med,
            "ratio_bound": (f"> {uni_ns[-1] / a_med:.1f}" if (a_med and not u_med) else None),
        }
    out["uniform_checkpoints"] = uni_ns
    out["wall_s"] = time.perf_counter() - t0
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", type=int, default=3)
    ap.add_argument("--round", type=int, default=2000)
    ap.add_argument("--rounds", type=int, default=12)
    ap.add_argument("--max-uniform", type=int, default=1_000_000)
    ap.add_argument(
        "--skip-synthetic",
        action="store_true",
        help="keep the synthetic results already in adaptive.json",
    )
    ap.add_argument(
        "--jinking",
        type=int,
        default=0,
        help="interval widths only, engagements per design (0: skip)",
    )
    ap.add_argument("--jinking-rounds", type=int, default=3)
    ap.add_argument("--jinking-reference", type=int, default=0,
                    help="engagements to criterion on the real kernel: the reference's size"
                         " (0: skip)")
    ap.add_argument("--jinking-max", type=int, default=100_000, help="largest uniform n")
    ap.add_argument("--jinking-round", type=int, default=2000)
    ap.add_argument("--jinking-adaptive-rounds", type=int, default=12)
    ap.add_argument("--jinking-seeds", type=str, default="1,2,3", help="comma-separated")
    ap.add_argument(
        "--jinking-fill",
        choices=("reference", "adaptive", "uniform"),
        help="only run (and cache) that part's engagements, write nothing",
    )
    ap.add_argument(
        "--cache",
        type=Path,
        default=Path(tempfile.gettempdir()) / "stoop-bench-adaptive",
        help="kernel rows cached by their inputs (safe to share, to delete)",
    )
    ap.add_argument("--threads", type=int, default=1)
    a = ap.parse_args()

    sys.path.insert(0, str(HERE))
    from bench_kernel import machine

    from stoop.analysis.synthetic import CliffSurface, Surface

    path = HERE / "results" / "adaptive.json"
    if a.jinking_fill:
        eng = Engine(a.cache, a.threads)
        jinking_criteria(eng, a.jinking_reference, a.jinking_max,
                         [int(x) for x in a.jinking_seeds.split(",")], a.jinking_round,
                         a.jinking_adaptive_rounds, a.jinking_fill)
        print(f"filled {a.jinking_fill}: {eng.engagements} engagements in {eng.kernel_s:.0f} s")
        return
    t0 = time.perf_counter()
    load0 = _load()
    seeds = list(range(1, a.seeds + 1))
    old = json.loads(path.read_text()) if path.exists() else {}
    doc: dict = {
        "machine": machine(),
        "load_before": load0,
        "criteria": {
            "regret": REGRET,
            "ci_width": WIDTH,
            "needed": "first checkpoint from which the criterion holds at every later one",
        },
    }
    if a.skip_synthetic:
        doc["synthetic"] = old.get("synthetic")
        doc["synthetic_run"] = old.get(
            "synthetic_run",
            {
                "machine": old.get("machine"),
                "load_before": old.get("load_before"),
                "load_after": old.get("load_after"),
                "wall_s": old.get("wall_s"),
            },
        )
    else:
        doc["synthetic"] = [
            synthetic(CliffSurface(), "CliffSurface", seeds, a.round, a.rounds, a.max_uniform),
            synthetic(Surface(), "Surface", seeds, a.round, a.rounds, a.max_uniform),
        ]
    if a.jinking:
        doc["jinking"] = jinking(a.jinking, a.jinking_rounds, a.threads)
    elif "jinking" in old:
        doc["jinking"] = old["jinking"]
    if a.jinking_reference:
        eng = Engine(a.cache, a.threads)
        doc["jinking_criteria"] = jinking_criteria(
            eng, a.jinking_reference, a.jinking_max, [int(x) for x in a.jinking_seeds.split(",")],
            a.jinking_round, a.jinking_adaptive_rounds, None)
        doc["jinking_criteria"]["kernel_s_this_run"] = eng.kernel_s
        doc["jinking_criteria"]["engagements_run_this_run"] = eng.engagements
    elif "jinking_criteria" in old:
        doc["jinking_criteria"] = old["jinking_criteria"]
    doc["load_after"] = _load()
    doc["wall_s"] = time.perf_counter() - t0
    path.write_text(json.dumps(doc, indent=2, default=float) + "\n")
    for s in doc["synthetic"] or []:
        for crit in ("regret", "width"):
            print(s["surface"], crit, s[f"needed_{crit}"])
    for k, v in (doc.get("jinking_criteria") or {}).items():
        if k.startswith("needed_"):
            print("jinking", k, v)
    print(f"wrote {path}")


def _load() -> list[float]:
    import os

    return [round(x, 2) for x in os.getloadavg()]


if __name__ == "__main__":
    main()
