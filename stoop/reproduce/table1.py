"""Study `table1`: the three baseline optimisations (Table 1, Figs 4 and 5).
"""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path
from typing import Any

from stoop.analysis import plots
from stoop.config import Scenario
from stoop.paper import TABLE1
from stoop.reproduce.markdown import Context, on_edge, pct, range_difference, raw_text
from stoop.reproduce.plan import BASELINES


def section(res: Mapping[str, Any], why: Mapping[str, str], ctx: Context,
                    lines: list[str], pngs: list[Path],
                    scen: Mapping[str, Scenario]) -> None:
    lines += ["## Table 1: attack strategies with maximum catch success (Figs 4, 5)", ""]
    lines += [
        "Global optimum of the binomial te(N, altitude, distance) GAM "
        "(`stoop.analysis.optima.analyze_scenario`), 95 % intervals from the Bayesian "
        "posterior; intercept speed from the Gaussian te-GAM of the catches' speed at "
        "closest approach. 'difference' is ours minus the nearest end of the paper's range.",
        "",
        "| prey | n | quantity | paper | ours [95 %] | difference |",
        "|---|---|---|---|---|---|",
    ]
    notes = []
    for stem in BASELINES:
        prey = stem.split("-", 1)[1]
        paper = TABLE1[prey]
        r = res.get(stem)
        if r is None:
            lines.append(f"| {prey} | — | not analysed: {why.get(stem, 'not run')} | | | |")
            continue
        o = r.optimum
        sp = (
            f"{o.intercept_speed:.1f} [{o.intercept_speed_lo:.1f}, {o.intercept_speed_hi:.1f}]"
            if o.intercept_speed is not None
            else "—"
        )
        rows = [
            ("N*", paper["N"], f"{o.N:.2f}", range_difference(o.N, paper["N"])),
            ("altitude* (m)", paper["altitude"], f"{o.altitude:.0f}",
             range_difference(o.altitude, paper["altitude"])),
            ("distance* (m)", paper["distance"], f"{o.distance:.0f}",
             range_difference(o.distance, paper["distance"])),
            ("intercept speed (m/s)", paper["speed"], sp,
             range_difference(o.intercept_speed, paper["speed"])),
            ("max P(catch)", "—", pct(o.p, o.p_lo, o.p_hi), ""),
            ("raw catch rate ±10 % around the optimum", "—", raw_text(scen[stem], r), ""),
        ]
        for i, (q, p, ours, d) in enumerate(rows):
            lead = f"| {prey} | {r.n_rows:,} " if i == 0 else "| | "
            lines.append(f"{lead}| {q} | {p} | {ours} | {d} |")
        if on_edge(r, 1):
            notes.append(
                f"{prey}: the optimum altitude {o.altitude:.0f} m sits on the edge of the "
                f"sampled range {r.fit['ranges'][1]}: the true optimum may lie outside it"
                + (" (the paper's jinking optimum, 1500 m, is also the top of its range)."
                   if prey == "jinking" else ".")
            )
        if on_edge(r, 2):
            notes.append(f"{prey}: the optimum distance {o.distance:.0f} m is on the edge of "
                         f"the sampled range {r.fit['ranges'][2]}.")
        for w in r.warnings:
            notes.append(f"{prey}: {w}")
        for name, fn in (("fig4", plots.fig4), ("fig5", plots.fig5)):
            if name == "fig5" and r.fig5 is None:
                continue
            png = ctx.report_dir / f"{name}-{prey}.png"
            fn(r, png)
            pngs.append(png)
    lines += [""] + [f"- {n}" for n in notes] + [""]
    for prey in ("straight", "smooth", "jinking"):
        for name in ("fig4", "fig5"):
            if (ctx.report_dir / f"{name}-{prey}.png") in pngs:
                lines.append(f"![{name} {prey}]({name}-{prey}.png)")
    lines.append("")

