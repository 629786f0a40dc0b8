"""Study `fig6`: robustness to the response delay τ, visual error ξ and control error χ.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import matplotlib
import numpy as np

from stoop.config import Scenario
from stoop.reproduce.markdown import (
    Context,
    missing_row,
    on_edge,
    opt_row,
    pct,
    warning_lines,
)
from stoop.reproduce.plan import FIG6, base_params, fig6_params

matplotlib.use("Agg")  # before pyplot: the report draws without a display
import matplotlib.pyplot as plt  # noqa: E402


def section(res: Mapping[str, Any], why: Mapping[str, str], ctx: Context,
                  lines: list[str], pngs: list[Path],
                  scen: Mapping[str, Scenario]) -> None:
    lines += ["## Fig 6: robustness to response delay τ, visual error ξ, control error χ", ""]
    lines += [
        "Jinking prey. Each scenario is the baseline with one parameter changed "
        "(docs/sweep.md; the paper prints neither its ξ and χ values nor the formula for "
        "χ, so those are MODEL §4.5 reconstructions). Global optimum per scenario:", "",
        "| scenario | n | catch rate | N* | altitude* (m) | distance* (m) | max P [95 %] "
        "| raw ±10 % box | intercept speed (m/s) |", "|---|---|---|---|---|---|---|---|---|",
    ]
    base = res.get("baseline-jinking")
    params, base_param = fig6_params(), base_params()
    for stem in ("baseline-jinking", *FIG6):
        r = res.get(stem)
        lines.append(opt_row(stem, r, scen[stem]) if r is not None else missing_row(stem, why))
    lines += warning_lines(res, ("baseline-jinking", *FIG6))
    lines += ["", "The paper's claims (Results and Fig 6 caption) and what our fits say:", "",
              "| paper | ours | agrees? |", "|---|---|---|"]

    def get(stem: str) -> Any:
        return res.get(stem) if stem != "base" else base

    def trend(param: str, quantity: str, want: str) -> tuple[str, str]:
        stems = ["base"] + [s for s, (p, _) in params.items() if p == param]
        pts = sorted(
            (params[s][1] if s != "base" else base_param[param], get(s))
            for s in stems
            if get(s) is not None
        )
        if len(pts) < 2:
            return "too few scenarios analysed", "—"
        vals = [getattr(r.optimum, quantity) for _, r in pts]
        txt = ", ".join(f"{param}={v:g}: {x:.3g}" for (v, _), x in zip(pts, vals, strict=True))
        axis = {"N": 0, "altitude": 1, "distance": 2}.get(quantity)
        if axis is not None and all(on_edge(r, axis) for _, r in pts):
            return txt + " (all on the edge of the sampled range)", "cannot tell"
        d = np.diff(vals)
        if want == "down":
            ok = bool(np.all(d <= 1e-9))
        elif want == "flat":
            spread = max(vals) - min(vals)
            ok = spread <= 0.15 * max(abs(v) for v in vals)
            txt += f" (spread {spread:.2g})"
        else:
            ok = bool(np.all(d >= -1e-9))
        return txt, "yes" if ok else "no"

    claims = [
        ("catch success declines as τ increases", "tau", "p", "down"),
        ("optimal N is lower for larger τ", "tau", "N", "down"),
        ("optimal N is lower for larger visual error ξ", "xi", "N", "down"),
        ("optimal N is robust to the control error χ", "chi", "N", "flat"),
        ("catch success declines as ξ increases", "xi", "p", "down"),
        ("catch success declines as χ increases", "chi", "p", "down"),
        ("optimal altitude is lower for larger ξ", "xi", "altitude", "down"),
        ("optimal altitude is lower for larger χ", "chi", "altitude", "down"),
        ("a high-altitude stoop is best for every τ tested", "tau", "altitude", "high"),
    ]
    for text, param, q, want in claims:
        if want == "high":
            stems = [s for s, (p, _) in params.items() if p == param]
            rs = [(s, res[s]) for s in stems if s in res]
            if not rs:
                lines.append(f"| {text} | not analysed | — |")
                continue
            alts = ", ".join(f"{s}: {r.optimum.altitude:.0f} m" for s, r in rs)
            ok = all(r.optimum.altitude >= 0.5 * r.fit["ranges"][1][1] for _, r in rs)
            lines.append(f"| {text} | {alts} | {'yes' if ok else 'no'} |")
            continue
        t, ok = trend(param, q, want)
        lines.append(f"| {text} | {q}*: {t} | {ok} |")
    r0 = res.get("robust-tau-0.0001")
    if r0 is not None:
        c = r0.fig6["altitude"]
        low = np.asarray(c["x"]) < 200
        p = float(np.max(np.asarray(c["p"])[low])) if low.any() else math.nan
        lines.append(
            f"| τ = 0.1 ms: 100 % catch success even from < 200 m | max P below 200 m: "
            f"{pct(p)} | {'yes' if p >= 0.95 else 'no'} |"
        )
    lines += ["", "A trend is 'yes' when the fitted optimum moves monotonically the way "
              "the paper says over the values run (the intervals of the maximum P are in "
              "the table above; N* and altitude* have no interval, and at small n they are "
              "noisy)."]
    png = plot(res, ctx.report_dir / "fig6-robustness.png")
    if png is not None:
        pngs.append(png)
        lines += ["", f"![Fig 6]({png.name})"]
    lines.append("")


def plot(res: Mapping[str, Any], path: Path) -> Path | None:
    panels = [
        ("a", "N", ("robust-tau-0.0001", "robust-tau-0.025", "robust-tau-0.1",
                    "robust-tau-0.15")),
        ("b", "N", ("robust-xi-0.014", "robust-xi-0.021", "robust-chi-0.001",
                    "robust-chi-0.01")),
        ("c", "altitude", ("robust-xi-0.014", "robust-xi-0.021")),
        ("d", "altitude", ("robust-chi-0.001", "robust-chi-0.01")),
        ("e", "altitude", ("robust-tau-0.0001", "robust-tau-0.025", "robust-tau-0.1",
                           "robust-tau-0.15")),
    ]
    if not any(s in res for s in ("baseline-jinking", *FIG6)):
        return None
    fig, axs = plt.subplots(1, 5, figsize=(17, 3.4), constrained_layout=True)
    for ax, (tag, axis, stems) in zip(axs, panels, strict=True):
        for stem in ("baseline-jinking", *stems):
            r = res.get(stem)
            if r is None:
                continue
            c = r.fig6[axis]
            lab = "baseline" if stem == "baseline-jinking" else stem.replace("robust-", "")
            (ln,) = ax.plot(c["x"], c["p"], lw=1.5, label=f"{lab} (n={r.n_rows})")
            ax.fill_between(c["x"], c["p_lo"], c["p_hi"], color=ln.get_color(), alpha=0.15)
        ax.set_xlabel("N" if axis == "N" else "initial altitude (m)")
        ax.set_title(f"({tag})", fontsize=9)
        ax.set_ylim(0, 1)
        ax.legend(fontsize=6)
    axs[0].set_ylabel("max P(catch)")
    fig.savefig(path, dpi=80)
    plt.close(fig)
    return path

