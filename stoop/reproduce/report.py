"""report.json and REPORT.md: analyse whatever the results directory holds, write the
numbers to report.json, and render REPORT.md from that JSON alone.

`build` fits every scenario and collects each study's section (the PNGs are drawn then);
`render` turns the document into markdown and reads nothing else, so every number
REPORT.md prints is in report.json, and `rerender(report_dir)` reproduces REPORT.md from
report.json byte for byte.
"""

from __future__ import annotations

import json
import time
from dataclasses import asdict
from pathlib import Path
from typing import Any

import stoop
from stoop.fingerprint import kernel_id
from stoop.reproduce import (
    continuous,
    convergence,
    envelope,
    fig6,
    mechanisms,
    paired,
    summary,
    table1,
)
from stoop.reproduce.data import analyze_one, scenario_status
from stoop.reproduce.entries import json_safe, scenario_entry
from stoop.reproduce.markdown import Context, machine_info, status_table
from stoop.reproduce.plan import (
    PAIRED_N,
    SECONDARY_FRACTION,
    STUDY_SCENARIOS,
    chunk_limits,
    is_reference,
    needed,
    resolve,
)
from stoop.reproduce.verdict import RULES

FORMAT, VERSION = "stoop.reproduce.report", 1
JSON_NAME, MD_NAME = "report.json", "REPORT.md"


def build(ctx: Context) -> tuple[dict, list[Path]]:
    """Analyse the results directory: report.json's document, and the PNGs drawn."""
    ctx.report_dir.mkdir(parents=True, exist_ok=True)
    pngs: list[Path] = []
    stems = needed(ctx.studies)
    scen = {s: resolve(s, ctx.scale, ctx.out, ctx.overrides, ctx.fast) for s in stems}
    statuses = {s: scenario_status(scen[s], s) for s in stems}
    res: dict[str, Any] = {}
    why: dict[str, str] = {}
    for s in stems:
        st = statuses[s]
        if is_reference(s):  # paired with its baseline's rows, not fitted
            why[s] = "a paired check's reference: compared row by row, not fitted"
            continue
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
    in_studies = {s: [st for st in ctx.studies if s in STUDY_SCENARIOS[st]] for s in stems}
    entries = {s: scenario_entry(s, scen[s], statuses[s], ctx.fast, in_studies[s],
                                 res.get(s), why.get(s)) for s in stems}
    sections: dict[str, Any] = {}
    for st in ctx.studies:
        if st == "envelope":
            sections[st] = envelope.collect(ctx, pngs)
        elif st == "convergence":
            sections[st] = convergence.collect(ctx)
        elif st == "table1":
            sections[st] = table1.collect(res, entries, ctx, scen, pngs)
        elif st == "continuous":
            sections[st] = continuous.collect(res, entries, ctx, scen, pngs)
        elif st == "fig6":
            sections[st] = fig6.collect(res, entries, ctx, pngs)
        elif st == "mechanisms":
            sections[st] = mechanisms.collect(res, entries)
        elif st == "paired":
            sections[st] = paired.collect(entries, scen, ctx.scale)
    ents = list(entries.values())
    wall = sum(e["compute"]["wall_s"] for e in ents)
    doc: dict[str, Any] = {
        "format": FORMAT, "version": VERSION,
        "command": ctx.command,
        "studies": list(ctx.studies),
        "scale": ctx.scale,
        "secondary_fraction": SECONDARY_FRACTION,
        "paired_n": min(PAIRED_N, ctx.scale),
        "chunk_limits": chunk_limits(ctx.studies, ctx.scale),
        "fast": ctx.fast,
        "results_directory": str(ctx.out),
        "machine": machine_info(),
        "stoop_version": stoop.__version__,
        "kernel_identity_checkout": {"lanes": kernel_id("lanes"), "scalar": kernel_id()},
        "kernel_identities_of_the_chunks": sorted({k for e in ents
                                                    for k in e["kernel"]["identity"]}),
        "git_commits_of_the_chunks": sorted({c for e in ents
                                             for c in e["compute"]["git_commits"]}),
        "hosts_of_the_chunks": sorted({h for e in ents for h in e["compute"]["hosts"]}),
        "compute": {"wall_s": wall,
                    "kernel_s": sum(e["compute"]["kernel_s"] for e in ents),
                    "core_hours": sum(e["compute"]["core_hours"] for e in ents)},
        "settings": asdict(ctx.settings) if ctx.settings is not None else None,
        "overrides": dict(ctx.overrides),
        "verdict_rules": dict(RULES) | {"paired": paired.RULE},
        "scenarios": ents,
        "sections": sections,
        "figures": [p.name for p in pngs],
    }
    doc = json_safe(doc)
    doc["summary"] = summary.build(doc)
    return doc, pngs


RENDER = {
    "envelope": envelope.render, "convergence": convergence.render, "table1": table1.render,
    "continuous": continuous.render, "fig6": fig6.render, "mechanisms": mechanisms.render,
    "paired": paired.render,
}


def render(doc: dict) -> str:
    """REPORT.md from report.json's document (and nothing else)."""
    lines = ["# Reproduction of Mills et al. 2018 (`stoop reproduce`)", "",
             "Generated from report.json (beside this file) by `stoop reproduce`; every "
             "number below is in that file.", ""]
    c = doc["compute"]
    ids = doc["kernel_identity_checkout"]
    lines += [
        f"- command: `{doc['command']}`",
        f"- studies: {', '.join(doc['studies'])}; scale {doc['scale']:,} engagements per "
        f"full-scale scenario, x{doc['secondary_fraction']} for the robustness / mechanism "
        f"scenarios, {doc['paired_n']:,} for the paired check; chunks of `chunk_for(n)` "
        "engagements" + ("; --fast" if doc["fast"] else ""),
        f"- results directory: `{doc['results_directory']}` (not committed)",
        f"- machine: {doc['machine']['text']}; hosts in the chunk provenance: "
        f"{', '.join(doc['hosts_of_the_chunks']) or '—'}",
        f"- stoop {doc['stoop_version']}; kernel identities of the chunks "
        f"{', '.join(doc['kernel_identities_of_the_chunks']) or '—'} (of this checkout: "
        f"lanes {ids['lanes']}, scalar {ids['scalar']}); git commits of the chunks "
        f"{', '.join(doc['git_commits_of_the_chunks']) or '—'}",
        f"- compute summed over all chunks: {c['wall_s']:,.0f} s wall ({c['wall_s'] / 3600:.2f} h),"
        f" {c['kernel_s']:,.0f} s in the kernel, {c['core_hours']:.2f} core-hours; this "
        f"invocation: {doc['session_wall_s']:,.0f} s (including the analysis and this report)",
    ]
    if doc["overrides"]:
        lines.append(f"- config overrides (test hook): `{doc['overrides']}`")
    lines.append("")
    if doc["summary"]["table1"] or doc["summary"]["gaps"]:
        lines += ["## Summary", "", *summary.render(doc["summary"]), ""]
    if doc["scenarios"]:
        lines += ["### Engagements per scenario", ""]
        status_table(doc["scenarios"], lines)
        lines += ["", "Where a scenario has fewer rows than planned the run was stopped (or, "
                  "for a baseline only the paired check needs, only its first chunks were "
                  "run); its finished chunks are an index prefix, i.e. a uniform sample of "
                  "its strategy box, and the fits below use them as they are. Core-hours: "
                  "Σ over chunks of wall time × recorded threads.", ""]
        lines += ["Equivalent `stoop sweep` commands (same config hash, same directories):",
                  ""]
        lines += [f"- `{e['command']}`" for e in doc["scenarios"] if e["command"]]
        lines.append("")
    for st in doc["studies"]:
        RENDER[st](doc, doc["sections"][st], lines)
    return "\n".join(lines) + "\n"


def write_report(ctx: Context) -> tuple[Path, list[Path]]:
    """Analyse whatever the results directory holds; write report.json, then REPORT.md
    rendered from it, and the PNGs.

    Returns
    -------
    (Path, list of Path)
        REPORT.md and the PNGs written.
    """
    doc, pngs = build(ctx)
    doc["session_wall_s"] = time.perf_counter() - ctx.started
    text = json.dumps(doc, indent=1, ensure_ascii=False, allow_nan=False) + "\n"
    (ctx.report_dir / JSON_NAME).write_text(text, encoding="utf-8")
    path = ctx.report_dir / MD_NAME
    path.write_text(render(json.loads(text)), encoding="utf-8")
    return path, pngs


def rerender(report_dir: Path) -> str:
    """REPORT.md's text from `report_dir`/report.json."""
    return render(json.loads((Path(report_dir) / JSON_NAME).read_text(encoding="utf-8")))
