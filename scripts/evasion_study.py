"""The evasion study: does the stoop still pay against a prey that sees the falcon coming?

    python scripts/evasion_study.py --out results/evasion            # the full scale
    python scripts/evasion_study.py --out results/evasion --scale 0.05 --azimuths 120
    python scripts/evasion_study.py --out results/evasion --report   # tables and plots only
    python scripts/evasion_study.py --out results/evasion --skip-sweeps  # profiles only

Three parts, for jinking prey under each tactic of `[prey] evasion` (docs/model.md §7.1),
all on the fast path (`--fast`: dt_far = 1 ms beyond 50 m, moved out ahead of the
detection distance, docs/model.md §2) and the default kernel:

1. **Table 1 under evasion**: the paper's jinking optimisation (configs/baseline-jinking.toml,
   uniform strategies over its box) for each tactic at detection distances `DISTANCES`
   (20, 50, 100 m) and for the paper's prey (`evasion = "none"`), fitted as `stoop
   analyze` fits it: the optimum (N*, altitude*, distance*, max P with its 95 % interval)
   and the near-optimal region. 10^5 engagements per sweep at scale 1 (`--scale`).
2. **Catch against detection distance** at the paper's optimum (Table 1: N 2.8, 1500 m,
   641 m): direct runs from `--azimuths` evenly spaced azimuths (engagement index =
   azimuth number, so every tactic and distance meets the same prey and the same jinks
   until detection) for each tactic at `PROFILE_D`.
   And catch success against N (`PROFILE_N`) at the same geometry for each tactic at
   100 m: whether the falcon's best N moves, by direct runs rather than a fit.
3. **Summary**: the prey's best tactic at each distance (the one that leaves the falcon the
   lowest max P), and whether the falcon's best N or altitude moves (the paper's prey's
   optimum inside the evasive prey's near-optimal region, and the regions' N ranges).

Resumable and reproducible: the sweeps run chunk by chunk through `Sweep` (round robin, so
an interrupted run leaves every sweep about the same fraction done; a rerun finishes
them), each profile block is one JSON file, accepted on a rerun only under the same
kernel identity (or one proven equivalent) and config hash. `--report` (also after every
run) writes RESULTS.md, results.json and the plots under --out and, with --docs DIR, the
plots and RESULTS.md there too (docs/evasion/).
"""

from __future__ import annotations

import argparse
import json
import math
import signal
import sys
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from stoop.compat import equivalent  # noqa: E402
from stoop.config import Scenario, fast_scenario, load_scenario  # noqa: E402
from stoop.fingerprint import kernel_id  # noqa: E402
from stoop.kernel import run_batch  # noqa: E402
from stoop.machine import describe  # noqa: E402
from stoop.paper import TABLE1  # noqa: E402
from stoop.reproduce.table1 import support_verdict  # noqa: E402
from stoop.sampling import strategies_from_arrays  # noqa: E402
from stoop.stats import wilson  # noqa: E402
from stoop.store import write_json_atomic  # noqa: E402

TACTICS = ("break", "dive", "gambit")
#: Detection distances of the Table 1 sweeps (m).
DISTANCES = (20.0, 50.0, 100.0)
#: Detection distances of the profiles at the paper's optimum (m).
PROFILE_D = (5.0, 10.0, 20.0, 30.0, 50.0, 75.0, 100.0, 150.0)
#: Engagements per sweep at scale 1 (the issue's 10^5).
SWEEP_N = 100_000
BASE = ROOT / "configs" / "baseline-jinking.toml"
OPT = TABLE1["jinking"]
OPT_N, OPT_H, OPT_D = float(OPT["N"]), float(OPT["altitude"]), float(OPT["distance"])


@dataclass(frozen=True)
class Condition:
    """One prey: a tactic ("none": the paper's) at a detection distance (m)."""

    tactic: str
    detect: float = 0.0

    @property
    def name(self) -> str:
        return "none" if self.tactic == "none" else f"{self.tactic}-{self.detect:g}m"

    def overrides(self) -> dict[str, Any]:
        if self.tactic == "none":
            return {}
        return {"prey.evasion": self.tactic, "prey.detection_distance": self.detect}


def sweep_conditions() -> list[Condition]:
    return [Condition("none")] + [Condition(t, d) for d in DISTANCES for t in TACTICS]


def scenario(cond: Condition, out: Path, scale: float) -> Scenario:
    """The jinking optimisation of one prey, on the fast path."""
    n = max(100, int(round(SWEEP_N * scale)))
    ov: dict[str, Any] = {"name": f"evasion-{cond.name}", "n": n,
                          "chunk": max(50, min(5000, -(-n // 10))), "out": str(out / "sweeps")}
    ov.update(cond.overrides())
    return fast_scenario(load_scenario(BASE, ov))


# ------------------------------------------------------------------------------ profiles


def profile_path(out: Path, cond: Condition) -> Path:
    return out / "profiles" / f"{cond.name}.json"


def run_profile(cond: Condition, out: Path, azimuths: int, threads: int | None) -> dict:
    """Catches at the paper's optimum from `azimuths` azimuths, for one prey."""
    sc = scenario(cond, out, 1.0)
    psi = 2.0 * np.pi * np.arange(azimuths) / azimuths
    s = strategies_from_arrays(np.full(azimuths, OPT_N), OPT_H, OPT_D, psi, np.arange(azimuths))
    t0 = time.perf_counter()
    r = run_batch(sc.model, s, sc.seed, threads=threads, kernel=sc.kernel)
    caught = r["outcome"] == 0
    return {"condition": cond.name, "tactic": cond.tactic, "detect": cond.detect,
            "n": int(azimuths), "catches": int(caught.sum()),
            "near_misses": int((r["outcome"] == 1).sum()),
            "intercept_speed": float(r["falcon_speed_at_min"][caught].mean())
            if caught.any() else None,
            "wall_s": time.perf_counter() - t0, "kernel_id": kernel_id(sc.kernel),
            "config_hash": sc.config_hash()}


def load_profile(out: Path, cond: Condition, azimuths: int) -> dict | None:
    """A finished profile of this kernel (or an equivalent) and config, else None."""
    try:
        doc = json.loads(profile_path(out, cond).read_text())
    except (OSError, ValueError):
        return None
    sc = scenario(cond, out, 1.0)
    ok = (doc.get("n") == azimuths and doc.get("config_hash") == sc.config_hash()
          and equivalent(str(doc.get("kernel_id")), kernel_id(sc.kernel)))
    return doc if ok else None


def profile_conditions() -> list[Condition]:
    return [Condition("none")] + [Condition(t, d) for t in TACTICS for d in PROFILE_D]


#: N of the N profiles at the paper's geometry (1500 m / 641 m), and their prey.
PROFILE_N = (1.0, 1.5, 2.0, 2.8, 4.0, 6.0)
N_PROFILE_D = 100.0


def n_profile_conditions() -> list[Condition]:
    return [Condition("none")] + [Condition(t, N_PROFILE_D) for t in TACTICS]


def n_profile_path(out: Path, cond: Condition) -> Path:
    return out / "n_profiles" / f"{cond.name}.json"


def run_n_profile(cond: Condition, out: Path, azimuths: int, threads: int | None) -> dict:
    """Catches against N at the paper's geometry, for one prey (the same azimuths and
    engagement indices at every N: each N meets the same prey)."""
    sc = scenario(cond, out, 1.0)
    psi = 2.0 * np.pi * np.arange(azimuths) / azimuths
    t0 = time.perf_counter()
    catches = []
    for N in PROFILE_N:
        s = strategies_from_arrays(np.full(azimuths, N), OPT_H, OPT_D, psi, np.arange(azimuths))
        r = run_batch(sc.model, s, sc.seed, threads=threads, kernel=sc.kernel)
        catches.append(int((r["outcome"] == 0).sum()))
    return {"condition": cond.name, "N": list(PROFILE_N), "n": int(azimuths),
            "catches": catches, "wall_s": time.perf_counter() - t0,
            "kernel_id": kernel_id(sc.kernel), "config_hash": sc.config_hash()}


def load_n_profile(out: Path, cond: Condition, azimuths: int) -> dict | None:
    try:
        doc = json.loads(n_profile_path(out, cond).read_text())
    except (OSError, ValueError):
        return None
    sc = scenario(cond, out, 1.0)
    ok = (doc.get("n") == azimuths and doc.get("N") == list(PROFILE_N)
          and doc.get("config_hash") == sc.config_hash()
          and equivalent(str(doc.get("kernel_id")), kernel_id(sc.kernel)))
    return doc if ok else None


# ----------------------------------------------------------------------------------- run


def run(out: Path, scale: float, azimuths: int, threads: int | None, stop,
        sweeps: bool = True) -> None:
    from stoop.reproduce import run_round_robin

    t0 = time.perf_counter()
    blocks = (
        (profile_conditions(), load_profile, run_profile, profile_path,
         lambda d: f"profile {d['condition']}: {d['catches']}/{d['n']} caught"),
        (n_profile_conditions(), load_n_profile, run_n_profile, n_profile_path,
         lambda d: f"N profile {d['condition']}: {d['catches']} of {d['n']}"),
    )
    for conds, load, run_one, path, say in blocks:  # the cheap part first: minutes
        for cond in conds:
            if stop():
                return
            if load(out, cond, azimuths) is not None:
                continue
            doc = run_one(cond, out, azimuths, threads)
            path(out, cond).parent.mkdir(parents=True, exist_ok=True)
            write_json_atomic(path(out, cond), doc)
            print(f"[{time.perf_counter() - t0:7.0f} s] {say(doc)} "
                  f"({doc['wall_s']:.1f} s)", flush=True)
    if not sweeps:
        return
    scen = {c.name: scenario(c, out, scale) for c in sweep_conditions()}
    for p in run_round_robin(scen, threads=threads, should_stop=stop):
        print(f"[{time.perf_counter() - t0:7.0f} s] sweep {p.scenario} chunk "
              f"{p.chunk + 1}/{p.n_chunks}: {p.catches}/{p.engagements} caught "
              f"({p.wall_s:.1f} s)", flush=True)


# -------------------------------------------------------------------------------- report


def _fit(sc: Scenario) -> dict:
    """The analysis of one sweep's finished chunks, as plain numbers."""
    from stoop.reproduce import analyze_one, raw_near

    res, err = analyze_one(sc)
    if res is None:
        return {"error": err}
    o = res.optimum
    rows, catches = raw_near(sc, res)
    doc: dict[str, Any] = {
        "n_rows": res.n_rows, "n_catch": res.n_catch, "N": o.N, "altitude": o.altitude,
        "distance": o.distance, "p": o.p, "p_lo": o.p_lo, "p_hi": o.p_hi,
        "intercept_speed": o.intercept_speed, "raw_near": [rows, catches],
        "support": None if o.support is None else o.support.as_dict(),
        "resolved": bool(res.resolution.get("resolved")),
        "region": None if o.region is None else o.region.as_dict(),
    }
    reg = doc["region"]
    doc["paper_in_region"] = None if reg is None else all(
        reg[k][0] <= v <= reg[k][1] for k, v in zip(("N", "altitude", "distance"),
                                                     (OPT_N, OPT_H, OPT_D), strict=True))
    return doc


def collect(out: Path, scale: float, azimuths: int) -> dict:
    sweeps = {}
    for c in sweep_conditions():
        sc = scenario(c, out, scale)
        sweeps[c.name] = {"tactic": c.tactic, "detect": c.detect, "n_planned": sc.n,
                          "config_hash": sc.config_hash(), **_fit(sc)}
    profiles = {c.name: load_profile(out, c, azimuths) for c in profile_conditions()}
    n_profiles = {c.name: load_n_profile(out, c, azimuths) for c in n_profile_conditions()}
    return {"sweeps": sweeps, "profiles": profiles, "n_profiles": n_profiles,
            "scale": scale, "azimuths": azimuths,
            "kernel": {k: kernel_id(k) for k in ("lanes",)},
            "machine": describe()}


def _pct(x: float | None) -> str:
    return "—" if x is None or (isinstance(x, float) and math.isnan(x)) else f"{100 * x:.1f}"


def _sweep_row(name: str, s: dict) -> str:
    if "error" in s:
        return f"| {name} | not fitted: {s['error']} | | | | | |"
    reg = s.get("region") or {}

    def span(k: str, f: str) -> str:
        lo, hi = reg.get(k, (math.nan, math.nan))
        return f"[{lo:{f}}, {hi:{f}}]"

    shape = "" if reg.get("connected", True) else f" ({reg.get('components')} pieces)"
    res = "" if s["resolved"] else " (not resolved)"
    sup = s.get("support") or {}
    raw = "—"
    if sup.get("rows"):
        raw = f"{sup['catches']}/{sup['rows']} = {_pct(sup['rate'])}: {support_verdict(sup)}"
    paper = {True: "yes", False: "no"}.get(s["paper_in_region"], "—")
    return (f"| {name} | {s['n_rows']:,} | {_pct(s['p'])} [{_pct(s['p_lo'])}, {_pct(s['p_hi'])}]"
            f"{res} | {s['N']:.1f} / {s['altitude']:.0f} / {s['distance']:.0f} | "
            f"N {span('N', '.1f')}, alt {span('altitude', '.0f')}, dist "
            f"{span('distance', '.0f')}{shape} | {raw} | {paper} |")


def markdown(doc: dict, command: str) -> str:
    lines = [
        "# Evasion study: results (written by scripts/evasion_study.py)",
        "",
        f"Command: `{command}`. Scale {doc['scale']:g}: sweeps of "
        f"{next(iter(doc['sweeps'].values()))['n_planned']:,} engagements planned (10^5 at "
        "scale 1), the rows column says how many were finished; "
        f"{doc['azimuths']} azimuths per profile point; kernel {doc['kernel']['lanes']}; "
        f"{doc['machine']}.",
        "",
        "## Table 1 for jinking prey, by tactic and detection distance",
        "",
        "max P: the fitted optimum's P(catch) with its 95 % interval (%); N* / altitude* / "
        "distance*: where the GAM puts it; region: the near-optimal region (every strategy "
        "whose fitted P is within the optimum's interval), per axis; raw: the catch rate of "
        "the rows in the cells around the optimum (stoop analyze's check of the fit: its "
        "Wilson interval must hold the fitted P); paper's optimum in "
        "region: whether N 2.8, 1500 m, 641 m lies within the region's range on every axis.",
        "",
        "| prey | rows | max P (%) | N* / alt* / dist* | near-optimal region "
        "| raw around the optimum (%) | paper's optimum in region |",
        "|---|---|---|---|---|---|---|",
    ]
    for name, s in doc["sweeps"].items():
        lines.append(_sweep_row(name, s))
    lines += ["", "## Catch success against detection distance at the paper's optimum", "",
              f"N {OPT_N:g}, {OPT_H:g} m above, {OPT_D:g} m away; catches / engagements "
              "(%, Wilson 95 % interval). The paper's prey (`none`): "
              + _profile_text(doc["profiles"].get("none")) + ".", "",
              "| detection distance (m) | " + " | ".join(TACTICS) + " |",
              "|---|" + "---|" * len(TACTICS)]
    for d in PROFILE_D:
        cells = [_profile_text(doc["profiles"].get(Condition(t, d).name)) for t in TACTICS]
        lines.append(f"| {d:g} | " + " | ".join(cells) + " |")
    lines += ["", f"## Catch success against N at the paper's geometry ({OPT_H:g} m / "
              f"{OPT_D:g} m), detection at {N_PROFILE_D:g} m", "",
              "| prey | " + " | ".join(f"N {n:g}" for n in PROFILE_N) + " | best N |",
              "|---|" + "---|" * (len(PROFILE_N) + 1)]
    for c in n_profile_conditions():
        p = doc["n_profiles"].get(c.name)
        if p is None:
            continue
        cells = [_profile_text({"catches": k, "n": p["n"]}) for k in p["catches"]]
        best = PROFILE_N[int(np.argmax(p["catches"]))]
        lines.append(f"| {c.name} | " + " | ".join(cells) + f" | {best:g} |")
    lines += ["", "## The prey's best tactic, and the falcon's best strategy", ""]
    lines += summary_lines(doc)
    return "\n".join(lines) + "\n"


def _profile_text(p: dict | None) -> str:
    if p is None:
        return "—"
    r, lo, hi = wilson(p["catches"], p["n"])
    return f"{_pct(r)} [{_pct(lo)}, {_pct(hi)}]"


def summary_lines(doc: dict) -> list[str]:
    out = []
    best = {}
    for c in n_profile_conditions():  # the falcon's best response, by direct runs
        p = doc.get("n_profiles", {}).get(c.name)
        if p is not None:
            k = int(np.argmax(p["catches"]))
            best[c.name] = (PROFILE_N[k], wilson(p["catches"][k], p["n"]))
    if best:
        text = "; ".join(f"{name}: N {n:g}, {_pct(w[0])} % [{_pct(w[1])}, {_pct(w[2])}]"
                         for name, (n, w) in best.items())
        prey = min((k for k in best if k != "none"), key=lambda k: best[k][1][0], default=None)
        out.append(f"- the falcon's best N at {OPT_H:g} m / {OPT_D:g} m (of {PROFILE_N}), "
                   f"with its catch success, against each prey: {text}.")
        if prey is not None:
            out.append(f"- against a falcon that picks its best N, the prey's best tactic at "
                       f"{N_PROFILE_D:g} m is **{prey.split('-')[0]}**.")
    base = doc["sweeps"].get("none", {})
    for d in DISTANCES:
        fits = {t: doc["sweeps"].get(Condition(t, d).name, {}) for t in TACTICS}
        fits = {t: f for t, f in fits.items() if "p" in f}
        if not fits:
            continue
        best = min(fits, key=lambda t: fits[t]["p"])
        b = fits[best]
        overlap = [t for t in fits if t != best and fits[t]["p_lo"] <= b["p_hi"]]
        tie = f" (not told apart from {', '.join(overlap)})" if overlap else ""
        out.append(f"- at {d:g} m the prey's best tactic by the falcon's max P is **{best}**: "
                   f"{_pct(b['p'])} % [{_pct(b['p_lo'])}, {_pct(b['p_hi'])}]{tie}; the paper's "
                   f"prey: {_pct(base.get('p'))} %.")
    for name, s in doc["sweeps"].items():
        if name == "none" or "p" not in s or "p" not in base:
            continue
        reg, breg = s.get("region") or {}, base.get("region") or {}
        if not reg or not breg:
            continue
        inside = all(reg[k][0] <= base[k] <= reg[k][1] for k in ("N", "altitude"))
        out.append(f"- {name}: the paper's prey's optimum (N {base['N']:.1f}, "
                   f"{base['altitude']:.0f} m) is {'inside' if inside else 'outside'} this "
                   f"prey's near-optimal N x altitude range (N [{reg['N'][0]:.1f}, "
                   f"{reg['N'][1]:.1f}], altitude [{reg['altitude'][0]:.0f}, "
                   f"{reg['altitude'][1]:.0f}] m; the paper's prey: N [{breg['N'][0]:.1f}, "
                   f"{breg['N'][1]:.1f}], altitude [{breg['altitude'][0]:.0f}, "
                   f"{breg['altitude'][1]:.0f}] m).")
    return out


def plots(doc: dict, where: Path) -> list[Path]:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    where.mkdir(parents=True, exist_ok=True)
    colours = {"break": "#d1495b", "dive": "#1f3b73", "gambit": "#66a182"}
    paths = []
    fig, ax = plt.subplots(figsize=(7, 4.5))
    base = doc["profiles"].get("none")
    if base:
        r, lo, hi = wilson(base["catches"], base["n"])
        ax.axhspan(100 * lo, 100 * hi, color="0.85", label="the paper's prey (no evasion)")
        ax.axhline(100 * r, color="0.5", lw=1)
    for t in TACTICS:
        pts = [(d, doc["profiles"].get(Condition(t, d).name)) for d in PROFILE_D]
        pts = [(d, wilson(p["catches"], p["n"])) for d, p in pts if p]
        if not pts:
            continue
        d = np.array([x for x, _ in pts])
        w = np.array([y for _, y in pts]) * 100
        ax.errorbar(d, w[:, 0], yerr=[w[:, 0] - w[:, 1], w[:, 2] - w[:, 0]], marker="o",
                    capsize=3, color=colours[t], label=t)
    ax.set_xscale("log")
    ax.set_xlabel("detection distance (m)")
    ax.set_ylabel("catch success (%)")
    ax.set_title(f"At the paper's optimum (N {OPT_N:g}, {OPT_H:g} m / {OPT_D:g} m), "
                 f"{doc['azimuths']} azimuths each")
    ax.legend(fontsize=8)
    fig.tight_layout()
    paths.append(where / "catch_vs_detection.png")
    fig.savefig(paths[-1], dpi=120)
    plt.close(fig)

    fig, axes = plt.subplots(1, 3, figsize=(12, 4))
    sw = doc["sweeps"]
    b = sw.get("none", {})
    for ax, (key, label) in zip(axes, (("p", "max P (%)"), ("N", "N*"),
                                       ("altitude", "altitude* (m)")), strict=True):
        if "p" in b:
            if key == "p":
                ax.axhspan(100 * b["p_lo"], 100 * b["p_hi"], color="0.85", label="paper's prey")
            elif b.get("region"):
                ax.axhspan(*b["region"][key], color="0.85", label="paper's prey (region)")
        for k, t in enumerate(TACTICS):
            xs, ys, lo, hi = [], [], [], []
            for d in DISTANCES:
                s = sw.get(Condition(t, d).name, {})
                if "p" not in s:
                    continue
                xs.append(d * (1 + 0.04 * (k - 1)))
                if key == "p":
                    ys.append(100 * s["p"])
                    lo.append(100 * (s["p"] - s["p_lo"]))
                    hi.append(100 * (s["p_hi"] - s["p"]))
                else:
                    reg = s.get("region") or {key: (s[key], s[key])}
                    ys.append(s[key])
                    lo.append(s[key] - reg[key][0])
                    hi.append(reg[key][1] - s[key])
            if xs:
                ax.errorbar(xs, ys, yerr=[lo, hi], marker="o", capsize=3, ls="-",
                            color=colours[t], label=t)
        ax.set_xscale("log")
        ax.minorticks_off()
        ax.set_xticks(DISTANCES, [f"{d:g}" for d in DISTANCES])
        if key == "N":
            ax.set_yscale("log")
        ax.set_xlabel("detection distance (m)")
        ax.set_ylabel(label)
    axes[0].legend(fontsize=8)
    axes[1].set_title("bars: the near-optimal region (N*, altitude*) or the 95 % interval (P)",
                      fontsize=9)
    fig.tight_layout()
    paths.append(where / "optimum_vs_detection.png")
    fig.savefig(paths[-1], dpi=120)
    plt.close(fig)

    fig, ax = plt.subplots(figsize=(7, 4.5))
    for c in n_profile_conditions():
        p = doc.get("n_profiles", {}).get(c.name)
        if p is None:
            continue
        w = np.array([wilson(k, p["n"]) for k in p["catches"]]) * 100
        ax.errorbar(p["N"], w[:, 0], yerr=[w[:, 0] - w[:, 1], w[:, 2] - w[:, 0]], marker="o",
                    capsize=3, color=colours.get(c.tactic, "0.4"),
                    ls="--" if c.tactic == "none" else "-",
                    label="the paper's prey" if c.tactic == "none" else c.name)
    ax.set_xscale("log")
    ax.minorticks_off()
    ax.set_xticks(PROFILE_N, [f"{n:g}" for n in PROFILE_N])
    ax.set_xlabel("navigation constant N")
    ax.set_ylabel("catch success (%)")
    ax.set_title(f"From {OPT_H:g} m / {OPT_D:g} m, detection at {N_PROFILE_D:g} m, "
                 f"{doc['azimuths']} azimuths each")
    ax.legend(fontsize=8)
    fig.tight_layout()
    paths.append(where / "catch_vs_N.png")
    fig.savefig(paths[-1], dpi=120)
    plt.close(fig)
    return paths


def report(out: Path, scale: float, azimuths: int, command: str, docs: Path | None) -> None:
    doc = collect(out, scale, azimuths)
    write_json_atomic(out / "results.json", doc)
    text = markdown(doc, command)
    (out / "RESULTS.md").write_text(text)
    for p in plots(doc, out):
        print(f"wrote {p}")
    if docs is not None:
        docs.mkdir(parents=True, exist_ok=True)
        (docs / "RESULTS.md").write_text(text)
        write_json_atomic(docs / "results.json", doc)
        for p in plots(doc, docs):
            print(f"wrote {p}")
    print(f"wrote {out / 'RESULTS.md'}")


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--out", type=Path, default=Path("results/evasion"))
    ap.add_argument("--scale", type=float, default=1.0,
                    help="fraction of the 10^5 engagements per sweep (default 1)")
    ap.add_argument("--azimuths", type=int, default=1000,
                    help="engagements per profile point at the paper's optimum (default 1000)")
    ap.add_argument("--threads", type=int, default=None)
    ap.add_argument("--report", action="store_true", help="only write the report")
    ap.add_argument("--skip-sweeps", action="store_true",
                    help="run the profiles only (then write the report)")
    ap.add_argument("--docs", type=Path, default=None,
                    help="also copy RESULTS.md, results.json and the plots here")
    a = ap.parse_args(argv)
    if not 0 < a.scale <= 10 or a.azimuths < 1:
        ap.error("--scale in (0, 10], --azimuths >= 1")
    stopped = {"flag": False}

    def on_signal(signum, frame):  # finish the chunk in flight, then stop: resumable
        stopped["flag"] = True

    signal.signal(signal.SIGTERM, on_signal)
    signal.signal(signal.SIGINT, on_signal)
    command = "python scripts/evasion_study.py " + " ".join(argv or sys.argv[1:])
    if not a.report:
        run(a.out, a.scale, a.azimuths, a.threads, lambda: stopped["flag"],
            sweeps=not a.skip_sweeps)
    report(a.out, a.scale, a.azimuths, command, a.docs)


if __name__ == "__main__":
    main()
