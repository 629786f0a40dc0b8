"""Study `continuous`: the jinking baseline and Fig 6a's τ rows under the continuous delay
form (S3 Fig; docs/model.md §6), beside the paper's Table 1 jinking row, the paper's τ
claims, and the sample-and-hold baseline (the paper: both forms give "highly similar"
results).
"""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path
from typing import Any

from stoop.config import Scenario
from stoop.reproduce import verdict as vd
from stoop.reproduce.fig6 import optima_and_claims, plot, tau_claims
from stoop.reproduce.markdown import (
    Context,
    verdict_cell,
)
from stoop.reproduce.plan import CONTINUOUS_BASELINE, FIG6_CONTINUOUS, base_params, fig6_params
from stoop.reproduce.ridge import split_halves
from stoop.reproduce.table1 import (
    TABLE_HEAD,
    comparison_lines,
    comparisons,
    paper_claims,
    ridge_lines,
)

AXES = ("N", "altitude", "distance")
PANELS = (
    ("a", "N", FIG6_CONTINUOUS),
    ("e", "altitude", FIG6_CONTINUOUS),
)


def similar(a: dict, b: dict) -> dict:
    """The paper's "both delay forms give highly similar results", for two optima."""
    out: dict = {"claim": "sample-and-hold and continuous delay give highly similar optima",
                 "scenarios": [a["name"], b["name"]], "rule": "similar"}
    if a.get("status") != "analysed" or b.get("status") != "analysed":
        out["verdict"] = vd.CANNOT_TELL
        return out
    ra, rb = a.get("region") or {}, b.get("region") or {}
    ea = [tuple(ra.get(k) or [a["optimum"][k]] * 2) for k in AXES]
    eb = [tuple(rb.get(k) or [b["optimum"][k]] * 2) for k in AXES]
    pa = (a["optimum"]["p_lo"], a["optimum"]["p_hi"])
    pb = (b["optimum"]["p_lo"], b["optimum"]["p_hi"])
    ridge = bool(ra.get("ridge_axes") or rb.get("ridge_axes"))
    out.update(extents={a["name"]: [list(x) for x in ea], b["name"]: [list(x) for x in eb]},
               p_intervals={a["name"]: list(pa), b["name"]: list(pb)},
               disjoint_axes=[k for k, x, y in zip(AXES, ea, eb, strict=True)
                              if not vd.overlaps(x, y)],
               verdict=vd.similar(ea, eb, pa, pb, ridge))
    return out


def collect(res: Mapping[str, Any], entries: Mapping[str, dict], ctx: Context,
            scen: Mapping[str, Scenario], pngs: list[Path]) -> dict:
    """The study's section of report.json (and its Fig 6a/e PNG)."""
    e = entries[CONTINUOUS_BASELINE]
    table1 = None
    ridge = {}
    if e["status"] == "analysed":
        table1 = comparisons(e, "jinking")
        ridge[CONTINUOUS_BASELINE] = split_halves(scen[CONTINUOUS_BASELINE], ctx.settings, e,
                                                  paper_claims("jinking"))
    params = fig6_params(FIG6_CONTINUOUS, CONTINUOUS_BASELINE)
    es = {s: entries[s] for s in (CONTINUOUS_BASELINE, *FIG6_CONTINUOUS)}
    claims = tau_claims(res, es, params, CONTINUOUS_BASELINE,
                        base_params(CONTINUOUS_BASELINE), "robust-tau-0.0001-continuous")
    png = plot(res, ctx.report_dir / "fig6-continuous.png", PANELS, CONTINUOUS_BASELINE)
    if png is not None:
        pngs.append(png)
    return {"scenarios": [CONTINUOUS_BASELINE, *FIG6_CONTINUOUS], "table1_jinking": table1,
            "point_or_ridge": ridge, "claims": claims,
            "delay_forms": similar(entries["baseline-jinking"], e),
            "figure": None if png is None else png.name,
            "rules": {k: vd.RULES[k] for k in ("location", "speed", "p", "point", "trend",
                                               "high", "similar")}}


def render(doc: dict, sec: dict, lines: list[str]) -> None:
    by = {e["name"]: e for e in doc["scenarios"]}
    lines += ["## The continuous delay form (S3 Fig): the jinking baseline and Fig 6a's τ rows",
              "", "The same scenarios as the jinking baseline and the τ rows of Fig 6, with "
              "`[guidance] delay = \"continuous\"` (λ delayed by τ through a delay line every "
              "step) instead of sample-and-hold. Against the paper's Table 1 jinking row:",
              "", *TABLE_HEAD]
    e = by[sec["scenarios"][0]]
    if sec["table1_jinking"] is None:
        lines.append(f"| jinking (continuous) | — | not analysed: {e['why'] or 'not run'} "
                     "| | | | | |")
    else:
        lines += comparison_lines("jinking (continuous)", e, sec["table1_jinking"])
    d = sec["delay_forms"]
    text = f"Delay forms ({' vs '.join(d['scenarios'])}): {d['claim']}: " \
           f"{verdict_cell(d['verdict'])}"
    if "p_intervals" in d:
        ivs = " vs ".join(f"[{100 * lo:.1f}, {100 * hi:.1f}] %"
                          for lo, hi in d["p_intervals"].values())
        where = (f"disjoint along {', '.join(d['disjoint_axes'])}" if d["disjoint_axes"]
                 else "overlapping on every axis")
        text += f"; max P {ivs}; near-optimal regions {where}"
    lines += ["", text + ".", ""]
    for stem, rr in sec["point_or_ridge"].items():
        lines += ["Split-halves of the continuous-delay optimum:", "", *ridge_lines(stem, rr),
                  ""]
    lines += ["Optimum per scenario:", ""]
    lines += optima_and_claims(
        by, sec, "The paper's τ claims (Fig 6a/e) under the continuous form:",
        "Fig 6 continuous")
