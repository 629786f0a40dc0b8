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

Writes benchmarks/results/adaptive.json.

Usage: python benchmarks/bench_adaptive.py [--seeds 3] [--round 2000] [--rounds 12]
           [--max-uniform 1000000] [--jinking 0] [--threads 1]
"""

from __future__ import annotations

import argparse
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


def needed(ns: list[int], ok: list[bool]) -> int | None:
    """The first n from which `ok` holds at every later checkpoint (None: never)."""
    out = None
    for n, good in zip(ns, ok, strict=True):
        if good and out is None:
            out = n
        elif not good:
            out = None
    return out


def synthetic(surface, name: str, seeds: list[int], n_round: int, rounds: int,
              max_uniform: int) -> dict:  # fmt: skip
    from stoop import adaptive as ad
    from stoop.analysis.dataset import ScenarioData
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
                                   500_000, 1_000_000) if n <= max_uniform})  # fmt: skip
    runs = []
    for seed in seeds:
        t0 = time.perf_counter()
        base = scenario_from_dict({"name": "bench", "n": n_round, "seed": seed})
        ada = [{"n": d.n_rows, "regret": regret(p.x_hat), "ci_width": p.ci_width,
                "agree": p.agree_share, "median_regret": p.regret,
                "converged": p.converged(s)}
               for _, d, p in ad.simulate(base, s, outcome)]  # fmt: skip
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
            run[f"{key}_needed_regret"] = needed(ns, [r["regret"] <= REGRET for r in rows])
            run[f"{key}_needed_width"] = needed(ns, [r["ci_width"] < WIDTH for r in rows])
        runs.append(run)
        print(f"{name} seed {seed}: adaptive regret<= {REGRET} at "
              f"{run['adaptive_needed_regret']}, width< {WIDTH} at {run['adaptive_needed_width']};"
              f" uniform at {run['uniform_needed_regret']} / {run['uniform_needed_width']} "
              f"({run['wall_s']:.0f} s)", flush=True)  # fmt: skip
    out: dict = {"surface": name, "n_round": n_round, "rounds": rounds,
                 "uniform_checkpoints": uni_ns, "runs": runs}  # fmt: skip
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
        }  # fmt: skip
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
                "uniform": ["--n", str(n)]}  # fmt: skip
        for name, extra in runs.items():
            t0 = time.perf_counter()
            res = Path(tmp) / name
            subprocess.run([sys.executable, "-c", "from stoop.cli import main; main()", "sweep",
                            str(cfg), "--out", str(res), "--quiet", "--threads", str(threads),
                            *extra], check=True, capture_output=True)  # fmt: skip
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
                         "wall_s": time.perf_counter() - t0}  # fmt: skip
            print(f"jinking {name}: {out[name]}", flush=True)
    out["width_ratio_uniform_over_adaptive"] = (
        out["uniform"]["ci_width"] / out["adaptive"]["ci_width"])
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", type=int, default=3)
    ap.add_argument("--round", type=int, default=2000)
    ap.add_argument("--rounds", type=int, default=12)
    ap.add_argument("--max-uniform", type=int, default=1_000_000)
    ap.add_argument("--jinking", type=int, default=0, help="engagements per design (0: skip)")
    ap.add_argument("--jinking-rounds", type=int, default=3)
    ap.add_argument("--threads", type=int, default=1)
    a = ap.parse_args()

    sys.path.insert(0, str(HERE))
    from bench_kernel import machine

    from stoop.analysis.synthetic import CliffSurface, Surface

    t0 = time.perf_counter()
    load0 = _load()
    seeds = list(range(1, a.seeds + 1))
    doc: dict = {"machine": machine(), "load_before": load0, "criteria": {
        "regret": REGRET, "ci_width": WIDTH,
        "needed": "first checkpoint from which the criterion holds at every later one"}}
    doc["synthetic"] = [
        synthetic(CliffSurface(), "CliffSurface", seeds, a.round, a.rounds, a.max_uniform),
        synthetic(Surface(), "Surface", seeds, a.round, a.rounds, a.max_uniform),
    ]
    if a.jinking:
        doc["jinking"] = jinking(a.jinking, a.jinking_rounds, a.threads)
    doc["load_after"] = _load()
    doc["wall_s"] = time.perf_counter() - t0
    path = HERE / "results" / "adaptive.json"
    path.write_text(json.dumps(doc, indent=2, default=float) + "\n")
    for s in doc["synthetic"]:
        for crit in ("regret", "width"):
            print(s["surface"], crit, s[f"needed_{crit}"])
    print(f"wrote {path}")


def _load() -> list[float]:
    import os

    return [round(x, 2) for x in os.getloadavg()]


if __name__ == "__main__":
    main()
