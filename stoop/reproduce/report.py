"""REPORT.md: analyse whatever the results directory holds, one section per study.
"""

from __future__ import annotations

import time
from pathlib import Path
from typing import Any

import stoop
from stoop.fingerprint import kernel_id
from stoop.reproduce import convergence, envelope, fig6, mechanisms, table1
from stoop.reproduce.data import analyze_one, scenario_status
from stoop.reproduce.markdown import Context, machine, status_table
from stoop.reproduce.plan import SECONDARY_FRACTION, STUDY_SCENARIOS, n_for, resolve


def write_report(ctx: Context) -> tuple[Path, list[Path]]:
    """Analyse whatever the results directory holds and write REPORT.md plus PNGs.

    Returns
    -------
    (Path, list of Path)
        REPORT.md and the PNGs written.
    """
    ctx.report_dir.mkdir(parents=True, exist_ok=True)
    lines: list[str] = ["# Reproduction of Mills et al. 2018 (`stoop reproduce`)", ""]
    pngs: list[Path] = []
    stems = [s for st in ctx.studies for s in STUDY_SCENARIOS[st]]
    stems = list(dict.fromkeys(stems))
    scen = {s: resolve(s, ctx.scale, ctx.out, ctx.overrides) for s in stems}
    statuses = [scenario_status(scen[s], s) for s in stems]
    hosts = sorted({h for st in statuses for h in st.hosts})
    commits = sorted({c for st in statuses for c in st.commits})
    kernels = sorted({k for st in statuses for k in st.kernels})
    total_wall = sum(st.wall_s for st in statuses)
    lines += [
        f"- command: `{ctx.command}`",
        f"- studies: {', '.join(ctx.studies)}; scale {ctx.scale:,} engagements per baseline "
        f"scenario, {n_for('robust-tau-0.1', ctx.scale):,} per robustness / mechanism "
        f"scenario (x{SECONDARY_FRACTION}); chunks of `chunk_for(n)` engagements",
        f"- results directory: `{ctx.out}` (not committed)",
        f"- machine: {machine()}; hosts in the chunk provenance: {', '.join(hosts) or '—'}",
        f"- stoop {stoop.__version__}; kernel of the chunks {', '.join(kernels) or '—'} "
        f"(of this checkout: {kernel_id()}); git commits of the chunks "
        f"{', '.join(commits) or '—'}",
        f"- compute wall time summed over all chunks: {total_wall:,.0f} s "
        f"({total_wall / 3600:.2f} h); this invocation: @SESSION_WALL@ s "
        "(including the analysis and this report)",
    ]
    if ctx.overrides:
        lines.append(f"- config overrides (test hook): `{dict(ctx.overrides)}`")
    lines.append("")
    if statuses:
        lines += ["### Engagements per scenario", ""]
        status_table(statuses, lines)
        lines += ["", "Where a scenario has fewer rows than planned the run was stopped; its "
                  "finished chunks are an index prefix, i.e. a uniform sample of its strategy "
                  "box, and the fits below use them as they are.", ""]
    res: dict[str, Any] = {}
    why: dict[str, str] = {}
    for s, st in zip(stems, statuses, strict=True):
        if st.error is not None:
            why[s] = st.error
            continue
        if st.chunks == 0:
            why[s] = "no finished chunk"
            continue
        r, err = analyze_one(scen[s], ctx.settings)
        if r is None:
            why[s] = err or "?"
        else:
            res[s] = r
    for st in ctx.studies:
        if st == "envelope":
            envelope.section(ctx, lines, pngs)
        elif st == "convergence":
            convergence.section(ctx, lines)
        elif st == "table1":
            table1.section(res, why, ctx, lines, pngs, scen)
        elif st == "fig6":
            fig6.section(res, why, ctx, lines, pngs, scen)
        elif st == "mechanisms":
            mechanisms.section(res, why, lines, scen)
    path = ctx.report_dir / "REPORT.md"
    wall = time.perf_counter() - ctx.started
    text = "\n".join(lines).replace("@SESSION_WALL@", f"{wall:,.0f}", 1)
    path.write_text(text + "\n", encoding="utf-8")
    return path, pngs

